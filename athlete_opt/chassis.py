"""Chassis planner: A* over chassis poses with the six feet frozen in the nominal hexagon.

The chassis planner (paper, "Chassis planner") plans within the cameras' view: the robot is a
rigid hexagon of seven points, the chassis centre and six feet at the nominal foot radius
(:meth:`~athlete_opt.robot.AthleteModel.nominal_foot_xy`), and it moves by translations in many
directions (it is omnidirectional) and rotations in place.

Lattice
    States are chassis poses ``(x0 + i s, y0 + j s, yaw0 + k dtheta)`` anchored at the start
    pose ``(x0, y0, yaw0)``: ``s = step`` (0.25 m) and ``dtheta = 2 pi / n_yaw`` (15 deg). The
    primitives are world-frame translations to the 8 (or 16, adding the "knight" moves
    ``(2, 1)``, ...) neighbouring lattice points, independent of the yaw, and rotations in place
    by ``+-dtheta``. Every output pose is therefore exactly one primitive from the previous one.

    The hexagon is invariant under a 60 deg rotation (the legs are permuted), and every cost
    and constraint below is a symmetric function of the six feet. When the goal accepts any
    yaw (``yaw_tolerance >= pi``) or compares yaw modulo 60 deg (``symmetric=True``), the search
    therefore merges yaw ``k`` and ``k + n_yaw / 6`` (6x fewer states); the output poses still
    carry the actual, continuous yaw (``yaw0`` plus the sum of the rotations, not wrapped) and
    the per-leg events are those of the actual legs.

Cost of a primitive [m]
    ``sum over the six feet of (distance travelled + elevation_weight * elevation change
    + event_penalty * [the foot meets an elevation event] + terrain_penalty * [the foot enters
    undesirable terrain]) + adjacent_penalty * (number of adjacent feet pairs that both meet an
    event)``. The elevation change is the total variation ``sum |h_{q+1} - h_q|`` of the
    terrain height (bilinear, as :meth:`~athlete_opt.terrain.Terrain.height_at`) sampled along
    the foot's track (segment or arc) every ``delta = min(max(resolution, 0.05), event_window /
    2)`` metres or less. Undesirable terrain: slope above ``undesirable_slope``, slippery, or
    unknown cells, at any sample after the first.

Elevation events
    A rise or drop the wheel cannot roll over: two samples of a foot's track at most
    ``event_window`` (the wheel diameter, 0.5 m) apart along it whose height difference
    exceeds ``event_height + gap * tan(roll_slope)`` (``event_height`` = half the wheel radius,
    0.125 m: a wheel rolls over a bump of half its radius and up ramps of ``roll_slope``,
    25 deg). In the search, a foot meets an event in a primitive when such a pair *ends* inside
    the primitive; the track is extended backwards by one window (along the primitive's own
    direction) so that a face straddling two primitives is seen by the later one; on a
    straight run of primitives every sample pair belongs to exactly one primitive. In a plan,
    :attr:`ChassisPlan.events` are the maximal runs of such samples along each foot's whole
    continuous track, runs closer than ``merge_distance`` (1 m) being one event (one lift
    carries the wheel over a rock).

Hard constraints, on conservative height envelopes so that they hold at every intermediate pose
    * belly: the highest terrain under the chassis disk (radius :attr:`ChassisPlanner.
      chassis_radius`, the chassis cylinder's) minus the mean foot height must stay below
      ``belly_limit = hip_height - chassis_half_thickness - belly_margin`` (1.025 m: the chassis
      rides level at the nominal hip height above the mean foot height);
    * reach: every foot's height minus the mean foot height must lie within
      ``[limits.drop, limits.rise]`` (:func:`reach_limits`, -1.19 / +0.75 m), which implies
      that any two feet differ by at most ``limits.spread`` (1.94 m); the spread is checked too.
    The envelopes: terrain height anywhere within ``delta`` of a sample lies between the min and
    max of the cells within ``e = floor(1.5 + delta / resolution)`` cells of the sample's
    nearest cell; each foot's envelope over a primitive is the min / max over its samples, and
    the constraints are checked on the worst combination of those per-foot bounds (e.g.
    ``hi_m - (hi_m + sum_{n != m} lo_n) / 6 <= rise``). Under the chassis, the max over cells
    within ``chassis_radius + delta / 2 + 2.12 resolution`` of the centre samples' nearest
    cells bounds the terrain under the disk anywhere along the primitive. Feet on fully
    unknown ground are left out of the constraints (they are penalised instead); feet and
    centre must stay on the map.

Heuristic (admissible and consistent)
    ``h(pose) = 6 * d(centre, goal region)``, where ``d`` is a lower bound of the distance from
    the chassis centre to any centre the goal accepts. Proof: every cost term is >= 0 except
    the distance term, so a path's cost is at least the total distance travelled by the feet.
    The chassis centre is the centroid of the six feet (regular hexagon, any yaw), so over any
    path ``sum_m |travel of foot m| >= sum_m |p_m(end) - p_m(start)| >= |sum_m (p_m(end) -
    p_m(start))| = 6 |c(end) - c(start)| >= 6 d(c(start), goal)``; rotations in place move the
    feet but not the centre, which only makes the bound looser. Each primitive costs at least
    ``6 |delta c|`` and ``d`` is 1-Lipschitz, so ``h`` is also consistent (no node is re-opened).

Replanning
    Per-terrain maps (packed bilinear corners, elevation envelopes, the belly max filter, flags)
    are cached per terrain object (the last four), and primitive costs are computed lazily,
    vectorised over tiles of 8 x 8 lattice states of one yaw class, only where the search goes.
    A new :meth:`ChassisPlanner.plan` from a new pose on new terrain (``terrain=`` or
    :meth:`ChassisPlanner.with_terrain`) costs the maps (~10-50 ms for 260 x 260 cells) plus
    the search: 0.02-0.8 s for a 10 m horizon on 0.1 m boulder fields
    (``benchmarks/bench_chassis.py``).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.geometry import Pose2
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = [
    "ChassisCostModel",
    "ChassisPlan",
    "ChassisPlanner",
    "ElevationEvent",
    "HorizonGoal",
    "PoseGoal",
    "Primitive",
    "ReachLimits",
    "reach_limits",
]

FloatArray = NDArray[np.float64]

# The shipped robot's numbers (robot_model/README.md), used when no AthleteModel is given.
_DEFAULT_LEG = {
    "hip_radius": 1.375,
    "hip_offset": 0.2,
    "thigh": 1.1,
    "shin": 1.1,
    "fork": 0.3,
    "wheel_radius": 0.25,
}
_DEFAULT_CHASSIS_RADIUS = 1.15
_DEFAULT_CHASSIS_HALF_THICKNESS = 0.175
_DEFAULT_FOOT_RADIUS = 2.5
_DEFAULT_HIP_HEIGHT = 1.3
_N_LEGS = 6
_HEX = math.pi / 3.0


# ---------------------------------------------------------------------------------------------
# reach limits (shared with the route planner)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReachLimits:
    """How far the feet of a nominal stance can be above / below each other [m].

    Attributes:
        rise: highest a foot may be above the mean foot height (> 0).
        drop: lowest a foot may be below the mean foot height (< 0).
        spread: largest height difference between any two feet, ``rise - drop``.
        climb: highest ledge the robot can climb, ``min(6/5 rise, -6/5 drop, spread)``.
        roll_height: highest bump a wheel rolls over, half the wheel radius.
        hip_height: chassis (hip plane) height above the mean foot height used.
        foot_radius: foot distance from the chassis centre used.
        extension_margin: slack kept short of full leg extension.
        source: ``"ik"`` (checked with the robot's closed-form IK) or ``"geometry"`` (closed
            form from the link lengths).
    """

    rise: float
    drop: float
    spread: float
    climb: float
    roll_height: float
    hip_height: float
    foot_radius: float
    extension_margin: float
    source: str


def reach_limits(
    robot: AthleteModel | None = None,
    hip_height: float | None = None,
    foot_radius: float | None = None,
    extension_margin: float = 0.05,
) -> ReachLimits:
    """Derive the feet's vertical reach in the nominal stance from the leg geometry.

    With the chassis level at ``H = hip_height`` above the mean foot height and a foot at
    ``R = foot_radius`` from the chassis centre, radially below its hip (the nominal hexagon),
    the ankle is ``rho = R - hip_radius - hip_offset`` (0.925 m) horizontally from the
    hip-pitch axis and ``a = ankle_to_ground`` (0.55 m) above the contact point. For a foot at
    height ``delta`` relative to the mean foot height:

    * drop: the ankle must be within ``L - m`` of the hip-pitch axis (``L = thigh + shin``,
      ``m = extension_margin``): ``(H - a - delta)^2 + rho^2 <= (L - m)^2``, so
      ``delta >= drop = H - a - sqrt((L - m)^2 - rho^2)`` (-1.19 m);
    * rise: a stance leg pushes down on its wheel, so its ankle must not rise above the
      hip-pitch axis: ``delta <= rise = H - a`` (+0.75 m). The bare kinematics would allow
      ~2.7 m, the leg reaching upward like an arm, which is no stance;
    * spread: any two feet differ by at most ``rise - drop`` (1.94 m);
    * climb: going up a ledge of height ``h``, the first foot on top with five below is
      ``5 h / 6`` above the mean and the last foot below with five on top ``5 h / 6`` below it,
      so ``h <= climb = min(6/5 rise, -6/5 drop, spread)`` (0.90 m);
    * roll_height: a wheel rolls over a bump up to half its radius (0.125 m).

    With a robot, the drop is confirmed with :meth:`~athlete_opt.robot.AthleteModel.
    leg_ik_batch` (joint limits included); if the IK stops short of the closed form, the IK
    value is used.

    Args:
        robot: the robot; None uses the shipped robot's link lengths.
        hip_height: hip plane above the mean foot height [m]; default the nominal 1.3 m.
        foot_radius: foot distance from the chassis centre [m]; default the nominal 2.5 m.
        extension_margin: slack short of full extension [m], >= 0.

    Returns:
        The :class:`ReachLimits`.

    Raises:
        InvalidInput: non-positive or non-finite arguments, or a stance the legs cannot reach
            at all.
    """
    if robot is not None:
        g = robot.leg
        leg = {
            "hip_radius": g.hip_radius,
            "hip_offset": g.hip_offset,
            "thigh": g.thigh,
            "shin": g.shin,
            "fork": g.fork,
            "wheel_radius": g.wheel_radius,
        }
        h_nom = robot.NOMINAL_HIP_HEIGHT
        r_nom = robot.NOMINAL_FOOT_RADIUS
    else:
        leg = dict(_DEFAULT_LEG)
        h_nom, r_nom = _DEFAULT_HIP_HEIGHT, _DEFAULT_FOOT_RADIUS
    hh = _positive(h_nom if hip_height is None else hip_height, "hip_height [m]")
    rf = _positive(r_nom if foot_radius is None else foot_radius, "foot_radius [m]")
    margin = _positive(extension_margin, "extension_margin [m]", allow_zero=True)
    a2g = leg["fork"] + leg["wheel_radius"]
    rho = rf - leg["hip_radius"] - leg["hip_offset"]
    reach = leg["thigh"] + leg["shin"] - margin
    if reach <= abs(rho):
        raise InvalidInput(
            f"foot_radius {rf:g} m is beyond the legs' reach ({reach + abs(rho):.3g} m from the "
            "centre); use a smaller foot_radius"
        )
    rise = hh - a2g
    drop = hh - a2g - math.sqrt(reach * reach - rho * rho)
    source = "geometry"
    if robot is not None:
        from athlete_opt.geometry import se3_from_pose2

        chassis = se3_from_pose2(Pose2(0.0, 0.0, 0.0), hh)
        zs = np.linspace(drop - 0.05, rise, 801)
        targets = np.column_stack([np.full_like(zs, rf), np.zeros_like(zs), zs])
        _, _, ok = robot.leg_ik_batch(0, chassis, targets, extension_margin=margin)
        if not ok.any():
            raise InvalidInput(
                f"no foot height is reachable at foot_radius {rf:g} m with the hips "
                f"{hh:g} m up; check the stance"
            )
        # lowest height of the reachable run that contains the nominal (mean) foot height
        nominal = int(np.argmin(np.abs(zs)))
        if ok[nominal]:
            k = nominal
            while k > 0 and ok[k - 1]:
                k -= 1
            if k > 0:  # refine between the last unreachable and the first reachable height
                fine = np.linspace(zs[k - 1], zs[k], 201)
                tf = np.column_stack([np.full_like(fine, rf), np.zeros_like(fine), fine])
                okf = robot.leg_ik_batch(0, chassis, tf, extension_margin=margin)[2]
                drop = max(drop, float(fine[int(np.argmax(okf))]))
            else:
                drop = max(drop, float(zs[0]))
        source = "ik"
    if rise <= 0.0:
        raise InvalidInput(
            f"hip_height {hh:g} m puts the ankles above the hips: the feet cannot rise; use "
            "a larger hip_height"
        )
    spread = rise - drop
    climb = min(1.2 * rise, -1.2 * drop, spread)
    return ReachLimits(
        rise=rise,
        drop=drop,
        spread=spread,
        climb=climb,
        roll_height=0.5 * leg["wheel_radius"],
        hip_height=hh,
        foot_radius=rf,
        extension_margin=margin,
        source=source,
    )


def _positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InvalidInput(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {v}")
    return v


# ---------------------------------------------------------------------------------------------
# goals
# ---------------------------------------------------------------------------------------------


def _angle_ok(yaw: FloatArray, target: float, tol: float, symmetric: bool) -> NDArray[np.bool_]:
    if tol >= math.pi:
        return np.ones(np.shape(yaw), dtype=bool)
    period = _HEX if symmetric else 2.0 * math.pi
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
        object.__setattr__(self, "tolerance", _positive(self.tolerance, "tolerance [m]"))
        object.__setattr__(
            self,
            "yaw_tolerance",
            _positive(self.yaw_tolerance, "yaw_tolerance [rad]", allow_zero=True),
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
        return _angle_ok(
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
        object.__setattr__(self, "radius", _positive(self.radius, "radius [m]"))
        ha = _positive(self.half_angle, "half_angle [rad]")
        if ha > math.pi:
            raise InvalidInput(f"half_angle must be in (0, pi] rad, got {ha}")
        object.__setattr__(self, "half_angle", ha)
        object.__setattr__(self, "tolerance", _positive(self.tolerance, "tolerance [m]"))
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
            _positive(self.yaw_tolerance, "yaw_tolerance [rad]", allow_zero=True),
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
        return _angle_ok(np.asarray(yaw, dtype=float), self.yaw, self.yaw_tolerance, self.symmetric)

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


# ---------------------------------------------------------------------------------------------
# cost model and results
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChassisCostModel:
    """Weights and thresholds of the chassis primitive cost (see the module docstring).

    All penalties are in metres of foot travel. ``None`` fields are derived from the robot.

    The penalties are charged per length of foot track, so a straight run costs the same
    whatever the primitives it is cut into (short king moves or long knight moves): nothing but
    the terrain and the distance makes a plan turn or weave.

    Attributes:
        elevation_weight: weight of a foot's elevation change [m/m].
        event_penalty: per ``event_window`` of foot track that ends a steep sample pair [m]
            (a lift: a sharp ledge crossed head-on is about one window + the face).
        adjacent_penalty: per ``event_window`` of track over which two adjacent feet are
            both lifted at the same sample [m] (lifting two neighbours at once is hard to keep
            stable).
        terrain_penalty: per metre of foot track in undesirable terrain [m/m].
        undesirable_slope: slope above which terrain is undesirable [rad].
        event_height: rise the wheel rolls over [m]; default half the wheel radius.
        event_window: horizontal span over which a rise counts [m]; default the wheel diameter.
        roll_slope: ramp rolled without an event [rad].
        merge_distance: events of one foot closer than this along its track are one event
            [m] (one lift carries the wheel over a rock); default four wheel radii.
        belly_margin: clearance kept below the chassis belly [m].
    """

    elevation_weight: float = 1.0
    event_penalty: float = 10.0
    adjacent_penalty: float = 10.0
    terrain_penalty: float = 8.0
    undesirable_slope: float = math.radians(20.0)
    event_height: float | None = None
    event_window: float | None = None
    roll_slope: float = math.radians(25.0)
    merge_distance: float | None = None
    belly_margin: float = 0.10

    def __post_init__(self) -> None:
        for name in (
            "elevation_weight",
            "event_penalty",
            "adjacent_penalty",
            "terrain_penalty",
            "belly_margin",
            "roll_slope",
        ):
            _positive(getattr(self, name), f"ChassisCostModel.{name}", allow_zero=True)
        for name in ("event_height", "event_window", "merge_distance"):
            if getattr(self, name) is not None:
                _positive(getattr(self, name), f"ChassisCostModel.{name}")
        s = _positive(self.undesirable_slope, "ChassisCostModel.undesirable_slope")
        if s >= 0.5 * math.pi or self.roll_slope >= 0.5 * math.pi:
            raise InvalidInput("undesirable_slope and roll_slope must be < pi/2 rad")


@dataclass(frozen=True)
class ElevationEvent:
    """A stretch of one foot's track that the wheel cannot roll over (it needs a lift).

    Attributes:
        leg: leg index 0..5.
        first_primitive, last_primitive: indices into :attr:`ChassisPlan.primitives` of the
            primitives the stretch spans.
        s_start, s_end: arc length [m] along the foot's track.
        xy_start, xy_end: world positions [m] where it starts and ends.
        rise: largest height difference [m] between two samples within ``event_window``.
    """

    leg: int
    first_primitive: int
    last_primitive: int
    s_start: float
    s_end: float
    xy_start: tuple[float, float]
    xy_end: tuple[float, float]
    rise: float


@dataclass(frozen=True)
class Primitive:
    """One move of a chassis plan.

    Attributes:
        kind: ``"translate"`` or ``"rotate"``.
        dx, dy: world-frame translation [m] (0 for rotations).
        dyaw: rotation [rad] (0 for translations).
        cost: the primitive's cost [m].
        distance: total distance travelled by the six feet [m].
        elevation: total elevation change passed over by the six feet [m].
        event_legs: legs whose track meets an elevation event in this primitive.
        undesirable_legs: legs entering undesirable terrain.
        adjacent_pairs: number of adjacent pairs both in ``event_legs``.
    """

    kind: str
    dx: float
    dy: float
    dyaw: float
    cost: float
    distance: float
    elevation: float
    event_legs: tuple[int, ...]
    undesirable_legs: tuple[int, ...]
    adjacent_pairs: int


@dataclass
class ChassisPlan:
    """Result of :meth:`ChassisPlanner.plan`.

    Attributes:
        status: ``OK``, ``NO_PATH`` (start infeasible, goal unreachable or empty),
            ``NODE_LIMIT`` or ``TIMEOUT``.
        poses: chassis poses, the start first; consecutive poses are one primitive apart. For
            ``NODE_LIMIT`` / ``TIMEOUT`` the path to the explored pose closest to the goal.
        primitives: the moves between consecutive poses.
        cost: sum of the primitives' costs [m]; ``inf`` for ``NO_PATH``; for ``NODE_LIMIT`` /
            ``TIMEOUT`` the cost of the partial ``poses``.
        expansions: states expanded by A*.
        solve_time: wall time of :meth:`ChassisPlanner.plan` [s].
        events: per leg (6 tuples) the :class:`ElevationEvent` of its track along the plan.
        foot_tracks: ``(6, n, 3)`` sampled foot tracks (x, y, terrain z; NaN unknown) [m].
        center_track: ``(n, 2)`` chassis centre at the same samples [m].
        cost_terms: the cost split into ``distance``, ``elevation``, ``events``,
            ``adjacent`` and ``terrain`` [m].
        goal: the goal searched for.
        message: human-readable explanation.
        setup_time: time spent building terrain maps and primitive tiles [s].
        tiles: number of primitive tiles computed.
        yaw_symmetric: whether the search merged yaws 60 deg apart.
        lattice_heading: direction [rad] (world) of the lattice's first axis: from the start
            towards the goal (0 for :meth:`ChassisPlanner.evaluate`); translations are
            lattice moves in that frame.
        terrain: the terrain planned on (for plots).
        foot_radius: nominal foot radius [m] (for plots).
    """

    status: Status
    poses: list[Pose2]
    primitives: list[Primitive]
    cost: float
    expansions: int
    solve_time: float
    events: tuple[tuple[ElevationEvent, ...], ...]
    foot_tracks: FloatArray
    center_track: FloatArray
    cost_terms: dict[str, float]
    goal: Any
    message: str = ""
    setup_time: float = 0.0
    tiles: int = 0
    yaw_symmetric: bool = False
    lattice_heading: float = 0.0
    terrain: Terrain | None = field(default=None, repr=False)
    foot_radius: float = _DEFAULT_FOOT_RADIUS

    @property
    def success(self) -> bool:
        """True when ``status`` is ``OK``."""
        return self.status.success

    @property
    def nodes_expanded(self) -> int:
        """Alias of :attr:`expansions` (the name :class:`~athlete_opt.route.RoutePlan` uses)."""
        return self.expansions

    @property
    def legs_with_events(self) -> tuple[int, ...]:
        """Legs with at least one elevation event, ascending."""
        return tuple(i for i in range(_N_LEGS) if self.events[i])

    @property
    def n_events(self) -> int:
        """Total number of foot elevation events."""
        return sum(len(e) for e in self.events)

    @property
    def all_events(self) -> list[ElevationEvent]:
        """Every event, sorted by where it starts along the plan."""
        return sorted(
            (e for leg in self.events for e in leg), key=lambda e: (e.first_primitive, e.leg)
        )


# ---------------------------------------------------------------------------------------------
# terrain maps and the primitive kernel
# ---------------------------------------------------------------------------------------------


class _Maps:
    """Per-terrain lookup tables: flat arrays over the terrain grid padded by ``pad`` cells.

    The padding (edge-replicated heights, flagged off-map) lets every foot sample of a chassis
    whose centre is on the map be looked up without bounds checks.
    """

    def __init__(
        self,
        terrain: Terrain,
        delta: float,
        chassis_radius: float,
        undesirable_slope: float,
        reach: float,
    ) -> None:
        from scipy.ndimage import maximum_filter, maximum_filter1d, minimum_filter

        z = np.asarray(terrain.elevation, dtype=float)
        known = np.asarray(terrain.known, dtype=bool)
        res = terrain.resolution
        self.terrain = terrain
        pad = int(math.ceil(reach / res)) + 3
        self.pad = pad
        rows, cols = z.shape
        self.rows, self.cols = rows + 2 * pad, cols + 2 * pad
        self.res = res
        self.inv = 1.0 / res
        # world position of padded cell [0, 0]
        self.ox = terrain.origin[0] - pad * res
        self.oy = terrain.origin[1] - pad * res
        zp = np.pad(z, pad, mode="edge").ravel()
        self.z = zp
        # the four bilinear corners of every cell, packed for one gather per sample
        nc = self.cols
        self.z4 = np.stack(
            [zp, np.roll(zp, -1), np.roll(zp, -nc), np.roll(zp, -nc - 1)], axis=1
        ).copy()
        kp = np.pad(known, pad, mode="constant", constant_values=False)
        # off-map: the padding and the map's outermost ring (so an "on" nearest cell implies a
        # point inside the map's cell-centre rectangle)
        off = np.ones((self.rows, self.cols), dtype=bool)
        off[pad + 1 : pad + rows - 1, pad + 1 : pad + cols - 1] = False
        self.off = off.ravel()
        e = int(math.floor(1.5 + delta / res + 1e-9))
        self.envelope_cells = e
        zhi = np.where(kp, np.pad(np.where(known, z, 0.0), pad, mode="edge"), -np.inf)
        zlo = np.where(kp, zhi, np.inf)
        self.env_hi = maximum_filter(zhi, size=2 * e + 1, mode="nearest").ravel()
        self.env_lo = minimum_filter(zlo, size=2 * e + 1, mode="nearest").ravel()
        self.env = np.stack([self.env_hi, self.env_lo], axis=1).copy()
        # belly: max over a disk, as the max of 1-D max filters over the disk's rows
        self.belly_radius = chassis_radius + 0.5 * delta + res * (math.sqrt(2.0) + math.sqrt(0.5))
        rc = self.belly_radius / res
        k = int(math.floor(rc))
        out = np.full(zhi.shape, -np.inf)
        cache: dict[int, FloatArray] = {}
        nr = self.rows
        for dy in range(-k, k + 1):
            w = int(math.floor(math.sqrt(max(rc * rc - dy * dy, 0.0))))
            if w not in cache:
                cache[w] = maximum_filter1d(
                    zhi, size=2 * w + 1, axis=1, mode="constant", cval=-np.inf
                )
            m = cache[w]
            if dy >= 0:
                np.maximum(out[: nr - dy], m[dy:], out=out[: nr - dy])
            else:
                np.maximum(out[-dy:], m[: nr + dy], out=out[-dy:])
        self.belly = out.ravel()
        with np.errstate(invalid="ignore"):
            slope = terrain.slope_grid()
            und = ~known | np.asarray(terrain.slippery, dtype=bool) | ~(slope <= undesirable_slope)
        self.undesirable = np.pad(und, pad, mode="constant", constant_values=True).ravel()
        # bit 0: off the map, bit 1: undesirable
        self.flags = (self.off.astype(np.uint8) | (self.undesirable.astype(np.uint8) << 1)).copy()

    def lookup(self, px: FloatArray, py: FloatArray) -> tuple[FloatArray, NDArray[np.intp]]:
        """Bilinear heights (as :meth:`Terrain.height_at`) and nearest padded cell of points."""
        fc = (px - self.ox) * self.inv
        fr = (py - self.oy) * self.inv
        c0 = fc.astype(np.int32)
        r0 = fr.astype(np.int32)
        tx = fc - c0
        ty = fr - r0
        i00 = r0 * self.cols + c0
        q = np.moveaxis(np.take(self.z4, i00, axis=0), -1, 0)
        bottom = q[0] + tx * (q[1] - q[0])
        top = q[2] + tx * (q[3] - q[2])
        h = bottom + ty * (top - bottom)
        nearest = i00 + (tx >= 0.5) + self.cols * (ty >= 0.5)
        return h, nearest

    def nearest(self, px: FloatArray, py: FloatArray) -> NDArray[np.intp]:
        """Nearest padded cell (flat index) of points."""
        c = np.rint((px - self.ox) * self.inv).astype(np.intp)
        r = np.rint((py - self.oy) * self.inv).astype(np.intp)
        return r * self.cols + c


@dataclass(frozen=True)
class _Params:
    """Resolved numbers of a planner."""

    foot_radius: float
    hip_height: float
    chassis_radius: float
    chassis_half_thickness: float
    wheel_radius: float
    limits: ReachLimits
    belly_limit: float
    event_height: float
    event_window: float
    merge_distance: float
    tan_roll: float
    cost: ChassisCostModel


def _kernel(
    maps: _Maps,
    prm: _Params,
    px: FloatArray,
    py: FloatArray,
    cx: FloatArray,
    cy: FloatArray,
    length: float,
    n_ext: int,
    full: bool = False,
) -> dict[str, Any]:
    """Cost and feasibility of ``N`` primitives from their sampled tracks.

    Args:
        maps: the terrain's lookup tables.
        prm: the planner's numbers.
        px, py: ``(6, n_ext + Q + n_ext, N)`` foot samples [m], evenly spaced: ``n_ext``
            samples of each track's backward extension, ``Q >= 2`` samples from the
            primitive's start to its end, ``n_ext`` of its forward extension (the extensions
            serve the elevation events only).
        cx, cy: ``(Q, N)`` chassis centre samples [m].
        length: distance travelled by each foot [m] (the same for all six).
        n_ext: number of extension samples.
        full: also return per-foot arrays ``(6, N)`` for reports.

    Returns:
        ``{"cost": (N,), "feasible": (N,)}`` (+ details when ``full``).
    """
    h_all, near_all = maps.lookup(px, py)
    total = h_all.shape[1]
    h = h_all[:, n_ext : total - n_ext]
    near = near_all[:, n_ext : total - n_ext]
    q = h.shape[1]
    delta = length / (q - 1)
    cnear = maps.nearest(cx, cy)
    flags = np.take(maps.flags, near)
    off = (flags & 1).any(axis=(0, 1)) | np.take(maps.off, cnear).any(axis=0)
    # elevation change (total variation; unknown samples contribute nothing)
    tv = np.fmax(np.abs(h[:, 1:] - h[:, :-1]), 0.0).sum(axis=1)  # (6, N)
    shares = _event_shares(h_all, n_ext, delta, prm) if delta > 0 else np.zeros(tv.shape)
    steep = shares > 1e-9  # (6, N)
    n_onset = shares.sum(axis=0)
    adj = (steep & np.roll(steep, -1, axis=0)).sum(axis=0)
    adj_share = np.minimum(shares, np.roll(shares, -1, axis=0)).sum(axis=0)
    und_q = (flags[:, 1:] & 2).astype(bool)  # (6, Q - 1, N)
    und = und_q.any(axis=1)
    und_len = und_q.sum(axis=(0, 1)) * delta  # [m] of foot track in undesirable terrain
    # constraints on each foot's envelope over the whole primitive
    env = np.take(maps.env, near, axis=0)  # (6, Q, N, 2)
    hi = env[..., 0].max(axis=1)  # (6, N)
    lo = env[..., 1].min(axis=1)
    kf = hi > -np.inf
    cnt = kf.sum(axis=0)
    cnt1 = np.maximum(cnt, 1)
    hi0 = np.where(kf, hi, 0.0)
    lo0 = np.where(kf, lo, 0.0)
    s_lo = lo0.sum(axis=0)
    s_hi = hi0.sum(axis=0)
    lim = prm.limits
    up = hi0 - (s_lo - lo0 + hi0) / cnt1
    dn = lo0 - (s_hi - hi0 + lo0) / cnt1
    reach_ok = (~kf | ((up <= lim.rise) & (dn >= lim.drop))).all(axis=0)
    spread = np.where(kf, hi, -np.inf).max(axis=0) - np.where(kf, lo, np.inf).min(axis=0)
    spread_ok = ~np.greater(spread, lim.spread)
    need = np.take(maps.belly, cnear).max(axis=0) - s_lo / cnt1
    belly_ok = ~(np.greater(need, prm.belly_limit) & (cnt > 0))
    feasible = ~off & reach_ok & spread_ok & belly_ok
    cm = prm.cost
    c_events = cm.event_penalty * n_onset
    c_adjacent = cm.adjacent_penalty * adj_share
    c_terrain = cm.terrain_penalty * und_len
    cost = _N_LEGS * length + cm.elevation_weight * tv.sum(axis=0)
    cost = cost + c_events + c_adjacent + c_terrain
    cost = np.where(feasible, cost, np.inf)
    out: dict[str, Any] = {"cost": cost, "feasible": feasible}
    if full:
        out.update(
            h=h,
            tv=tv,
            c_events=c_events,
            c_adjacent=c_adjacent,
            c_terrain=c_terrain,
            steep=steep,
            und=und,
            adj=adj,
            on=~off,
            reach_ok=reach_ok,
            spread_ok=spread_ok,
            belly_ok=belly_ok,
        )
    return out


def _event_shares(h_all: FloatArray, n_ext: int, delta: float, prm: _Params) -> FloatArray:
    """The share of elevation events each primitive's own track holds, per foot: ``(6, N)``.

    A face is a run of steep intervals of the track: intervals inside a steep sample pair (at
    most ``event_window`` apart, rising more than ``event_height + gap tan(roll_slope)``) and
    themselves steeper than ``roll_slope`` (a steep pair's mean slope is), gaps of up to two
    intervals closed. Each face counts as one event, shared between the primitives that
    cross it in proportion to the rise ``sum |dh|`` of the face each one holds; the face is
    seen on the primitive's track extended by ``n_ext`` samples on either side.

    So a straight run pays exactly one event per face however it is cut into primitives
    (short king moves or long knight moves, a face across a boundary or not), and a turn
    cannot hide a face: the two primitives' shares add up to one whenever the track beyond
    each of them climbs the rest of the face (a ledge), whatever the directions.
    """
    total, n_all = h_all.shape[1], h_all.shape[2]
    n_lag = max(1, int(math.floor(prm.event_window / delta + 1e-9)))
    pairs = []
    hit = np.zeros(n_all, dtype=bool)
    for lag in range(1, min(n_lag, total - 1) + 1):
        d = np.abs(h_all[:, lag:] - h_all[:, :-lag])  # pairs (i, i + lag)
        ex = np.greater(d, prm.event_height + lag * delta * prm.tan_roll)  # NaN -> False
        pairs.append(ex)
        hit |= ex.any(axis=(0, 1))
    out = np.zeros((h_all.shape[0], n_all))
    cols = np.flatnonzero(hit)
    if cols.size == 0:
        return out
    h_all = h_all[..., cols]  # only the primitives with a steep pair go on
    dh = np.nan_to_num(np.abs(np.diff(h_all, axis=1)), nan=0.0)  # (6, T - 1, n)
    covered = np.zeros(dh.shape, dtype=bool)
    kk = np.arange(total - 1)
    for lag, ex in enumerate(pairs, start=1):
        ex = ex[..., cols]
        # the pair (i, i + lag) covers the intervals i .. i + lag - 1: interval k is covered
        # when a steep pair starts in [k - lag + 1, k]
        c = np.concatenate([np.zeros_like(ex[:, :1], dtype=np.int32), np.cumsum(ex, axis=1)], 1)
        top = np.minimum(kk, total - 1 - lag) + 1
        bottom = np.maximum(kk - lag + 1, 0)
        covered |= (c[:, top] - c[:, bottom]) > 0
    steep = covered & (dh > delta * prm.tan_roll)
    face = steep.copy()
    face[:, 1:-1] |= steep[:, :-2] & steep[:, 2:]  # close one-interval gaps
    face[:, 1:-2] |= steep[:, :-3] & steep[:, 3:]  # and two-interval gaps
    face[:, 2:-1] |= steep[:, :-3] & steep[:, 3:]
    w = np.where(face, dh, 0.0)
    m = w.shape[1]
    k = np.arange(m)[None, :, None]
    first = face & ~np.concatenate([np.zeros_like(face[:, :1]), face[:, :-1]], axis=1)
    last = face & ~np.concatenate([face[:, 1:], np.zeros_like(face[:, :1])], axis=1)
    lo = np.maximum.accumulate(np.where(first, k, 0), axis=1)
    hi = np.minimum.accumulate(np.where(last, k, m - 1)[:, ::-1], axis=1)[:, ::-1]
    cs = np.concatenate([np.zeros_like(w[:, :1]), np.cumsum(w, axis=1)], axis=1)
    run = np.take_along_axis(cs, hi + 1, axis=1) - np.take_along_axis(cs, lo, axis=1)
    # a face's size: its net height, or half its total rise (a narrow rock: up, then down)
    hz = np.nan_to_num(h_all, nan=0.0)
    net = np.abs(np.take_along_axis(hz, hi + 1, axis=1) - np.take_along_axis(hz, lo, axis=1))
    run = np.maximum(net, 0.5 * run)
    own = slice(n_ext, total - 1 - n_ext)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(face[:, own], w[:, own] / run[:, own], 0.0)
    out[:, cols] = share.sum(axis=1)
    return out


# ---------------------------------------------------------------------------------------------
# the planner
# ---------------------------------------------------------------------------------------------

_TILE_SHIFT = 3
_TILE = 1 << _TILE_SHIFT  # lattice states per tile side (primitive costs are computed per tile)
_KING = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))
_KNIGHT = ((2, 1), (1, 2), (-1, 2), (-2, 1), (-2, -1), (-1, -2), (1, -2), (2, -1))


class ChassisPlanner:
    """A* over chassis poses ``(x, y, yaw)`` with the feet frozen in the nominal hexagon.

    Args:
        robot: the robot (nominal hexagon, chassis size, leg reach). None uses the shipped
            robot's constants. For convenience ``ChassisPlanner(terrain)`` is accepted too.
        terrain: the local terrain (e.g. the cameras' view, ~0.1 m resolution).
        cost_model: :class:`ChassisCostModel`; default ``ChassisCostModel()``.
        step: lattice spacing of the translations [m].
        n_yaw: yaw bins per turn (a multiple of 6, so that 60 deg is a whole number of bins).
        directions: 8 (king moves) or 16 (plus knight moves) translation directions.
        limits: :class:`ReachLimits`; default :func:`reach_limits` of the robot.
        search_margin: margin [m] around the box spanned by the start and the goal region
            that the search may use (a detour wider than this is not found).
        max_expansions: default expansion budget of :meth:`plan`.
        time_limit: default wall-time budget of :meth:`plan` [s]; None (default): none, the
            expansion budget alone bounds a plan (the same answer on any machine).
        straight_tolerance: a straight plan (one lattice line from the start towards the goal,
            turns in place at one end) is returned instead of the optimum when it costs at
            most this fraction more (>= 0; 0 keeps the optimum). The grid makes terrain that
            is uniform across the travel direction (a ledge at an angle) vary by a few
            percent from one lattice line to the next; that is no reason to weave.

    Raises:
        InvalidInput: a parameter is out of range.
    """

    def __init__(
        self,
        robot: AthleteModel | Terrain | None,
        terrain: Terrain | None = None,
        *,
        cost_model: ChassisCostModel | None = None,
        step: float = 0.25,
        n_yaw: int = 24,
        directions: int = 16,
        limits: ReachLimits | None = None,
        search_margin: float = 6.0,
        max_expansions: int = 300_000,
        time_limit: float | None = None,
        straight_tolerance: float = 0.05,
    ) -> None:
        if isinstance(robot, Terrain) and terrain is None:
            robot, terrain = None, robot
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        if robot is not None and not hasattr(robot, "nominal_foot_xy"):
            raise InvalidInput(f"robot must be an AthleteModel or None, got {type(robot).__name__}")
        cm = ChassisCostModel() if cost_model is None else cost_model
        if not isinstance(cm, ChassisCostModel):
            raise InvalidInput(f"cost_model must be a ChassisCostModel, got {type(cm).__name__}")
        self._step = _positive(step, "step [m]")
        if (
            isinstance(n_yaw, bool)
            or not isinstance(n_yaw, (int, np.integer))
            or n_yaw < 6
            or n_yaw % 6
        ):
            raise InvalidInput(f"n_yaw must be a positive multiple of 6, got {n_yaw!r}")
        self._n_yaw = int(n_yaw)
        if directions not in (8, 16):
            raise InvalidInput(f"directions must be 8 or 16, got {directions!r}")
        self._directions = int(directions)
        self._margin = _positive(search_margin, "search_margin [m]", allow_zero=True)
        self._max_expansions = _budget_int(max_expansions, "max_expansions")
        self._time_limit = None if time_limit is None else _positive(time_limit, "time_limit [s]")
        self._straight_tol = _positive(
            straight_tolerance, "straight_tolerance [fraction]", allow_zero=True
        )
        self._robot = robot
        if robot is not None:
            rf, hh = robot.NOMINAL_FOOT_RADIUS, robot.NOMINAL_HIP_HEIGHT
            wheel = robot.leg.wheel_radius
            cr, cht = _chassis_cylinder(robot)
        else:
            rf, hh, wheel = _DEFAULT_FOOT_RADIUS, _DEFAULT_HIP_HEIGHT, _DEFAULT_LEG["wheel_radius"]
            cr, cht = _DEFAULT_CHASSIS_RADIUS, _DEFAULT_CHASSIS_HALF_THICKNESS
        lim = reach_limits(robot) if limits is None else limits
        if not isinstance(lim, ReachLimits):
            raise InvalidInput(f"limits must be ReachLimits, got {type(lim).__name__}")
        self._prm = _Params(
            foot_radius=rf,
            hip_height=hh,
            chassis_radius=cr,
            chassis_half_thickness=cht,
            wheel_radius=wheel,
            limits=lim,
            belly_limit=hh - cht - cm.belly_margin,
            event_height=0.5 * wheel if cm.event_height is None else cm.event_height,
            event_window=2.0 * wheel if cm.event_window is None else cm.event_window,
            merge_distance=4.0 * wheel if cm.merge_distance is None else cm.merge_distance,
            tan_roll=math.tan(cm.roll_slope),
            cost=cm,
        )
        self._terrain = terrain
        self._maps_cache: dict[int, _Maps] = {}
        # foot offsets of the nominal hexagon at yaw 0 (legs 0..5), from the robot's definition
        if robot is not None:
            self._hex0 = np.asarray(robot.nominal_foot_xy(Pose2(0.0, 0.0, 0.0)), dtype=float)
        else:
            ang = np.arange(_N_LEGS) * _HEX
            self._hex0 = np.column_stack([rf * np.cos(ang), rf * np.sin(ang)])

    # ------------------------------------------------------------------ properties
    @property
    def terrain(self) -> Terrain:
        """The default terrain of :meth:`plan`."""
        return self._terrain

    @property
    def limits(self) -> ReachLimits:
        """The feet's vertical reach (:func:`reach_limits`)."""
        return self._prm.limits

    @property
    def belly_limit(self) -> float:
        """Largest allowed (terrain max under the chassis disk - mean foot height) [m]."""
        return self._prm.belly_limit

    @property
    def chassis_radius(self) -> float:
        """Radius of the chassis disk checked for belly clearance [m]."""
        return self._prm.chassis_radius

    @property
    def foot_radius(self) -> float:
        """Nominal foot radius [m]."""
        return self._prm.foot_radius

    @property
    def cost_model(self) -> ChassisCostModel:
        """The cost model."""
        return self._prm.cost

    @property
    def event_params(self) -> dict[str, float]:
        """``event_height``, ``event_window`` [m], ``roll_slope`` [rad], ``merge_distance`` [m]."""
        return {
            "event_height": self._prm.event_height,
            "event_window": self._prm.event_window,
            "roll_slope": math.atan(self._prm.tan_roll),
            "merge_distance": self._prm.merge_distance,
        }

    @property
    def step(self) -> float:
        """Lattice spacing [m]."""
        return self._step

    @property
    def yaw_step(self) -> float:
        """Rotation primitive [rad]."""
        return 2.0 * math.pi / self._n_yaw

    def sample_spacing(self, terrain: Terrain | None = None) -> float:
        """Target spacing ``delta`` [m] of the track samples on ``terrain``.

        ``delta = min(max(resolution, 0.05), event_window / 2)``.
        """
        t = self._terrain if terrain is None else terrain
        return min(max(t.resolution, 0.05), 0.5 * self._prm.event_window)

    def with_terrain(self, terrain: Terrain) -> ChassisPlanner:
        """A planner with the same robot and parameters on ``terrain`` (maps cache shared)."""
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        new = object.__new__(ChassisPlanner)
        new.__dict__.update(self.__dict__)
        new._terrain = terrain
        return new

    def _maps(self, terrain: Terrain) -> _Maps:
        key = id(terrain)
        m = self._maps_cache.get(key)
        if m is None or m.terrain is not terrain:
            m = _Maps(
                terrain,
                self.sample_spacing(terrain),
                self._prm.chassis_radius,
                self._prm.cost.undesirable_slope,
                self._prm.foot_radius + 2.0 * self._prm.event_window + 2.3 * self._step,
            )
            if len(self._maps_cache) >= 4:
                self._maps_cache.pop(next(iter(self._maps_cache)))
            self._maps_cache[key] = m
        return m

    def foot_xy(self, pose: Pose2) -> FloatArray:
        """The six nominal foot positions ``(6, 2)`` [m] at ``pose``."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        h = self._hex0
        return np.column_stack(
            [pose.x + c * h[:, 0] - s * h[:, 1], pose.y + s * h[:, 0] + c * h[:, 1]]
        )

    # ------------------------------------------------------------------ evaluation
    def check_pose(self, pose: Pose2, terrain: Terrain | None = None) -> dict[str, Any]:
        """Constraints at one pose (on the conservative envelopes the planner uses).

        Returns:
            ``{"feasible": bool, "violations": [str, ...], "feet_z": (6,) [m]}``.

        Raises:
            InvalidInput: ``pose`` is not a Pose2.
        """
        if not isinstance(pose, Pose2):
            raise InvalidInput(f"pose must be a Pose2, got {type(pose).__name__}")
        t = self._terrain if terrain is None else terrain
        maps = self._maps(t)
        feet = self.foot_xy(pose)
        px = np.repeat(feet[:, 0:1], 2, axis=1)
        py = np.repeat(feet[:, 1:2], 2, axis=1)
        if not t.contains(pose.xy):
            raise OffMap(f"pose {pose} is off the terrain map (bounds {t.bounds} m)")
        out = _kernel(
            maps,
            self._prm,
            px[..., None],
            py[..., None],
            np.full((2, 1), pose.x),
            np.full((2, 1), pose.y),
            0.0,
            0,
            True,
        )
        v = []
        if not out["on"]:
            v.append("a foot is off the map")
        if not out["reach_ok"]:
            v.append("a foot is beyond the legs' vertical reach (ReachLimits rise/drop)")
        if not out["spread_ok"]:
            v.append("the feet's height spread exceeds ReachLimits.spread")
        if not out["belly_ok"]:
            v.append("terrain under the chassis is too high for the belly clearance")
        return {"feasible": bool(out["feasible"][0]), "violations": v, "feet_z": out["h"][:, 0, 0]}

    def evaluate(self, poses: Sequence[Pose2], terrain: Terrain | None = None) -> ChassisPlan:
        """Cost, constraints and elevation events of any pose sequence.

        Consecutive poses must differ by a pure translation (same yaw) or a pure rotation
        (same position), e.g. a straight fixed-orientation baseline. The result's status is
        ``OK`` when every primitive is feasible, else ``INFEASIBLE`` (``message`` lists the
        offending primitives, whose cost is ``inf``).

        Raises:
            InvalidInput: fewer than one pose, or two consecutive poses that are neither a
                translation nor a rotation.
        """
        t0 = time.perf_counter()
        t = self._terrain if terrain is None else terrain
        poses = list(poses)
        if not poses or not all(isinstance(p, Pose2) for p in poses):
            raise InvalidInput("poses must be a non-empty sequence of Pose2")
        plan = self._assemble(poses, t, goal=None)
        plan.solve_time = time.perf_counter() - t0
        return plan

    def _primitive_samples(
        self, a: Pose2, b: Pose2, delta: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float, int, str]:
        dyaw = b.yaw - a.yaw
        dx, dy = b.x - a.x, b.y - a.y
        rf = self._prm.foot_radius
        if abs(dyaw) <= 1e-12:
            length = math.hypot(dx, dy)
            n, n_ext = _n_samples(length, delta, self._prm.event_window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            feet = self.foot_xy(a)
            px = feet[:, 0:1] + tq[None, :] * dx
            py = feet[:, 1:2] + tq[None, :] * dy
            cx = a.x + tq[n_ext : n_ext + n + 1] * dx
            cy = a.y + tq[n_ext : n_ext + n + 1] * dy
            return px, py, cx, cy, length, n_ext, "translate"
        if math.hypot(dx, dy) <= 1e-9:
            length = rf * abs(dyaw)
            n, n_ext = _n_samples(length, delta, self._prm.event_window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            base = np.arctan2(self._hex0[:, 1], self._hex0[:, 0])
            ang = a.yaw + base[:, None] + tq[None, :] * dyaw
            px = a.x + rf * np.cos(ang)
            py = a.y + rf * np.sin(ang)
            return px, py, np.full(n + 1, a.x), np.full(n + 1, a.y), length, n_ext, "rotate"
        raise InvalidInput(
            f"poses {a} -> {b} are neither a translation (same yaw) nor a rotation in place "
            "(same position)"
        )

    def _assemble(self, poses: list[Pose2], terrain: Terrain, goal: Any) -> ChassisPlan:
        """Evaluate a pose sequence: primitives, tracks, events (status OK or INFEASIBLE)."""
        maps = self._maps(terrain)
        prm = self._prm
        delta = self.sample_spacing(terrain)
        prims: list[Primitive] = []
        tracks_x, tracks_y, tracks_h, cxs, cys, prim_of = [], [], [], [], [], []
        terms = dict.fromkeys(("distance", "elevation", "events", "adjacent", "terrain"), 0.0)
        infeasible = []
        for p in poses:
            if not terrain.contains(p.xy):
                raise OffMap(f"pose {p} is off the terrain map (bounds {terrain.bounds} m)")
        for k, (a, b) in enumerate(zip(poses[:-1], poses[1:], strict=True)):
            px, py, cx, cy, length, n_ext, kind = self._primitive_samples(a, b, delta)
            out = _kernel(
                maps,
                prm,
                px[..., None],
                py[..., None],
                cx[:, None],
                cy[:, None],
                length,
                n_ext,
                True,
            )
            out = {key: np.asarray(val)[..., 0] for key, val in out.items()}
            px, py = px[:, n_ext : px.shape[1] - n_ext], py[:, n_ext : py.shape[1] - n_ext]
            steep, und = out["steep"], out["und"]
            if not out["feasible"]:
                infeasible.append(k)
            cost = float(out["cost"]) if out["feasible"] else math.inf
            prims.append(
                Primitive(
                    kind=kind,
                    dx=b.x - a.x if kind == "translate" else 0.0,
                    dy=b.y - a.y if kind == "translate" else 0.0,
                    dyaw=b.yaw - a.yaw if kind == "rotate" else 0.0,
                    cost=cost,
                    distance=_N_LEGS * length,
                    elevation=float(out["tv"].sum()),
                    event_legs=tuple(int(i) for i in np.flatnonzero(steep)),
                    undesirable_legs=tuple(int(i) for i in np.flatnonzero(und)),
                    adjacent_pairs=int(out["adj"]),
                )
            )
            terms["distance"] += _N_LEGS * length
            terms["elevation"] += prm.cost.elevation_weight * float(out["tv"].sum())
            terms["events"] += float(out["c_events"])
            terms["adjacent"] += float(out["c_adjacent"])
            terms["terrain"] += float(out["c_terrain"])
            s = 0 if k == 0 else 1
            tracks_x.append(px[:, s:])
            tracks_y.append(py[:, s:])
            tracks_h.append(out["h"][:, s:])
            cxs.append(cx[s:])
            cys.append(cy[s:])
            prim_of.append(np.full(px.shape[1] - s, k))
        if prims:
            fx = np.concatenate(tracks_x, axis=1)
            fy = np.concatenate(tracks_y, axis=1)
            fh = np.concatenate(tracks_h, axis=1)
            ctr = np.column_stack([np.concatenate(cxs), np.concatenate(cys)])
            pidx = np.concatenate(prim_of)
        else:
            feet = self.foot_xy(poses[0])
            fx, fy = feet[:, 0:1], feet[:, 1:2]
            fh = maps.lookup(fx, fy)[0]
            ctr = np.array([[poses[0].x, poses[0].y]])
            pidx = np.zeros(1, dtype=int)
        events = tuple(
            tuple(self._events(leg, fx[leg], fy[leg], fh[leg], pidx)) for leg in range(_N_LEGS)
        )
        cost = float(sum(p.cost for p in prims))
        status = Status.OK if not infeasible else Status.INFEASIBLE
        msg = "" if not infeasible else f"primitives {infeasible[:10]} violate a constraint"
        return ChassisPlan(
            status=status,
            poses=list(poses),
            primitives=prims,
            cost=cost,
            expansions=0,
            solve_time=0.0,
            events=events,
            foot_tracks=np.stack([fx, fy, fh], axis=-1),
            center_track=ctr,
            cost_terms=terms,
            goal=goal,
            message=msg,
            terrain=terrain,
            foot_radius=prm.foot_radius,
        )

    def _events(
        self, leg: int, x: FloatArray, y: FloatArray, h: FloatArray, pidx: NDArray[np.int_]
    ) -> list[ElevationEvent]:
        """Elevation events along one continuous foot track (see :class:`ElevationEvent`)."""
        n = len(h)
        if n < 2:
            return []
        prm = self._prm
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
        mark = np.zeros(n + 1, dtype=int)
        rise = np.zeros(n)
        lag = 1
        while lag < n:
            ds = s[lag:] - s[:-lag]
            valid = ds <= prm.event_window + 1e-9
            if lag == 1:
                valid = np.ones_like(valid)  # a single interval always counts
            if not valid.any():
                break
            d = np.abs(h[lag:] - h[:-lag])
            with np.errstate(invalid="ignore"):
                hit = valid & (d - ds * prm.tan_roll > prm.event_height)
            for i in np.flatnonzero(hit):
                mark[i] += 1
                mark[i + lag + 1] -= 1
                rise[i] = max(rise[i], d[i])
            lag += 1
        steep = np.cumsum(mark)[:n] > 0
        if not steep.any():
            return []
        idx = np.flatnonzero(steep)
        breaks = np.flatnonzero(np.diff(idx) > 1)
        runs = [
            (idx[a], idx[b])
            for a, b in zip(np.r_[0, breaks + 1], np.r_[breaks, len(idx) - 1], strict=True)
        ]
        merged: list[list[int]] = []
        for a, b in runs:
            if merged and s[a] - s[merged[-1][1]] < prm.merge_distance:
                merged[-1][1] = b
            else:
                merged.append([a, b])
        out = []
        for a, b in merged:
            out.append(
                ElevationEvent(
                    leg=leg,
                    first_primitive=int(pidx[a]),
                    last_primitive=int(pidx[b]),
                    s_start=float(s[a]),
                    s_end=float(s[b]),
                    xy_start=(float(x[a]), float(y[a])),
                    xy_end=(float(x[b]), float(y[b])),
                    rise=float(rise[a : b + 1].max()),
                )
            )
        return out

    # ------------------------------------------------------------------ planning
    def plan(
        self,
        start: Pose2,
        goal: Pose2 | PoseGoal | HorizonGoal,
        *,
        tolerance: float | None = None,
        yaw_tolerance: float | None = None,
        symmetric: bool = False,
        terrain: Terrain | None = None,
        allow_rotation: bool = True,
        max_expansions: int | None = None,
        time_limit: float | None = None,
    ) -> ChassisPlan:
        """Plan chassis moves from ``start`` to ``goal``.

        Args:
            start: the current chassis pose (the lattice is anchored on it).
            goal: a :class:`~athlete_opt.geometry.Pose2` (made a :class:`PoseGoal` with
                ``tolerance`` / ``yaw_tolerance`` / ``symmetric``), a :class:`PoseGoal` or a
                :class:`HorizonGoal`.
            tolerance: position tolerance [m] for a Pose2 goal; default the lattice step.
            yaw_tolerance: yaw tolerance [rad] for a Pose2 goal; ``>= pi`` accepts any final
                yaw; default half a yaw bin.
            symmetric: for a Pose2 goal, compare yaws modulo 60 deg.
            terrain: plan on this terrain instead of the planner's (replanning).
            allow_rotation: False forbids rotations (a fixed-orientation plan).
            max_expansions: expansion budget (default the planner's) -> ``NODE_LIMIT``.
            time_limit: wall-time budget [s] (default the planner's, none unless set) ->
                ``TIMEOUT``.

        Returns:
            A :class:`ChassisPlan`.

        Raises:
            OffMap: the start's feet, or a Pose2 goal's, are off the terrain map.
            InvalidInput: malformed start, goal, tolerances or budgets.
        """
        t0 = time.perf_counter()
        if not isinstance(start, Pose2):
            raise InvalidInput(f"start must be a Pose2, got {type(start).__name__}")
        if isinstance(goal, Pose2):
            goal = PoseGoal(
                goal,
                tolerance=self._step if tolerance is None else tolerance,
                yaw_tolerance=(0.5 * self.yaw_step + 1e-9)
                if yaw_tolerance is None
                else yaw_tolerance,
                symmetric=bool(symmetric),
            )
        elif isinstance(goal, (PoseGoal, HorizonGoal)):
            if tolerance is not None or yaw_tolerance is not None:
                raise InvalidInput(
                    "tolerance / yaw_tolerance apply to a Pose2 goal; set them on the goal object"
                )
        else:
            raise InvalidInput(
                f"goal must be a Pose2, PoseGoal or HorizonGoal, got {type(goal).__name__}"
            )
        t = self._terrain if terrain is None else terrain
        if not isinstance(t, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(t).__name__}")
        budget = (
            self._max_expansions
            if max_expansions is None
            else _budget_int(max_expansions, "max_expansions")
        )
        tlim = self._time_limit if time_limit is None else _positive(time_limit, "time_limit [s]")
        feet = self.foot_xy(start)
        if not np.all(t.contains(feet)):
            raise OffMap(
                f"start {start}: feet {np.flatnonzero(~t.contains(feet)).tolist()} are off the "
                f"terrain map (bounds {tuple(round(b, 3) for b in t.bounds)} m)"
            )
        if isinstance(goal, PoseGoal) and not t.contains(goal.pose.xy):
            raise OffMap(f"goal {goal.pose} is off the terrain map (bounds {t.bounds} m)")
        maps = self._maps(t)
        t_maps = time.perf_counter() - t0

        def fail(status: Status, message: str, expansions: int = 0) -> ChassisPlan:
            plan = self._empty(start, t, goal, status, message)
            plan.expansions = expansions
            plan.solve_time = time.perf_counter() - t0
            plan.setup_time = t_maps
            return plan

        check = self.check_pose(start, t)
        if not check["feasible"]:
            return fail(
                Status.NO_PATH, f"start {start} is infeasible: " + "; ".join(check["violations"])
            )
        search = _Search(self, maps, start, goal, t, allow_rotation, budget, tlim, t0)
        if search.empty_goal:
            return fail(
                Status.NO_PATH,
                "no lattice pose in the search area satisfies the goal (off the map, outside the "
                "search margin, or no accepted yaw)",
            )
        path, status, expansions = search.run()
        setup = t_maps + search.tile_time
        if path is None:
            msg = {
                Status.NO_PATH: "the goal cannot be reached: every path violates a constraint or"
                " leaves the search area",
                Status.NODE_LIMIT: f"expansion budget {budget} exhausted",
                Status.TIMEOUT: f"time budget {tlim} s exhausted",
            }[status]
            best = search.best_path()
            plan = self._assemble(best, t, goal) if status is not Status.NO_PATH else None
            if plan is None:
                return fail(status, msg, expansions)
            plan.status = status
            plan.message = msg + "; poses lead to the explored pose closest to the goal"
        else:
            plan = self._assemble(path, t, goal)
            if plan.status is not Status.OK:  # cannot happen: the search used the same kernel
                plan.message = "internal: re-evaluation disagrees with the search; " + plan.message
            plan.message = plan.message or (
                f"{len(path) - 1} primitives, {plan.n_events} elevation events on legs "
                f"{list(plan.legs_with_events)}"
            )
            line = self._straight(search, path, t, goal)
            if line is not None and line.cost <= plan.cost * (1.0 + self._straight_tol) + 1e-9:
                line.message = (
                    f"straight: {len(line.poses) - 1} primitives, cost {line.cost:.2f} m within "
                    f"{100 * self._straight_tol:g}% of the optimum {plan.cost:.2f} m; "
                    f"{line.n_events} elevation events on legs {list(line.legs_with_events)}"
                )
                plan = line
        plan.expansions = expansions
        plan.setup_time = setup
        plan.tiles = search.n_tiles
        plan.yaw_symmetric = search.symmetric
        plan.lattice_heading = search.heading
        plan.solve_time = time.perf_counter() - t0
        return plan

    def _straight(
        self, search: _Search, path: list[Pose2], terrain: Terrain, goal: Any
    ) -> ChassisPlan | None:
        """The cheapest feasible straight lattice plan to the goal, or None.

        Translations along the lattice's first axis from the start until the goal accepts the
        centre, with the optimum's net rotation done in place before or after them (or none,
        when the goal accepts the start's yaw). Only when the optimum itself is not straight.
        """
        start = path[0]
        turns = round((path[-1].yaw - start.yaw) / search.dth)
        if len(path) <= 2:
            return None
        s = search.s
        tx, ty = _goal_point(goal)
        n_max = int(math.ceil((math.hypot(tx - start.x, ty - start.y) + goal.tolerance) / s)) + 2
        k = np.arange(n_max + 1)
        xs = start.x + k * s * search.cph
        ys = start.y + k * s * search.sph
        if search.heading == 0.0:
            xs, ys = start.x + k * s, np.full(len(k), start.y)
        inside = goal.contains_xy(xs, ys)
        if not inside.any():
            return None
        n = int(np.argmax(inside))
        if n == 0:
            return None
        candidates = []
        spins = {turns}
        if goal.yaw_free or bool(goal.accepts_yaw(start.yaw)):
            spins.add(0)
        for spin in sorted(spins, key=abs):
            yaw_end = start.yaw + spin * search.dth
            turn = [start.yaw + q * search.dth * np.sign(spin) for q in range(1, abs(spin) + 1)]
            for first in (True, False) if spin else (True,):
                yaw_line = start.yaw if first else yaw_end
                line = [
                    Pose2(float(x), float(y), yaw_line)
                    for x, y in zip(xs[: n + 1], ys[: n + 1], strict=True)
                ]
                if not first:
                    poses = [start] + [Pose2(start.x, start.y, float(a)) for a in turn] + line[1:]
                else:
                    poses = line + [Pose2(line[-1].x, line[-1].y, float(a)) for a in turn]
                if poses == path or not goal.contains(poses[-1]):
                    continue
                candidates.append(poses)
        best = None
        for poses in candidates:
            try:
                plan = self._assemble(poses, terrain, goal)
            except OffMap:
                continue
            if plan.status is Status.OK and (best is None or plan.cost < best.cost):
                best = plan
        return best

    def _empty(
        self, start: Pose2, terrain: Terrain, goal: Any, status: Status, msg: str
    ) -> ChassisPlan:
        plan = self._assemble([start], terrain, goal)
        plan.status = status
        plan.message = msg
        plan.cost = math.inf
        return plan

    def __repr__(self) -> str:
        return (
            f"ChassisPlanner(step={self._step:g} m, n_yaw={self._n_yaw}, directions="
            f"{self._directions}, terrain={self._terrain.shape} at {self._terrain.resolution:g} m)"
        )


def _n_samples(length: float, delta: float, window: float) -> tuple[int, int]:
    """Intervals ``n`` along a track of ``length`` and extension samples ``n_ext`` (each end)."""
    n = max(1, math.ceil(length / delta - 1e-9))
    step = length / n
    n_lag = max(1, int(math.floor(window / step + 1e-9))) if step > 0 else 1
    return n, n_lag


def _goal_point(goal: Any) -> tuple[float, float]:
    """The goal's pose, or the middle of its horizon arc [m]."""
    if isinstance(goal, PoseGoal):
        return goal.pose.x, goal.pose.y
    cx, cy = goal.center_xy
    return cx + goal.radius * math.cos(goal.heading), cy + goal.radius * math.sin(goal.heading)


def _lattice_heading(start: Pose2, goal: Any) -> float:
    """Direction [rad] of the lattice's first axis: from ``start`` towards the goal region.

    The straight line to a goal straight ahead is then a lattice line (a plan on terrain that
    is uniform across the travel direction has no reason to leave it). 0 when the start is (as
    good as) on the goal.
    """
    tx, ty = _goal_point(goal)
    dx, dy = tx - start.x, ty - start.y
    if math.hypot(dx, dy) <= 1e-6:
        return 0.0
    return math.atan2(dy, dx)


def _budget_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInput(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _chassis_cylinder(robot: AthleteModel) -> tuple[float, float]:
    """Radius and half thickness [m] of the robot's chassis collision cylinder."""
    for go in robot.collision_model.geometryObjects:
        if go.name.startswith("chassis"):
            g = go.geometry
            r = getattr(g, "radius", None)
            hl = getattr(g, "halfLength", None)
            if r is not None and hl is not None:
                return float(r), float(hl)
    return _DEFAULT_CHASSIS_RADIUS, _DEFAULT_CHASSIS_HALF_THICKNESS


class _Search:
    """One A* search over the lattice anchored at ``start`` (lazy primitive tiles)."""

    def __init__(
        self,
        planner: ChassisPlanner,
        maps: _Maps,
        start: Pose2,
        goal: Any,
        terrain: Terrain,
        allow_rotation: bool,
        budget: int,
        time_limit: float | None,
        t0: float,
    ) -> None:
        self.p = planner
        self.maps = maps
        self.start = start
        self.goal = goal
        self.allow_rotation = allow_rotation
        self.budget = budget
        self.deadline = math.inf if time_limit is None else t0 + time_limit
        self.tile_time = 0.0
        self.n_tiles = 0
        s = planner._step
        self.s = s
        n_yaw = planner._n_yaw
        self.n_cls = n_yaw // 6
        self.symmetric = bool(goal.yaw_free or goal.symmetric)
        self.n_states = self.n_cls if self.symmetric else n_yaw
        self.dth = 2.0 * math.pi / n_yaw
        # the lattice's axes: u along the heading to the goal, v to its left
        phi = _lattice_heading(start, goal)
        self.heading = phi
        cph, sph = math.cos(phi), math.sin(phi)
        self.cph, self.sph = cph, sph
        # search box (lattice frame): start and goal region plus the margin
        xmin, xmax, ymin, ymax = terrain.bounds
        inr = planner._prm.foot_radius * math.cos(math.pi / 6.0) * (1 - 1e-9)
        self.inset = (xmin + inr, xmax - inr, ymin + inr, ymax - inr)
        gx0, gx1, gy0, gy1 = goal.bbox()
        m = planner._margin
        gxs = np.array([gx0, gx1, gx0, gx1, xmin + inr, xmax - inr, xmin + inr, xmax - inr])
        gys = np.array([gy0, gy0, gy1, gy1, ymin + inr, ymin + inr, ymax - inr, ymax - inr])
        gu = cph * (gxs - start.x) + sph * (gys - start.y)
        gv = -sph * (gxs - start.x) + cph * (gys - start.y)
        bu0 = max(float(gu[4:].min()), min(0.0, float(gu[:4].min())) - m)
        bu1 = min(float(gu[4:].max()), max(0.0, float(gu[:4].max())) + m)
        bv0 = max(float(gv[4:].min()), min(0.0, float(gv[:4].min())) - m)
        bv1 = min(float(gv[4:].max()), max(0.0, float(gv[:4].max())) + m)
        i0 = math.ceil(bu0 / s - 1e-9)
        i1 = math.floor(bu1 / s + 1e-9)
        j0 = math.ceil(bv0 / s - 1e-9)
        j1 = math.floor(bv1 / s + 1e-9)
        i0, j0 = min(i0, 0), min(j0, 0)
        i1, j1 = max(i1, 0), max(j1, 0)
        self.ni, self.nj = i1 - i0 + 1, j1 - j0 + 1
        self.i_start, self.j_start = -i0, -j0
        self.nij = self.ni * self.nj
        uu, vv = np.meshgrid(
            (np.arange(self.ni) - self.i_start) * s, (np.arange(self.nj) - self.j_start) * s
        )
        gxx = start.x + cph * uu - sph * vv  # (nj, ni) world centres of the lattice states
        gyy = start.y + sph * uu + cph * vv
        self.gxx, self.gyy = gxx, gyy
        # states whose feet are on the map (the others are never entered)
        self.inside = (
            (gxx >= self.inset[0] - 1e-9)
            & (gxx <= self.inset[1] + 1e-9)
            & (gyy >= self.inset[2] - 1e-9)
            & (gyy <= self.inset[3] + 1e-9)
        )
        self.inside[self.j_start, self.i_start] = True
        self.h = (6.0 * goal.distance_xy(gxx, gyy)).ravel().tolist()
        goal_xy = (goal.contains_xy(gxx, gyy) & self.inside).ravel()
        yaws = start.yaw + np.arange(self.n_states) * self.dth
        self.goal_yaw = [bool(v) for v in goal.accepts_yaw(yaws)]
        self.goal_xy = bytearray(goal_xy.astype(np.uint8).tobytes())
        self.empty_goal = not goal_xy.any() or not any(self.goal_yaw)
        # primitives: translations (a, b) and rotations
        moves = list(_KING) + (list(_KNIGHT) if planner._directions == 16 else [])
        self.moves = moves
        self.n_trans = len(moves)
        self.n_prim = self.n_trans + 2
        self.toff = [a + b * self.ni for a, b in moves]
        self.nti = -(-self.ni // _TILE)
        self.ntj = -(-self.nj // _TILE)
        self.tiles: list[Any] = [None] * (self.nti * self.ntj)
        groups: dict[int, list[int]] = {}
        for k, (a, b) in enumerate(moves):
            groups.setdefault(a * a + b * b, []).append(k)
        self.groups = sorted(groups.items())
        # nominal foot offsets per yaw class
        ang0 = np.arctan2(planner._hex0[:, 1], planner._hex0[:, 0])
        self.ang = start.yaw + np.arange(self.n_cls)[:, None] * self.dth + ang0[None, :]  # (cls, 6)
        self.delta = planner.sample_spacing(terrain)
        self.best: tuple[float, float, int] | None = None
        self.parent: dict[int, int] = {}
        self.turn: dict[int, int] = {}

    # ---- tiles of primitive costs
    def _tile(self, ti: int, tj: int, kc: int) -> list[list[float]]:
        """Costs of the primitives out of the states of one tile at yaw class ``kc``."""
        t0 = time.perf_counter()
        prm = self.p._prm
        i_lo, i_hi = ti * _TILE, min(self.ni, (ti + 1) * _TILE)
        j_lo, j_hi = tj * _TILE, min(self.nj, (tj + 1) * _TILE)
        ii = np.arange(i_lo, i_hi)
        jj = np.arange(j_lo, j_hi)
        nti, ntj = len(ii), len(jj)
        x_lo, x_hi, y_lo, y_hi = self.inset
        # states off the map are clipped onto it for the lookups, then never entered
        cx0 = np.clip(self.gxx[j_lo:j_hi, i_lo:i_hi], x_lo, x_hi)
        cy0 = np.clip(self.gyy[j_lo:j_hi, i_lo:i_hi], y_lo, y_hi)
        inside = self.inside[j_lo:j_hi, i_lo:i_hi]
        rf = prm.foot_radius
        ang = self.ang[kc]  # (6,)
        costs = np.full((ntj, nti, self.n_prim), np.inf)
        s = self.s
        window = prm.event_window
        cos_a = rf * np.cos(ang)[:, None, None, None, None]  # (6, 1, 1, 1, 1)
        sin_a = rf * np.sin(ang)[:, None, None, None, None]
        for l2, ks in self.groups:
            length = s * math.sqrt(l2)
            n, n_ext = _n_samples(length, self.delta, window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            m = np.array([self.moves[k] for k in ks], dtype=float) * s  # (G, 2) lattice frame
            d = np.column_stack(
                [self.cph * m[:, 0] - self.sph * m[:, 1], self.sph * m[:, 0] + self.cph * m[:, 1]]
            )  # world frame
            ng = len(ks)
            # (6, Q, G, tj, ti) -> (6, Q, N)
            stx = tq[:, None] * d[None, :, 0]  # (Q, G)
            sty = tq[:, None] * d[None, :, 1]
            px = (cos_a + stx[None, :, :, None, None]) + cx0[None, None, None]
            py = (sin_a + sty[None, :, :, None, None]) + cy0[None, None, None]
            ccx = stx[n_ext : n_ext + n + 1, :, None, None] + cx0[None, None]
            ccy = sty[n_ext : n_ext + n + 1, :, None, None] + cy0[None, None]
            qt = len(tq)
            c = _kernel(
                self.maps,
                prm,
                px.reshape(6, qt, -1),
                py.reshape(6, qt, -1),
                ccx.reshape(n + 1, -1),
                ccy.reshape(n + 1, -1),
                length,
                n_ext,
            )["cost"].reshape(ng, ntj, nti)
            for g, k in enumerate(ks):
                a, b = self.moves[k]
                ia, jb = ii + a, jj + b
                bad_i = (ia < 0) | (ia >= self.ni)
                bad_j = (jb < 0) | (jb >= self.nj)
                bad = bad_i[None, :] | bad_j[:, None] | ~inside
                dest = self.inside[np.clip(jb, 0, self.nj - 1)][:, np.clip(ia, 0, self.ni - 1)]
                costs[..., k] = np.where(bad | ~dest, np.inf, c[g])
        if self.allow_rotation:
            length = rf * self.dth
            n, n_ext = _n_samples(length, self.delta, window)
            tq = np.arange(-n_ext, n + 1 + n_ext) / n
            qt = len(tq)
            sgn = np.array([1.0, -1.0])
            a = ang[:, None, None] + self.dth * tq[None, :, None] * sgn[None, None, :]  # (6, Q, 2)
            px = (rf * np.cos(a))[..., None, None] + cx0[None, None, None]  # (6, Q, 2, tj, ti)
            py = (rf * np.sin(a))[..., None, None] + cy0[None, None, None]
            ccx = np.broadcast_to(cx0, (n + 1, 2, ntj, nti))
            ccy = np.broadcast_to(cy0, (n + 1, 2, ntj, nti))
            c = _kernel(
                self.maps,
                prm,
                px.reshape(6, qt, -1),
                py.reshape(6, qt, -1),
                ccx.reshape(n + 1, -1),
                ccy.reshape(n + 1, -1),
                length,
                n_ext,
            )["cost"].reshape(2, ntj, nti)
            costs[..., self.n_trans] = np.where(inside, c[0], np.inf)
            costs[..., self.n_trans + 1] = np.where(inside, c[1], np.inf)
        full = np.full((_TILE, _TILE, self.n_prim), np.inf)
        full[:ntj, :nti] = costs
        tile = full.reshape(_TILE * _TILE, self.n_prim).tolist()
        self.n_tiles += 1
        self.tile_time += time.perf_counter() - t0
        return tile

    # ---- A*
    def run(self) -> tuple[list[Pose2] | None, Status, int]:
        ni, nij = self.ni, self.nij
        n_states, n_cls, n_trans = self.n_states, self.n_cls, self.n_trans
        toff = self.toff
        hxy = self.h
        goal_xy, goal_yaw = self.goal_xy, self.goal_yaw
        tiles = self.tiles
        nti = self.nti
        inf = math.inf
        n_total = n_states * nij
        g = [inf] * n_total
        closed = bytearray(n_total)
        parent = self.parent
        turn = self.turn
        start = self.j_start * ni + self.i_start
        g[start] = 0.0
        heap: list[tuple[float, float, int]] = [(hxy[start], hxy[start], start)]
        push, pop = heapq.heappush, heapq.heappop
        expanded = 0
        budget = self.budget
        deadline = self.deadline
        best = (hxy[start], 0.0, start)
        found = -1
        status = Status.NO_PATH
        rot = self.allow_rotation
        sh, msk = _TILE_SHIFT, _TILE - 1
        while heap:
            _, hu, u = pop(heap)
            if closed[u]:
                continue
            closed[u] = 1
            expanded += 1
            k, rem = divmod(u, nij)
            if goal_xy[rem] and goal_yaw[k]:
                found = u
                status = Status.OK
                break
            gu = g[u]
            if hu < best[0] or (hu == best[0] and gu < best[1]):
                best = (hu, gu, u)
            if expanded > budget:
                status = Status.NODE_LIMIT
                break
            if not expanded & 127 and time.perf_counter() > deadline:
                status = Status.TIMEOUT
                break
            j, i = divmod(rem, ni)
            t = (j >> sh) * nti + (i >> sh)
            tile = tiles[t]
            if tile is None:
                tile = tiles[t] = [None] * n_cls
            kc = k % n_cls
            tc = tile[kc]
            if tc is None:
                tc = tile[kc] = self._tile(i >> sh, j >> sh, kc)
            costs = tc[((j & msk) << sh) | (i & msk)]
            for pidx in range(n_trans):
                c = costs[pidx]
                if c == inf:
                    continue
                v = u + toff[pidx]
                ng = gu + c
                if ng < g[v]:
                    g[v] = ng
                    parent[v] = u
                    turn[v] = 0
                    hv = hxy[rem + toff[pidx]]
                    push(heap, (ng + hv, hv, v))
            if rot:
                for r, dk in ((0, 1), (1, -1)):
                    c = costs[n_trans + r]
                    if c == inf:
                        continue
                    kv = k + dk
                    if kv == n_states:
                        kv = 0
                    elif kv < 0:
                        kv = n_states - 1
                    v = kv * nij + rem
                    ng = gu + c
                    if ng < g[v]:
                        g[v] = ng
                        parent[v] = u
                        turn[v] = dk
                        push(heap, (ng + hu, hu, v))
        self.best = best
        if found < 0:
            return None, status, expanded
        return self._poses(found), status, expanded

    def _poses(self, node: int) -> list[Pose2]:
        chain = [node]
        start = self.j_start * self.ni + self.i_start
        while chain[-1] != start:
            chain.append(self.parent[chain[-1]])
        chain.reverse()
        poses = [self.start]
        turns = 0
        for b in chain[1:]:
            turns += self.turn[b]
            rb = b % self.nij
            jb, ib = divmod(rb, self.ni)
            if self.heading == 0.0:  # exact lattice coordinates in the world frame
                x = self.start.x + (ib - self.i_start) * self.s
                y = self.start.y + (jb - self.j_start) * self.s
            else:
                x, y = float(self.gxx[jb, ib]), float(self.gyy[jb, ib])
            poses.append(Pose2(x, y, self.start.yaw + turns * self.dth))
        return poses

    def best_path(self) -> list[Pose2]:
        if self.best is None:
            return [self.start]
        return self._poses(self.best[2])
