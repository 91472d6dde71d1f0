"""Chassis goals: a pose, or an arc of the view horizon; and the lattice heading they give."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2
from athlete_opt.reach_limits import positive

__all__ = ["ChassisGoal", "HorizonGoal", "PoseGoal", "goal_point", "lattice_heading"]

FloatArray = NDArray[np.float64]

HEX = math.pi / 3.0
"""The hexagon's symmetry [rad]: the same six foot spots every 60 deg (legs permuted)."""


def angle_ok(yaw: FloatArray, target: float, tol: float, symmetric: bool) -> NDArray[np.bool_]:
    if tol >= math.pi:
        return np.ones(np.shape(yaw), dtype=bool)
    period = HEX if symmetric else 2.0 * math.pi
    d = (np.asarray(yaw) - target + 0.5 * period) % period - 0.5 * period
    return np.abs(d) <= tol + 1e-12


@dataclass(frozen=True)
class PoseGoal:
    """Reach a chassis pose: centre within ``tolerance`` and yaw within ``yaw_tolerance``.

    Attributes:
        pose: the goal pose.
        tolerance: position tolerance [m] (>= ``step / sqrt(2)`` guarantees a lattice pose).
        yaw_tolerance: yaw tolerance [rad]; ``>= pi`` accepts any yaw. Default half a 15 deg
            bin.
        symmetric: compare yaws modulo 60 deg (the hexagon's symmetry: the same six foot spots
            with the legs permuted). Default False: the actual yaw is compared.
    """

    pose: Pose2
    tolerance: float = 0.25
    yaw_tolerance: float = math.radians(7.5) + 1e-9
    symmetric: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.pose, Pose2):
            raise InvalidInput(f"PoseGoal.pose must be a Pose2, got {type(self.pose).__name__}")
        object.__setattr__(self, "tolerance", positive(self.tolerance, "tolerance [m]"))
        object.__setattr__(
            self,
            "yaw_tolerance",
            positive(self.yaw_tolerance, "yaw_tolerance [rad]", allow_zero=True),
        )

    @property
    def yaw_free(self) -> bool:
        """True if any yaw is accepted."""
        return self.yaw_tolerance >= math.pi

    def distance_xy(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Lower bound [m] of the centre's distance to an accepted position."""
        d = np.hypot(np.asarray(x) - self.pose.x, np.asarray(y) - self.pose.y)
        return np.maximum(d - self.tolerance, 0.0)

    def contains_xy(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]:
        """Whether centres are accepted (ignoring yaw)."""
        d = np.hypot(np.asarray(x) - self.pose.x, np.asarray(y) - self.pose.y)
        return d <= self.tolerance + 1e-12

    def accepts_yaw(self, yaw: ArrayLike) -> NDArray[np.bool_]:
        """Whether yaws [rad] are accepted."""
        return angle_ok(
            np.asarray(yaw, dtype=float), self.pose.yaw, self.yaw_tolerance, self.symmetric
        )

    def contains(self, pose: Pose2) -> bool:
        """Whether ``pose`` satisfies the goal."""
        return bool(self.contains_xy(pose.x, pose.y)) and bool(self.accepts_yaw(pose.yaw))

    def bbox(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] of the accepted centres."""
        t = self.tolerance
        return (self.pose.x - t, self.pose.x + t, self.pose.y - t, self.pose.y + t)


@dataclass(frozen=True)
class HorizonGoal:
    """Reach the view horizon: an arc around ``center_xy`` within ``+-half_angle`` of ``heading``.

    The arc is the part of the horizon circle (e.g. the cameras' range) in the direction of the
    route's heading; it is reached to within ``tolerance``.

    A centre ``p`` is accepted when its distance to the arc ``{center + radius (cos phi,
    sin phi) : |phi - heading| <= half_angle}`` is at most ``tolerance``.

    Attributes:
        center_xy: centre of the horizon circle (usually the robot's position) [m].
        radius: horizon radius [m] (the cameras' ~10 m).
        heading: direction of the arc's middle [rad] (world).
        half_angle: half the arc's angular width [rad], in (0, pi].
        tolerance: distance tolerance to the arc [m].
        yaw: required final yaw [rad], or None for any.
        yaw_tolerance: tolerance on ``yaw`` [rad].
        symmetric: compare yaws modulo 60 deg.
    """

    center_xy: tuple[float, float]
    radius: float
    heading: float
    half_angle: float
    tolerance: float = 0.25
    yaw: float | None = None
    yaw_tolerance: float = math.pi
    symmetric: bool = False

    def __post_init__(self) -> None:
        c = np.asarray(self.center_xy, dtype=float)
        if c.shape != (2,) or not np.all(np.isfinite(c)):
            raise InvalidInput(
                f"HorizonGoal.center_xy must be a finite (x, y), got {self.center_xy!r}"
            )
        object.__setattr__(self, "center_xy", (float(c[0]), float(c[1])))
        object.__setattr__(self, "radius", positive(self.radius, "radius [m]"))
        ha = positive(self.half_angle, "half_angle [rad]")
        if ha > math.pi:
            raise InvalidInput(f"half_angle must be in (0, pi] rad, got {ha}")
        object.__setattr__(self, "half_angle", ha)
        object.__setattr__(self, "tolerance", positive(self.tolerance, "tolerance [m]"))
        try:
            hd = float(self.heading)
        except (TypeError, ValueError):
            raise InvalidInput(f"heading must be a number [rad], got {self.heading!r}") from None
        if not math.isfinite(hd):
            raise InvalidInput(f"heading must be finite, got {hd}")
        object.__setattr__(self, "heading", hd)
        if self.yaw is not None:
            object.__setattr__(self, "yaw", float(self.yaw))
        object.__setattr__(
            self,
            "yaw_tolerance",
            positive(self.yaw_tolerance, "yaw_tolerance [rad]", allow_zero=True),
        )

    @property
    def yaw_free(self) -> bool:
        """True if any yaw is accepted."""
        return self.yaw is None or self.yaw_tolerance >= math.pi

    def arc(self, n: int = 50) -> FloatArray:
        """``(n, 2)`` points [m] along the arc (for plots)."""
        phi = self.heading + np.linspace(-self.half_angle, self.half_angle, n)
        cx, cy = self.center_xy
        return np.column_stack([cx + self.radius * np.cos(phi), cy + self.radius * np.sin(phi)])

    def _arc_distance(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        cx, cy = self.center_xy
        dx = np.asarray(x, dtype=float) - cx
        dy = np.asarray(y, dtype=float) - cy
        rr = np.hypot(dx, dy)
        phi = np.arctan2(dy, dx)
        off = np.abs((phi - self.heading + math.pi) % (2 * math.pi) - math.pi)
        on = off <= self.half_angle
        ends = []
        for s in (-1.0, 1.0):
            a = self.heading + s * self.half_angle
            ends.append(np.hypot(dx - self.radius * math.cos(a), dy - self.radius * math.sin(a)))
        return np.where(on, np.abs(rr - self.radius), np.minimum(*ends))

    def distance_xy(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Lower bound [m] of the centre's distance to an accepted position."""
        return np.maximum(self._arc_distance(x, y) - self.tolerance, 0.0)

    def contains_xy(self, x: ArrayLike, y: ArrayLike) -> NDArray[np.bool_]:
        """Whether centres are accepted (ignoring yaw)."""
        return self._arc_distance(x, y) <= self.tolerance + 1e-12

    def accepts_yaw(self, yaw: ArrayLike) -> NDArray[np.bool_]:
        """Whether yaws [rad] are accepted."""
        if self.yaw is None:
            return np.ones(np.shape(yaw), dtype=bool)
        return angle_ok(np.asarray(yaw, dtype=float), self.yaw, self.yaw_tolerance, self.symmetric)

    def contains(self, pose: Pose2) -> bool:
        """Whether ``pose`` satisfies the goal."""
        return bool(self.contains_xy(pose.x, pose.y)) and bool(self.accepts_yaw(pose.yaw))

    def bbox(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] enclosing the accepted centres."""
        pts = self.arc(181)
        t = self.tolerance
        return (
            float(pts[:, 0].min() - t),
            float(pts[:, 0].max() + t),
            float(pts[:, 1].min() - t),
            float(pts[:, 1].max() + t),
        )


ChassisGoal = PoseGoal | HorizonGoal


def goal_point(goal: Any) -> tuple[float, float]:
    """The goal's pose, or the middle of its horizon arc [m]."""
    if isinstance(goal, PoseGoal):
        return goal.pose.x, goal.pose.y
    cx, cy = goal.center_xy
    return cx + goal.radius * math.cos(goal.heading), cy + goal.radius * math.sin(goal.heading)


def lattice_heading(start: Pose2, goal: Any) -> float:
    """Direction [rad] of the lattice's first axis: from ``start`` towards the goal region.

    The straight line to a goal straight ahead is then a lattice line (a plan on terrain that
    is uniform across the travel direction has no reason to leave it). 0 when the start is (as
    good as) on the goal.
    """
    tx, ty = goal_point(goal)
    dx, dy = tx - start.x, ty - start.y
    if math.hypot(dx, dy) <= 1e-6:
        return 0.0
    return math.atan2(dy, dx)
