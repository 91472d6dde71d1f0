"""The foothold and chassis-shift problems: every input checked once, then pure math.

:class:`FootholdProblem` and :class:`ShiftProblem` are frozen dataclasses; their constructors
validate and normalise every argument (leg names to indices, directions to unit vectors,
numbers to finite floats, the region map of the terrain) and raise
:class:`~athlete_opt.errors.InvalidInput` / :class:`~athlete_opt.errors.UnknownName` with a
message that says what to change. :func:`~athlete_opt.footholds.solve_foothold_problem`,
:func:`~athlete_opt.footholds.solve_shift_problem` and the warm solvers consume them;
:func:`~athlete_opt.footholds.solve_foothold` / :func:`~athlete_opt.footholds.solve_shift`
build one from their arguments.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from athlete_opt._checks import (
    MAX_LENGTH,
    MAX_WEIGHT,
    check_mu,
    check_stance,
    finite,
    positive_int,
    unit_direction,
)
from athlete_opt.errors import InvalidInput
from athlete_opt.footholds.regions import RegionMap, acceptable_regions
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

__all__ = ["DEFAULT_LIFT_HEIGHT", "FootholdProblem", "ShiftProblem", "StanceMemo", "nominal_xy"]

#: Height of the foot above its contact point while it swings [m].
DEFAULT_LIFT_HEIGHT = 0.3


def _set(obj: Any, **values: Any) -> None:
    for k, v in values.items():
        object.__setattr__(obj, k, v)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


class StanceMemo:
    """Sub-results of a warm solver's calls, kept per stance object (a small LRU).

    A :class:`~athlete_opt.stance.Stance` is immutable, so what is computed from one stance
    object and settings alone (the swing check of a leg, a linearization of the chassis
    shift) is the same in a later call on the same object: the warm solvers look it up here
    instead of computing it again. An entry holds its stance, so an ``id`` reused by another
    object never matches.

    Args:
        size: entries kept (least recently used dropped first).
        by_value: key an entry on the stance's fields (the exact bytes of its chassis
            placement, feet, contacts, configuration, CoM and normals) instead of the
            object, so that another stance object equal to it field for field (the same
            stance reached again by another branch of a search) finds it too.

    Attributes:
        hits, misses: lookups answered from the memo / computed.
    """

    def __init__(self, size: int = 32, *, by_value: bool = False) -> None:
        self.size = int(size)
        self.by_value = bool(by_value)
        self.hits = 0
        self.misses = 0
        self._items: OrderedDict[tuple, tuple[Stance, Any]] = OrderedDict()

    def get(self, stance: Stance, key: Hashable, compute: Callable[[], Any]) -> Any:
        """The value for ``(stance, key)``: remembered, else ``compute()`` (then kept)."""
        if self.by_value:
            k = (stance_bytes(stance), key)
            hit = self._items.get(k)
        else:
            k = (id(stance), key)
            hit = self._items.get(k)
            if hit is not None and hit[0] is not stance:
                hit = None
        if hit is not None:
            self._items.move_to_end(k)
            self.hits += 1
            return hit[1]
        self.misses += 1
        value = compute()
        self._items[k] = (stance, value)
        if len(self._items) > self.size:
            self._items.popitem(last=False)
        return value


def stance_bytes(stance: Stance) -> bytes:
    """Every field of ``stance`` as exact bytes (chassis, feet, contacts, q, CoM, normals)."""
    return b"".join(
        (
            np.asarray(stance.chassis.homogeneous, dtype=float).tobytes(),
            stance.feet.tobytes(),
            stance.contacts.tobytes(),
            stance.q.tobytes(),
            stance.com.tobytes(),
            stance.normals.tobytes(),
        )
    )


def nominal_xy(robot: AthleteModel, stance: Stance, leg: int, nominal: Any = None) -> np.ndarray:
    """The xy [m] a foothold pulls to: ``nominal`` checked, else the leg's hexagon place."""
    if nominal is None:
        return robot.nominal_foot_xy(stance.pose2)[leg]
    try:
        out = np.asarray(nominal, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        out = np.zeros(0)
    if out.shape != (2,) or not np.all(np.isfinite(out)):
        raise InvalidInput(f"nominal must be a finite (x, y) [m], got {nominal!r}")
    return out


@dataclass(frozen=True, eq=False)
class FootholdProblem:
    """Where to put ``leg``'s foot from ``stance`` (chassis fixed): the inputs of Fig. 8.

    Attributes (after validation):
        robot, stance, terrain: the model, the stance the solve starts from, the terrain.
        leg: leg index (a name like ``"leg3"`` is accepted).
        direction: unit ``(2,)`` direction of progress (world xy).
        p: number of candidates wanted (>= 1).
        margin: CoM margin [m] after touch-down (>= 0).
        swing_margin: CoM margin [m] needed while the leg swings.
        lift_height: foot lift [m] of the swing stance (>= 0).
        min_progress: smallest progress [m] (None: no D row).
        pull: weight [1/m] of the pull to ``nominal`` (> 0).
        mu: friction (None: the terrain's layer; a number or ``(6,)``).
        check_torque: verify the swing stance and the candidates with ``contact_forces``.
        regions: the :class:`RegionMap` of ``terrain`` (the cached one if not given).
        reach_margin: margin [m] of the reach polygons (>= 0).
        max_torque: largest accepted torque utilisation [-] (> 0).
        nominal: ``(2,)`` xy [m] the objective pulls to (default: the leg's hexagon place).

    Raises:
        InvalidInput: a bad argument (the message names it and says what is accepted).
        UnknownName: an unknown leg.
    """

    robot: AthleteModel = field(repr=False)
    stance: Stance = field(repr=False)
    leg: int | str
    terrain: Terrain = field(repr=False)
    direction: Any
    p: int = 3
    margin: float = 0.1
    swing_margin: float = 0.05
    lift_height: float = DEFAULT_LIFT_HEIGHT
    min_progress: float | None = 0.0
    pull: float = 0.2
    mu: Any = None
    check_torque: bool = True
    regions: RegionMap | None = field(default=None, repr=False)
    reach_margin: float = 0.05
    max_torque: float = 1.0
    nominal: Any = None

    def __post_init__(self) -> None:
        check_stance(self.robot, self.stance)
        if not isinstance(self.terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(self.terrain).__name__}")
        leg = self.robot.leg_index(self.leg)
        rmap = acceptable_regions(self.terrain) if self.regions is None else self.regions
        if not isinstance(rmap, RegionMap) or rmap.terrain is not self.terrain:
            raise InvalidInput("regions must be a RegionMap built on the same terrain object")
        nominal = nominal_xy(self.robot, self.stance, leg, self.nominal)
        default_nominal = self.nominal is None
        _set(
            self,
            leg=leg,
            direction=_readonly(unit_direction(self.direction)),
            p=positive_int(self.p, "p (number of candidates)"),
            margin=finite(self.margin, "margin [m]", nonneg=True, at_most=MAX_LENGTH),
            swing_margin=finite(self.swing_margin, "swing_margin [m]", at_most=MAX_LENGTH),
            lift_height=finite(
                self.lift_height, "lift_height [m]", nonneg=True, at_most=MAX_LENGTH
            ),
            min_progress=None
            if self.min_progress is None
            else finite(self.min_progress, "min_progress [m]", at_most=MAX_LENGTH),
            pull=finite(self.pull, "pull [1/m]", positive=True, at_most=MAX_WEIGHT),
            mu=check_mu(self.mu),
            check_torque=bool(self.check_torque),
            regions=rmap,
            reach_margin=finite(
                self.reach_margin, "reach_margin [m]", nonneg=True, at_most=MAX_LENGTH
            ),
            max_torque=finite(
                self.max_torque,
                "max_torque [-] (1.0 = the limits)",
                positive=True,
                at_most=MAX_WEIGHT,
            ),
            nominal=_readonly(nominal),
        )
        # the caller's nominal (None: the leg's hexagon place under each stance), for
        # with_stance
        object.__setattr__(self, "_nominal_arg", None if default_nominal else self.nominal)

    def with_stance(self, stance: Stance, leg: int | str, direction: Any) -> FootholdProblem:
        """The problem with these settings (validated once) for another stance, leg, direction.

        Only the new inputs are checked (the stance, the leg, the direction) and the nominal
        foothold is placed under the new stance when this problem's was the default: the same
        problem as constructing it from scratch with these settings (for the warm solvers, which
        solve many stances with one set of settings).

        Raises:
            InvalidInput: a bad stance or direction.
            UnknownName: an unknown leg.
        """
        check_stance(self.robot, stance)
        i = self.robot.leg_index(leg)
        out = object.__new__(FootholdProblem)
        d = out.__dict__
        d.update(self.__dict__)
        nominal = self._nominal_arg
        d.update(
            stance=stance,
            leg=i,
            direction=_readonly(unit_direction(direction)),
            nominal=nominal_xy(self.robot, stance, i) if nominal is None else nominal,
        )
        if nominal is None:
            d["nominal"] = _readonly(d["nominal"])
        return out


@dataclass(frozen=True, eq=False)
class ShiftProblem:
    """A chassis translation after which ``lift_leg`` can be lifted: the shift QP's inputs.

    Attributes (after validation):
        robot, stance, terrain: the model, the stance before the shift, the terrain.
        lift_leg: leg index (a name like ``"leg3"`` is accepted).
        direction: unit ``(2,)`` direction of progress, zeros for the smallest shift (None).
        margin: CoM margin [m] of the swing stance in the other feet's polygon (>= 0).
        lift_height: foot lift [m] (>= 0); clearance: chassis bottom above the terrain [m].
        max_shift, max_dz, trust_dz, pull, pull_z: bounds [m] and weights [1/m] (> 0).
        reach_margin: margin [m] of the reach polygons (>= 0).
        mu, check_torque, max_torque: the force check (as :class:`FootholdProblem`).
        max_iter: linearize-solve-verify passes (>= 1).

    Raises:
        InvalidInput: a bad argument.
        UnknownName: an unknown leg.
    """

    robot: AthleteModel = field(repr=False)
    stance: Stance = field(repr=False)
    lift_leg: int | str
    terrain: Terrain = field(repr=False)
    direction: Any = None
    margin: float = 0.1
    lift_height: float = DEFAULT_LIFT_HEIGHT
    clearance: float = 0.3
    max_shift: float = 1.0
    max_dz: float = 0.3
    trust_dz: float = 0.15
    pull: float = 0.5
    pull_z: float = 2.0
    reach_margin: float = 0.05
    mu: Any = None
    check_torque: bool = True
    max_iter: int = 4
    max_torque: float = 1.0

    def __post_init__(self) -> None:
        check_stance(self.robot, self.stance)
        if not isinstance(self.terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(self.terrain).__name__}")
        d = np.zeros(2) if self.direction is None else unit_direction(self.direction)
        _set(
            self,
            lift_leg=self.robot.leg_index(self.lift_leg),
            direction=_readonly(d),
            margin=finite(self.margin, "margin [m]", nonneg=True, at_most=MAX_LENGTH),
            lift_height=finite(
                self.lift_height, "lift_height [m]", nonneg=True, at_most=MAX_LENGTH
            ),
            clearance=finite(self.clearance, "clearance [m]", nonneg=True, at_most=MAX_LENGTH),
            max_shift=finite(self.max_shift, "max_shift [m]", positive=True, at_most=MAX_LENGTH),
            max_dz=finite(self.max_dz, "max_dz [m]", positive=True, at_most=MAX_LENGTH),
            trust_dz=finite(self.trust_dz, "trust_dz [m]", positive=True, at_most=MAX_LENGTH),
            pull=finite(self.pull, "pull [1/m]", positive=True, at_most=MAX_WEIGHT),
            pull_z=finite(self.pull_z, "pull_z [1/m]", positive=True, at_most=MAX_WEIGHT),
            reach_margin=finite(
                self.reach_margin, "reach_margin [m]", nonneg=True, at_most=MAX_LENGTH
            ),
            mu=check_mu(self.mu),
            check_torque=bool(self.check_torque),
            max_iter=positive_int(self.max_iter, "max_iter"),
            max_torque=finite(
                self.max_torque,
                "max_torque [-] (1.0 = the limits)",
                positive=True,
                at_most=MAX_WEIGHT,
            ),
        )

    def with_stance(self, stance: Stance, lift_leg: int | str, direction: Any) -> ShiftProblem:
        """The problem with these settings (validated once) for another stance, leg, direction.

        Only the new inputs are checked: the same problem as constructing it from scratch
        with these settings (see :meth:`FootholdProblem.with_stance`).

        Raises:
            InvalidInput: a bad stance or direction.
            UnknownName: an unknown leg.
        """
        check_stance(self.robot, stance)
        i = self.robot.leg_index(lift_leg)
        d = np.zeros(2) if direction is None else unit_direction(direction)
        out = object.__new__(ShiftProblem)
        out.__dict__.update(self.__dict__)
        out.__dict__.update(stance=stance, lift_leg=i, direction=_readonly(d))
        return out

    @property
    def options(self) -> dict[str, float]:
        """The QP-building options (keyword arguments of the shift QP's construction)."""
        return {
            "lift_height": self.lift_height,
            "clearance": self.clearance,
            "max_shift": self.max_shift,
            "max_dz": self.max_dz,
            "trust_dz": self.trust_dz,
            "pull": self.pull,
            "pull_z": self.pull_z,
            "reach_margin": self.reach_margin,
        }
