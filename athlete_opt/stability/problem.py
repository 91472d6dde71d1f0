"""The contact-force problem: a stance and its friction, checked once.

See :class:`ContactForceProblem` and :func:`~athlete_opt.stability.contact_forces`.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from athlete_opt._checks import MAX_MU
from athlete_opt.errors import InvalidInput
from athlete_opt.stability.lookup import GridLookup

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = ["DEFAULT_MU", "MAX_FACETS", "ContactForceProblem", "feet_friction"]

#: Friction coefficient [-] used when neither ``mu`` nor a terrain is given: a conservative
#: value for a locked rubber-tyred wheel on dry regolith or rock (the robot model's torque facts
#: in ``robot_model/README.md`` are stated for it).
DEFAULT_MU = 0.5
#: Most facets of a friction pyramid (the QP grows with them; proxqp aborts the process on
#: thousands).
MAX_FACETS = 64

_N_LEGS = 6


def feet_friction(stance: Stance, terrain: Terrain, mu: Any = None) -> Any:
    """``mu`` if given, else the terrain's friction ``(6,)`` under each foot (NaN off the map).

    What :func:`~athlete_opt.stability.contact_forces` looks up with ``terrain=`` and
    ``mu=None``, for callers that check stances they built on the terrain themselves (no
    surface check, one lookup they can reuse).
    """
    if mu is not None:
        return mu
    return GridLookup(terrain).frictions(stance.feet[:, :2])


#: The feet in contact of each contact pattern (``stance.contacts`` as a tuple of bools).
_LEGS_OF: dict[tuple[bool, ...], tuple[int, ...]] = {}


@dataclass(frozen=True, eq=False)
class ContactForceProblem:
    """The inputs of :func:`~athlete_opt.stability.contact_forces`, validated once.

    Attributes:
        robot, stance: the model and the stance (its contacts choose the loaded feet).
        mu: friction as given (None: the terrain's layer, else :data:`DEFAULT_MU`).
        terrain: terrain of the friction layer and of the surface check (or None).
        q: configuration as given (None: ``stance.q``).
        min_normal: minimum normal force per foot [N], >= 0.
        facets: facets of each friction pyramid, in [3, :data:`MAX_FACETS`].
        objective: ``"min_max"`` or ``"quadratic"``.
        regularization: weight of ``|f / F0|^2`` [-], > 0.
        surface_tol: with ``terrain``: largest gap [m] between a foot in contact and the surface.
        legs: (derived) the legs in contact.
        mus: (derived) ``(6,)`` friction per foot (NaN where not in contact).
        config: (derived) the ``(nq,)`` configuration used.

    Raises:
        InvalidInput: a bad number, shape or type; a foot in contact off the terrain surface
            by more than ``surface_tol``; a foot in contact off the map with ``mu=None``.
    """

    robot: AthleteModel = field(repr=False)
    stance: Stance = field(repr=False)
    mu: Any = None
    terrain: Terrain | None = field(default=None, repr=False)
    q: Any = field(default=None, repr=False)
    min_normal: float = 50.0
    facets: int = 4
    objective: str = "min_max"
    regularization: float = 1e-3
    surface_tol: float = 0.2
    legs: tuple[int, ...] = field(init=False, default=())
    mus: np.ndarray = field(init=False, repr=False, default=None)  # type: ignore[assignment]
    config: np.ndarray = field(init=False, repr=False, default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        qq = _check_arguments(
            self.robot,
            self.stance,
            self.q,
            self.objective,
            self.min_normal,
            self.facets,
            self.regularization,
            self.terrain,
            self.surface_tol,
        )
        legs = self.stance.contact_legs
        mus = (
            _friction_coefficients(self.stance, legs, self.mu, self.terrain)
            if legs
            else np.full(_N_LEGS, np.nan)
        )
        mus.flags.writeable = False
        for k, v in (
            ("legs", legs),
            ("mus", mus),
            ("config", qq),
            ("min_normal", float(self.min_normal)),
            ("facets", int(self.facets)),
            ("regularization", float(self.regularization)),
        ):
            object.__setattr__(self, k, v)

    @classmethod
    def from_checked(
        cls, robot: AthleteModel, stance: Stance, mu: float | np.ndarray
    ) -> ContactForceProblem:
        """The default problem of a stance a caller built from checked inputs (no re-validation).

        For the feasibility core, which checks stances derived from a validated one
        (``with_foot``, ``lifted``, ``with_chassis``) with a friction it already validated or
        looked up: the stance's robot, shapes and finiteness hold by construction, so only the
        friction of the feet in contact is checked (finite, in ``[0, MAX_MU]``); anything else
        goes through the full validation (and its error messages).

        Args:
            robot: the model ``stance`` was built with.
            stance: the stance.
            mu: a number or ``(6,)`` per foot.
        """
        c = stance.contacts.tolist()
        legs = _LEGS_OF.get(tuple(c))
        if legs is None:
            legs = _LEGS_OF[tuple(c)] = tuple(i for i in range(_N_LEGS) if c[i])
        if isinstance(mu, (float, int)) and not isinstance(mu, bool):
            ml = [float(mu)] * _N_LEGS
        elif isinstance(mu, np.ndarray) and mu.shape == (_N_LEGS,):
            ml = mu.tolist()
        else:
            return cls(robot, stance, mu)
        if stance.robot is not robot or not all(0.0 <= ml[i] <= MAX_MU for i in legs):
            return cls(robot, stance, mu)  # raises with the full message (NaN fails the test)
        nan = math.nan
        mus = np.array([float(ml[i]) if c[i] else nan for i in range(_N_LEGS)])
        mus.flags.writeable = False
        out = object.__new__(cls)
        d = out.__dict__
        d.update(_DEFAULTS)
        d.update(robot=robot, stance=stance, mu=mu, legs=legs, mus=mus, config=stance.q)
        return out


_DEFAULTS = {
    f.name: f.default
    for f in fields(ContactForceProblem)
    if f.default is not MISSING  # robot, stance: set by from_checked
}


def _friction_coefficients(
    stance: Stance, legs: tuple[int, ...], mu: float | np.ndarray | None, terrain: Terrain | None
) -> np.ndarray:
    out = np.full(_N_LEGS, np.nan)
    if mu is None:
        if terrain is None:
            out[list(legs)] = DEFAULT_MU
        else:
            vals = GridLookup(terrain).frictions(stance.feet[list(legs), :2])
            if not np.all(np.isfinite(vals)):
                raise InvalidInput(
                    "a foot in contact is off the terrain map, so its friction is unknown; "
                    "pass mu explicitly or a terrain that covers the stance"
                )
            out[list(legs)] = vals
        return out
    m = np.asarray(mu, dtype=float)
    if m.ndim == 0:
        m = np.full(_N_LEGS, float(m))
    if m.shape != (_N_LEGS,):
        raise InvalidInput(f"mu must be a number or a (6,) array per foot, got shape {m.shape}")
    sel = m[list(legs)]
    if not np.all(np.isfinite(sel)) or np.any(sel < 0.0) or np.any(sel > MAX_MU):
        raise InvalidInput(
            f"mu must be finite, in [0, {MAX_MU:g}], for the feet in contact, got {sel}"
        )
    out[list(legs)] = sel
    return out


_WEIGHTS: dict[int, tuple[object, float]] = {}


def _weight(robot: AthleteModel) -> float:
    """``m g`` [N] of the robot model (computed once per model)."""
    hit = _WEIGHTS.get(id(robot.model))
    if hit is None or hit[0] is not robot.model:
        w = robot.mass * float(np.linalg.norm(robot.model.gravity.linear))
        hit = _WEIGHTS[id(robot.model)] = (robot.model, w)
    return hit[1]


def _number(v: object, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise InvalidInput(f"{name} must be a number, got {v!r}")
    if not math.isfinite(v):
        raise InvalidInput(f"{name} must be finite, got {v}")
    return float(v)


def _check_arguments(
    robot: AthleteModel,
    stance: Stance,
    q: np.ndarray | None,
    objective: str,
    min_normal: float,
    facets: int,
    regularization: float,
    terrain: Terrain | None,
    surface_tol: float,
) -> np.ndarray:
    """Validate :func:`contact_forces`' arguments; the configuration to use."""
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

    if not isinstance(stance, Stance):
        raise InvalidInput(f"stance must be a Stance, got {type(stance).__name__}")
    if stance.robot.model.nq != robot.model.nq:
        raise InvalidInput("the stance belongs to a robot with a different model")
    if objective not in ("min_max", "quadratic"):
        raise InvalidInput(f"objective must be 'min_max' or 'quadratic', got {objective!r}")
    weight = _weight(robot)
    if not 0.0 <= _number(min_normal, "min_normal [N]") <= weight:
        raise InvalidInput(
            f"min_normal must be in [0, {weight:.0f}] N (the robot's weight), got {min_normal}"
        )
    if not 0.0 < _number(regularization, "regularization") <= 1e6:
        raise InvalidInput(f"regularization must be in (0, 1e6], got {regularization}")
    if (
        isinstance(facets, bool)
        or not isinstance(facets, (int, np.integer))
        or not 3 <= facets <= MAX_FACETS
    ):
        raise InvalidInput(f"facets must be an integer in [3, {MAX_FACETS}], got {facets!r}")
    if q is None:
        qq = stance.q
    else:
        qq = np.asarray(q, dtype=float)
        if qq.shape != (robot.model.nq,) or not np.all(np.isfinite(qq)):
            raise InvalidInput(f"q must be a finite ({robot.model.nq},) array, got {qq.shape}")
    if terrain is not None:
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain or None, got {type(terrain).__name__}")
        if _number(surface_tol, "surface_tol [m]") < 0.0:
            raise InvalidInput(f"surface_tol must be >= 0 [m], got {surface_tol}")
        legs = list(stance.contact_legs)
        if legs:
            feet = stance.feet[legs]
            z = GridLookup(terrain).heights(feet[:, :2])  # bitwise terrain.height_at
            gap = [f - h for f, h in zip(feet[:, 2].tolist(), z, strict=True)]
            bad = [n for n, v in enumerate(gap) if math.isfinite(v) and abs(v) > surface_tol]
            if bad:
                r = bad[0]
                where = "above" if gap[r] > 0 else "below"
                raise InvalidInput(
                    f"foot {legs[r]} is in contact but {abs(gap[r]):.3f} m {where} the terrain "
                    f"(surface at z = {z[r]:.3f} m, tolerance {surface_tol:g} m): put it on the "
                    "surface, clear its contact flag, or pass terrain=None with mu"
                )
    return qq
