"""The route cost model: its parameters, the thresholds resolved from the robot, corridor prices.

Thresholds (documented in :class:`RouteThresholds`, derived from the robot where possible):

* rollable: ``relief <= roll_height = wheel_radius / 2`` (a wheel rolls over a bump up to
  about half its radius) and ``slope <= roll_slope`` (25 deg: traction reserve of the wheels).
* steppable: ``relief <= step_height - step_margin``, where ``step_height`` is the highest
  ledge the legs can climb, :attr:`athlete_opt.reach_limits.ReachLimits.climb` (0.90 m for the
  shipped robot: see :func:`athlete_opt.reach_limits.reach_limits` for the derivation from
  the leg geometry) and ``step_margin`` (0.05 m) keeps rises the lower planners could take
  only with no margin left out of the route, and
  ``slope <= max_slope`` (35 deg, the design goal) and ``tan(slope) <=`` the lowest friction
  coefficient in the cell (the robot could not stand on steeper ground).
* impassable otherwise.
* unknown: fewer than ``min_known`` (half) of the cell's terrain samples are known, or the
  plane is undetermined. Policy ``RouteCostModel.unknown``: ``"step"`` (default: priced like a
  stepping cell, so the route avoids unknown ground when a known detour is cheap but is not
  blocked by gaps in the data), ``"impassable"`` or ``"roll"``.

Cost per metre of each objective (``c_roll``, ``c_step``; ``inf`` on impassable cells):

* ``"time"`` [s/m]: ``c = (1 + k_slope tan(slope)) / v_roll``, times
  ``step_factor (1 + clip((relief - roll_height) / (step_height - roll_height), 0, 1))`` on
  stepping cells (10x to 20x by default), times ``slippery_factor`` on slippery cells.
* ``"distance"`` [m/m]: 1 on every passable cell.
* ``"energy"`` [kJ/m]: ``m g (c_rr + tan(slope)) / 1000`` (rolling resistance plus climbing
  along the fall line), with the same stepping and slippery multipliers as ``"time"``. Hills
  are therefore dearer than flat ground even when they are rollable.
* an optional ``reward`` layer (same units as the objective, per cell, >= 0) is subtracted:
  ``c' = max(c - reward, 0)``; it never drives a cost below zero and never opens an impassable
  cell.

On fine terrain an edge's swept corridor (:mod:`athlete_opt.route.sweep`) is priced by
:func:`corridor_multiplier`: the stepping multiplier of its relief, or ``bowl_factor`` times
that of its bowl (a depression the footprint sits in), whichever is larger.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.reach_limits import reach_limits
from athlete_opt.route.corridors import Corridors, directed

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = [
    "RouteCostModel",
    "RouteThresholds",
    "corridor_multiplier",
    "corridor_multipliers",
    "resolve_thresholds",
]

FloatArray = NDArray[np.float64]

_UNKNOWN_POLICIES = ("step", "impassable", "roll")


@dataclass(frozen=True)
class RouteCostModel:
    """Parameters of the route cell costs (see the module docstring for the formulas).

    ``None`` fields are derived from the robot (or from the shipped robot's numbers when the
    planner gets no robot).

    Attributes:
        roll_speed: rolling speed on flat ground [m/s]; default the wheel velocity limit times
            the wheel radius (4 rad/s x 0.25 m = 1.0 m/s).
        step_factor: cost multiplier of a stepping cell at the rolling limit [-] (the paper's
            "order of magnitude"); it grows linearly to twice that at ``step_height``.
        slope_time_factor: ``k_slope`` [-], the slow-down on slopes: ``1 + k tan(slope)``.
        max_slope: steepest passable slope [rad] (design goal 35 deg).
        roll_slope: steepest slope rolled without stepping [rad].
        roll_height: largest relief rolled over [m]; default ``wheel_radius / 2``.
        step_height: largest relief (rise) the legs can climb [m]; default
            :attr:`athlete_opt.reach_limits.ReachLimits.climb`.
        step_margin: a relief within this of ``step_height`` [m] is impassable too (>= 0):
            the chassis planner takes a rise at the limit with no reach margin left, and a
            measured relief is uncertain by a few centimetres (camera noise, the plane fit).
            The margin also closes cells that hold only a piece of such a rise, so a gap
            narrower than two cells between such rises can vanish from the grid.
        unknown: policy for unknown cells: ``"step"``, ``"impassable"`` or ``"roll"``.
        min_known: fraction of a cell's terrain samples that must be known [-], in (0, 1].
        slippery_factor: cost multiplier of cells that are mostly slippery [-], >= 1.
        bowl_height: footprint-scale depression [m] (fine terrain only, see
            :func:`~athlete_opt.route.layers.fine_layers`) above which the robot sits in a bowl it
            must climb out of; default ``roll_height``.
        bowl_factor: a bowl costs this many times a stepping rise of the same depth [-], >= 1
            (a rock is one foot's step, a bowl is work for all six).
        corridor_margin: lateral clearance [m] (in total) a swept corridor keeps beyond the
            footprint's diameter: on fine terrain a gap is passable when it is at least
            ``2 footprint_radius + corridor_margin`` wide, wherever it lies on the grid.
        rolling_resistance: ``c_rr`` of the energy objective [-].
        gravity: gravitational acceleration of the energy objective [m/s^2].
        mass: robot mass of the energy objective [kg]; default the model's (850 kg).
    """

    roll_speed: float | None = None
    step_factor: float = 10.0
    slope_time_factor: float = 0.5
    max_slope: float = math.radians(35.0)
    roll_slope: float = math.radians(25.0)
    roll_height: float | None = None
    step_height: float | None = None
    step_margin: float = 0.05
    unknown: str = "step"
    min_known: float = 0.5
    slippery_factor: float = 2.0
    bowl_height: float | None = None
    bowl_factor: float = 3.0
    corridor_margin: float = 0.5
    rolling_resistance: float = 0.15
    gravity: float = 9.81
    mass: float | None = None

    def __post_init__(self) -> None:
        def num(name: str, *, positive: bool = False, nonneg: bool = False) -> None:
            v = getattr(self, name)
            if v is None:
                return
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise InvalidInput(f"RouteCostModel.{name} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise InvalidInput(f"RouteCostModel.{name} must be finite, got {v}")
            if positive and v <= 0:
                raise InvalidInput(f"RouteCostModel.{name} must be > 0, got {v}")
            if nonneg and v < 0:
                raise InvalidInput(f"RouteCostModel.{name} must be >= 0, got {v}")

        for name in ("roll_speed", "step_factor", "roll_height", "step_height", "gravity", "mass"):
            num(name, positive=True)
        num("bowl_height", positive=True)
        num("bowl_factor", positive=True)
        if self.bowl_factor < 1.0:
            raise InvalidInput(f"bowl_factor must be >= 1, got {self.bowl_factor}")
        for name in ("slope_time_factor", "rolling_resistance", "step_margin", "corridor_margin"):
            num(name, nonneg=True)
        num("max_slope", positive=True)
        num("roll_slope", nonneg=True)
        num("min_known", positive=True)
        num("slippery_factor", positive=True)
        if self.max_slope >= 0.5 * math.pi:
            raise InvalidInput(f"max_slope must be < pi/2 rad, got {self.max_slope}")
        if self.roll_slope > self.max_slope:
            raise InvalidInput(
                f"roll_slope ({self.roll_slope:.4g} rad) must not exceed max_slope "
                f"({self.max_slope:.4g} rad)"
            )
        if self.min_known > 1.0:
            raise InvalidInput(f"min_known must be in (0, 1], got {self.min_known}")
        if self.slippery_factor < 1.0:
            raise InvalidInput(f"slippery_factor must be >= 1, got {self.slippery_factor}")
        if self.step_factor < 1.0:
            raise InvalidInput(f"step_factor must be >= 1, got {self.step_factor}")
        if self.unknown not in _UNKNOWN_POLICIES:
            raise UnknownName("unknown-cell policy", self.unknown, _UNKNOWN_POLICIES)
        if (
            self.roll_height is not None
            and self.step_height is not None
            and self.step_height <= self.roll_height
        ):
            raise InvalidInput(
                f"step_height ({self.step_height} m) must exceed roll_height ({self.roll_height} m)"
            )


@dataclass(frozen=True)
class RouteThresholds:
    """The resolved classification thresholds and cost constants of a planner.

    Attributes:
        roll_height: largest relief rolled over [m] (``wheel_radius / 2``).
        step_height: the legs' climbable ledge height [m]; cells whose relief exceeds
            ``step_height - RouteCostModel.step_margin`` are impassable.
        roll_slope: steepest slope rolled [rad].
        max_slope: steepest passable slope [rad].
        roll_speed: rolling speed [m/s].
        mass: robot mass [kg].
        source: ``"robot"`` when derived from an :class:`~athlete_opt.robot.AthleteModel`,
            ``"default"`` when from the shipped robot's constants.
    """

    roll_height: float
    step_height: float
    roll_slope: float
    max_slope: float
    roll_speed: float
    mass: float
    source: str


def resolve_thresholds(model: RouteCostModel, robot: AthleteModel | None) -> RouteThresholds:
    """The thresholds and constants of ``model`` on ``robot`` (None: the shipped robot).

    Raises:
        InvalidInput: ``step_height - step_margin`` does not exceed ``roll_height``.
    """
    lim = reach_limits(robot)
    roll_h, climb = lim.roll_height, lim.climb
    if robot is not None:
        v_wheel = float(robot.velocity_limit[robot.wheel_v_index(0)])
        speed = v_wheel * robot.leg.wheel_radius
        mass = robot.mass
        source = "robot"
    else:
        speed = 4.0 * 0.25  # shipped robot: wheel velocity limit 4 rad/s, radius 0.25 m
        mass = 850.0
        source = "default"
    roll_h = roll_h if model.roll_height is None else float(model.roll_height)
    step_h = climb if model.step_height is None else float(model.step_height)
    if step_h - model.step_margin <= roll_h:
        raise InvalidInput(
            f"step_height ({step_h:.4g} m) less step_margin ({model.step_margin:.4g} m) "
            f"must exceed roll_height ({roll_h:.4g} m)"
        )
    return RouteThresholds(
        roll_height=roll_h,
        step_height=step_h,
        roll_slope=float(model.roll_slope),
        max_slope=float(model.max_slope),
        roll_speed=speed if model.roll_speed is None else float(model.roll_speed),
        mass=mass if model.mass is None else float(model.mass),
        source=source,
    )


def corridor_multiplier(
    relief: FloatArray, bowl: FloatArray, t: RouteThresholds, m: RouteCostModel
) -> FloatArray:
    """Cost multiplier of a corridor: step over its ``relief``, climb out of its ``bowl``.

    ``step_factor (1 + clip((relief - roll_height) / (step_height - roll_height), 0, 1))``
    once the relief needs a step, ``bowl_factor`` times that for a bowl deeper than
    ``bowl_height`` (``inf`` when blocked), the larger of the two; 1 when it rolls.
    """
    span = t.step_height - t.roll_height
    with np.errstate(invalid="ignore"):
        step = np.where(
            relief <= t.roll_height,
            1.0,
            m.step_factor * (1.0 + np.clip((relief - t.roll_height) / span, 0.0, 1.0)),
        )
        bh = t.roll_height if m.bowl_height is None else float(m.bowl_height)
        bowl_m = np.where(
            bowl <= bh,
            1.0,
            m.step_factor * m.bowl_factor * (1.0 + np.clip((bowl - bh) / span, 0.0, 1.0)),
        )
    return np.where(np.isfinite(relief), np.maximum(step, bowl_m), np.inf)


def corridor_multipliers(
    corr: Corridors, t: RouteThresholds, m: RouteCostModel
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Directed corridor multipliers ``(rows, cols, 8)`` and where they are known."""
    mult = directed(corridor_multiplier(corr.relief, corr.bowl, t, m), np.inf)
    known = directed(corr.known, False)
    return mult, known
