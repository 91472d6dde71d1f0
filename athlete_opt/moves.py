"""Move planner: the rolls, steps, chassis shifts and rotations that follow a chassis plan.

After the ATHLETE planning paper's move planner: a depth-first chronological backtracking search
whose branches at every node come from Algorithm 1 (SELECT-GOOD-MOVES): the roll, if the
maximum rollable distance along the chassis plan is positive, has the highest priority; then
steps (``p`` foothold candidates per leg, from the foothold QP) and chassis shifts (from the
chassis-shift QP), ordered by the progress they make.

The maximum rollable distance is found without search, as the paper describes: advance along the
chassis plan; when a wheel's progress is impeded (a rise or drop it cannot roll over, or
unacceptable terrain ahead), put down any lifted leg that is no longer impeded, and lift the
impeded one(s) straight up if the remaining stance stays stable (support margin) and
torque-feasible (contact-force QP). The :class:`~athlete_opt.commands.Roll` command carries that
lift / put-down schedule.

Progress is measured along the chassis plan with ``s`` [m]: arc length of the chassis path
plus ``ROTATION_RADIUS`` x |yaw change| for rotations (the feet's travel per radian).
World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from athlete_opt.commands import Command, LegEvent, Roll, Rotate, ShiftChassis, Step
from athlete_opt.errors import AthleteOptError, InvalidInput, Unreachable
from athlete_opt.geometry import Pose2, se3_from_pose2, wrap_angle
from athlete_opt.robot import AthleteModel
from athlete_opt.stability.support import support_margin
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["ChassisPath", "MovePlan", "MovePlanner", "RollOutcome"]

#: Foot travel per radian of chassis rotation used to weigh rotations in the progress [m/rad].
ROTATION_RADIUS = 2.5


# ---------------------------------------------------------------------------------------------
# the chassis plan as a path
# ---------------------------------------------------------------------------------------------
class ChassisPath:
    """A chassis plan (a list of :class:`Pose2`) as a path parameterized by progress ``s`` [m].

    ``s`` grows by the translation distance plus ``ROTATION_RADIUS * |dyaw|`` of each
    primitive; :meth:`pose_at` interpolates position and yaw linearly within a primitive.
    *Segments* are runs of primitives with the same kind (translation with one heading and no
    rotation, rotation in place, or mixed) and end where a single command must end.
    """

    def __init__(self, poses: Sequence[Pose2]) -> None:
        if len(poses) < 1:
            raise InvalidInput("a chassis plan needs at least one pose")
        self.poses = [p if isinstance(p, Pose2) else Pose2.from_array(p) for p in poses]
        xy = np.array([p.xy for p in self.poses])
        yaw = np.unwrap(np.array([p.yaw for p in self.poses]))
        self._xy, self._yaw = xy, yaw
        d = np.linalg.norm(np.diff(xy, axis=0), axis=1) if len(xy) > 1 else np.zeros(0)
        dy = np.abs(np.diff(yaw)) if len(yaw) > 1 else np.zeros(0)
        self._ds = d + ROTATION_RADIUS * dy
        self.s = np.concatenate([[0.0], np.cumsum(self._ds)])
        kinds = []
        for k in range(len(d)):
            if d[k] < 1e-9:
                kinds.append(("rot", float(np.sign(yaw[k + 1] - yaw[k]))))
            else:
                h = math.atan2(*(xy[k + 1] - xy[k])[::-1])
                kinds.append(("move", round(h, 6), bool(dy[k] > 1e-9)))
        self._kinds = kinds
        bounds = [0.0]
        for k in range(1, len(kinds)):
            if kinds[k] != kinds[k - 1] or kinds[k][0] == "move" and kinds[k][2]:
                bounds.append(float(self.s[k]))
        bounds.append(float(self.s[-1]))
        self.segment_bounds = np.array(sorted(set(bounds)))

    @property
    def length(self) -> float:
        """Total progress [m] from the first pose to the last."""
        return float(self.s[-1])

    def _index(self, s: float) -> tuple[int, float]:
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self.s, s, side="right") - 1)
        k = min(max(k, 0), max(len(self._ds) - 1, 0))
        if len(self._ds) == 0 or self._ds[k] <= 0:
            return k, 0.0
        return k, (s - self.s[k]) / self._ds[k]

    def pose_at(self, s: float) -> Pose2:
        """Interpolated chassis pose at progress ``s``."""
        if len(self.poses) == 1:
            return self.poses[0]
        k, u = self._index(s)
        xy = (1 - u) * self._xy[k] + u * self._xy[k + 1]
        yaw = (1 - u) * self._yaw[k] + u * self._yaw[k + 1]
        return Pose2(float(xy[0]), float(xy[1]), float(wrap_angle(yaw)))

    def direction_at(self, s: float) -> np.ndarray:
        """Unit xy direction of travel at ``s`` (the next translation if rotating in place)."""
        k, _ = self._index(s)
        for j in range(k, len(self._ds)):
            d = self._xy[j + 1] - self._xy[j]
            n = np.linalg.norm(d)
            if n > 1e-9:
                return d / n
        d = self._xy[-1] - self._xy[0]
        n = np.linalg.norm(d)
        if n > 1e-9:
            return d / n
        return np.array([math.cos(self.poses[-1].yaw), math.sin(self.poses[-1].yaw)])

    def segment_end(self, s: float) -> float:
        """Progress at which the segment containing ``s`` ends."""
        i = int(np.searchsorted(self.segment_bounds, s + 1e-9, side="right"))
        return float(self.segment_bounds[min(i, len(self.segment_bounds) - 1)])

    def project(self, pose: Pose2) -> float:
        """Progress ``s`` of the path point nearest to ``pose`` (position and yaw)."""
        if len(self.poses) == 1:
            return 0.0
        best, best_d = 0.0, math.inf
        for k in range(len(self._ds)):
            a, b = self._xy[k], self._xy[k + 1]
            ab = b - a
            L2 = float(ab @ ab)
            if L2 > 1e-12:
                u = float(np.clip((pose.xy - a) @ ab / L2, 0.0, 1.0))
            else:
                ya, yb = self._yaw[k], self._yaw[k + 1]
                span = yb - ya
                u = (
                    float(np.clip(wrap_angle(pose.yaw - ya) / span, 0.0, 1.0))
                    if abs(span) > 1e-12
                    else 0.0
                )
            p = a + u * ab
            yaw = self._yaw[k] + u * (self._yaw[k + 1] - self._yaw[k])
            dist = float(np.linalg.norm(pose.xy - p)) + ROTATION_RADIUS * abs(
                float(wrap_angle(pose.yaw - yaw))
            )
            if dist < best_d - 1e-12:
                best, best_d = float(self.s[k] + u * self._ds[k]), dist
        return best


# ---------------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------------
@dataclass
class RollOutcome:
    """The maximum roll from a stance along the chassis plan (no search).

    Attributes:
        distance: progress rolled [m] (0 if the first increment is already blocked).
        commands: the Roll / Rotate commands (one per chassis-plan segment crossed).
        stances: the stance after each command.
        s_end: progress reached.
        blocked: why the roll stopped ("" if it reached the requested end).
        lifted_events: (leg, "lift"/"put_down", s) in order.
        impeded_legs: the legs whose impediment stopped the roll.
        margins: the smallest support margin [m] during each command (legs lifted included).
    """

    distance: float
    commands: list[Command]
    stances: list[Stance]
    s_end: float
    blocked: str
    lifted_events: list[tuple[int, str, float]] = field(default_factory=list)
    impeded_legs: tuple[int, ...] = ()
    margins: list[float] = field(default_factory=list)


@dataclass
class MovePlan:
    """A sequence of commands that follows a chassis plan.

    Attributes:
        status: ``OK`` if the end of the chassis plan was reached; ``PARTIAL`` if only part
            (the plan is the best prefix found); ``TIMEOUT`` / ``NODE_LIMIT`` if a budget ran
            out with nothing useful; ``NO_PATH`` if no move makes progress at all.
        commands: the commands, in order.
        stances: ``stances[k]`` is the stance after ``commands[k]``.
        rationale: one line per command saying why it was chosen.
        progress: chassis-plan progress [m] after each command.
        margins: smallest support margin [m] during each command: the five-foot stance of a
            swinging leg, every increment of a roll (lifted legs included).
        goal_progress: progress [m] of the end of the chassis plan.
        failed_goal: when not OK, the goal that failed and why (for the executive).
        nodes_expanded: search nodes whose children were generated.
        solve_time: wall time [s].
        start: the initial stance.
    """

    status: Status
    commands: list[Command]
    stances: list[Stance]
    rationale: list[str]
    progress: list[float]
    margins: list[float]
    goal_progress: float
    failed_goal: str | None
    nodes_expanded: int
    solve_time: float
    start: Stance
    message: str = ""

    @property
    def success(self) -> bool:
        """True when the plan reaches the end of the chassis plan."""
        return self.status is Status.OK

    @property
    def final_stance(self) -> Stance:
        """The stance after the last command (the start if there are none)."""
        return self.stances[-1] if self.stances else self.start

    def counts(self) -> dict[str, int]:
        """Number of commands of each kind."""
        out: dict[str, int] = {}
        for c in self.commands:
            out[c.kind] = out.get(c.kind, 0) + 1
        return out

    @property
    def rolled_distance(self) -> float:
        """Metres rolled (translations of Roll commands)."""
        return float(sum(c.distance for c in self.commands if isinstance(c, Roll)))

    @property
    def stepped_distance(self) -> float:
        """Metres stepped (horizontal foot displacement of the Step commands)."""
        total, prev = 0.0, self.start
        for c, st in zip(self.commands, self.stances, strict=True):
            if isinstance(c, Step):
                total += float(np.linalg.norm(st.feet[c.leg, :2] - prev.feet[c.leg, :2]))
            prev = st
        return total

    def min_margin(self) -> float:
        """Smallest support margin [m] over the whole plan (during every command)."""
        return min([_support_margin(self.start), *self.margins])


# ---------------------------------------------------------------------------------------------
# stability helpers (independent of the footholds package: convex hull + signed distance)
# ---------------------------------------------------------------------------------------------
def _support_margin(stance: Stance) -> float:
    """:func:`athlete_opt.stability.support_margin`, ``-inf`` with fewer than three contacts."""
    if int(np.count_nonzero(stance.contacts)) < 3:
        return -math.inf
    return support_margin(stance)


@dataclass
class _Node:
    stance: Stance
    s: float
    depth: int
    commands: list[Command]
    stances: list[Stance]
    rationale: list[str]
    progress: list[float]
    margins: list[float]


@dataclass
class _Move:
    commands: list[Command]
    stances: list[Stance]
    rationale: list[str]
    s_after: float
    delta: float
    margins: list[float]
    leg: int = -1  # the leg a step moves or a shift frees (for the ordering)
    rank: int = 0  # 0 step, 1 smallest shift, 2 forward shift (ties of the ordering)


class MovePlanner:
    """Plans rolls, steps, shifts and rotations along a chassis plan (Algorithm 1 + DFS).

    Args:
        robot: the robot model.
        terrain: the local terrain (the cameras' view).
        margin: required support margin [m] of every stance in the plan (CoM to the support
            polygon's boundary), also while a leg is lifted.
        p: foothold (and shift) candidates per leg (Algorithm 1's ``p``).
        branch: how many of the prioritized step/shift moves a node may try (the paper keeps
            "only a small subset of the 7p prioritized moves").
        mu: friction coefficient for the torque/force checks.
        ds: roll increment [m] along the chassis plan.
        max_step: highest rise or drop [m] a rolling wheel can pass (default 0.4 x wheel
            radius).
        max_slope: steepest terrain [rad] a wheel rolls on or a foot stands on.
        lift_clearance: clearance [m] of a lifted wheel above the terrain it passes over.
        max_lifted: most legs lifted at once during a roll.
        belly_clearance: clearance [m] kept between the chassis and the terrain under it; the
            roll raises the chassis (active compliance) when the ground rises under it.
        max_torque_ratio: largest joint torque utilisation (|tau| / limit, at the best force
            distribution) a planned stance may need. Below 1 on purpose: the real robot's
            legs share the load as their servos and compliance settle, not optimally (the
            simulator shows ~1.4x the optimum with a leg lifted).
        lookahead: how far [m] a foot that does not block the roll may step ahead of its place
            in the nominal hexagon (along the chassis plan, at most to its end) and still
            count it as progress.
        max_shift: largest chassis shift [m] one ShiftChassis may make (a large shift puts a
            folded leg under the CoM, which then carries most of the load).
        step_pull: weight [1/m] of the foothold QP's pull towards where a step aims: the
            foot's hexagon place ``lookahead + 1 / step_pull`` further along the plan (at most
            its end). The QP pulls to ``aim - direction / step_pull``, so an unconstrained
            step lands on the aim and a constrained one as near it as reach, support and
            acceptable terrain allow; a strong pull keeps the stance near the hexagon, which
            keeps the legs that must be lifted later liftable.
        solver: QP backend name for the force and foothold QPs.
    """

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain,
        margin: float = 0.1,
        p: int = 3,
        branch: int = 6,
        mu: float = 0.5,
        ds: float = 0.05,
        max_step: float | None = None,
        max_slope: float = math.radians(25.0),
        lift_clearance: float = 0.15,
        max_lifted: int = 2,
        belly_clearance: float = 0.15,
        max_torque_ratio: float = 0.7,
        lookahead: float = 0.5,
        max_shift: float = 1.0,
        step_pull: float = 2.0,
        solver: str = "proxqp",
    ) -> None:
        if not isinstance(robot, AthleteModel):
            raise InvalidInput("robot must be an AthleteModel")
        if not isinstance(terrain, Terrain):
            raise InvalidInput("terrain must be a Terrain")
        for name, v in (("margin", margin), ("ds", ds), ("lift_clearance", lift_clearance)):
            if not math.isfinite(v) or v < 0 or (name == "ds" and v <= 0):
                raise InvalidInput(f"{name} must be a finite number >= 0 (ds > 0), got {v}")
        if p < 1 or branch < 1 or max_lifted < 1:
            raise InvalidInput("p, branch and max_lifted must be >= 1")
        self.robot = robot
        self.terrain = terrain
        self.margin = float(margin)
        self.p = int(p)
        self.branch = int(branch)
        self.mu = float(mu)
        self.ds = float(ds)
        self.r_wheel = robot.leg.wheel_radius
        self.max_step = 0.4 * self.r_wheel if max_step is None else float(max_step)
        self.max_slope = float(max_slope)
        self.lift_clearance = float(lift_clearance)
        self.max_lifted = int(max_lifted)
        self.solver = solver
        self.belly_clearance = float(belly_clearance)
        if not 0.0 < max_torque_ratio <= 1.0:
            raise InvalidInput(f"max_torque_ratio must be in (0, 1], got {max_torque_ratio}")
        self.max_torque_ratio = float(max_torque_ratio)
        self.lookahead = float(lookahead)
        self.max_shift = float(max_shift)
        if not math.isfinite(step_pull) or step_pull <= 0:
            raise InvalidInput(f"step_pull must be > 0 [1/m], got {step_pull}")
        self.step_pull = float(step_pull)
        self._force_cache: dict[bytes, bool] = {}
        self._checker: Any = None
        self._settle: float | None = None
        # sample points of the chassis disc (chassis frame) and its half thickness
        ring = [
            (rad * math.cos(a), rad * math.sin(a))
            for rad in (0.0, 0.6, 1.15)
            for a in np.linspace(
                0, 2 * math.pi, 1 if rad == 0 else int(8 * rad) + 4, endpoint=False
            )
        ]
        self._belly_pattern = np.array(ring)
        self._half_thickness = 0.175
        for go in robot.collision_model.geometryObjects:
            if go.name.startswith("chassis"):
                self._half_thickness = float(go.geometry.halfLength)
                self._belly_pattern *= float(go.geometry.radius) / 1.15

    # ------------------------------------------------------------------ checks
    def _torque_ok(self, stance: Stance) -> bool:
        from athlete_opt.stability import contact_forces

        key = np.round(stance.q, 6).tobytes() + stance.contacts.tobytes()
        if key not in self._force_cache:
            fr = contact_forces(self.robot, stance, mu=self.mu, solver=self.solver)
            self._force_cache[key] = (
                fr.status is Status.OK and fr.max_utilization <= self.max_torque_ratio + 1e-9
            )
        return self._force_cache[key]

    def is_stable(self, stance: Stance) -> bool:
        """Support margin >= ``margin`` and torque utilisation <= ``max_torque_ratio``."""
        return _support_margin(stance) >= self.margin - 1e-9 and self._torque_ok(stance)

    def _ground_ok(self, xy: np.ndarray) -> np.ndarray:
        """Per point ``(n, 2)``: known, on the map, not slippery, not steeper than max_slope."""
        t = self.terrain
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        ok = np.asarray(t.contains(xy), dtype=bool)
        if not ok.any():
            return ok
        z = np.asarray(t.height_at(xy[ok], outside="nan"), dtype=float)
        good = np.isfinite(z)
        good &= ~np.asarray(t.slippery_at(xy[ok]), dtype=bool)
        slope = np.asarray(t.slope_at(xy[ok], outside="nan"), dtype=float)
        good &= np.nan_to_num(slope, nan=np.inf) <= self.max_slope
        ok[ok] = good
        return ok

    _AHEAD = np.array([0.0, 0.5, 1.0])

    def _blocked(self, xy: np.ndarray, z_ref: np.ndarray, dirs: np.ndarray) -> list[str]:
        """Why each wheel in contact at ``xy`` ``(n, 2)`` cannot roll on ('' if it can).

        ``z_ref`` is each wheel's ground height, ``dirs`` ``(n, 2)`` its unit motion; the
        terrain is sampled over one wheel radius ahead.
        """
        n = xy.shape[0]
        f = self._AHEAD[None, :, None] * self.r_wheel
        pts = (xy[:, None, :] + f * dirs[:, None, :]).reshape(-1, 2)
        ok = self._ground_ok(pts).reshape(n, -1)
        z = np.full(pts.shape[0], np.nan)
        on = np.asarray(self.terrain.contains(pts), dtype=bool)
        z[on] = self.terrain.height_at(pts[on], outside="nan")
        z = z.reshape(n, -1)
        out = []
        for k in range(n):
            zk = z[k][np.isfinite(z[k])]
            rise = float(np.max(zk) - z_ref[k]) if zk.size else 0.0
            drop = float(z_ref[k] - np.min(zk)) if zk.size else 0.0
            if rise > self.max_step:
                out.append(f"a {rise:.2f} m rise")
            elif drop > self.max_step:
                out.append(f"a {drop:.2f} m drop")
            elif not ok[k].all():
                out.append("unacceptable terrain (unknown, slippery or steep)")
            else:
                out.append("")
        return out

    def _wheel_blocked(self, xy: np.ndarray, z_ref: float, direction: np.ndarray) -> str:
        """Why one wheel in contact at ``xy`` cannot roll on along ``direction``, or ''."""
        return self._blocked(xy[None], np.array([z_ref]), np.asarray(direction)[None])[0]

    def _put_down_ok(self, xy: np.ndarray, direction: np.ndarray) -> float | None:
        """Ground height where a lifted wheel may be put down and roll on, or None."""
        span = np.array([xy + f * self.r_wheel * direction for f in (-1.0, -0.5, 0.0, 0.5, 1.0)])
        if not self._ground_ok(span).all():
            return None
        z = self.terrain.height_at(span, outside="nan")
        if float(np.max(z) - np.min(z)) > self.max_step:
            return None
        return float(self.terrain.height_at(xy))

    # ------------------------------------------------------------------ the roll
    def _stance_at(
        self,
        base: Stance,
        rel: np.ndarray,
        pose: Pose2,
        contacts: np.ndarray,
        lifted_z: dict[int, float],
        h_body: float,
    ) -> Stance:
        """Stance with the feet at chassis-relative xy ``rel`` from ``pose``; raises Unreachable."""
        xy = pose.transform(rel)
        z = np.array(self.terrain.height_at(xy, outside="nan"), dtype=float)
        feet = np.column_stack([xy, z])
        for i, zi in lifted_z.items():
            feet[i, 2] = zi
        if not np.all(np.isfinite(feet)):
            raise Unreachable("a foot is over unknown terrain")
        zc = float(np.mean(feet[contacts, 2])) + h_body
        zc = max(zc, self._belly_floor(pose))
        chassis = se3_from_pose2(pose, zc)
        normals = base.normals.copy()
        cont = np.asarray(contacts, bool)
        if cont.any():
            normals[cont] = self.terrain.normal_at(xy[cont])
        wheels = np.array([base.q[self.robot.wheel_q_index(i)] for i in range(6)])
        return Stance.from_feet(self.robot, chassis, feet, cont, normals, wheels=wheels)

    def _belly_floor(self, pose: Pose2) -> float:
        """Lowest hip-plane height [m] keeping the belly ``belly_clearance`` above the ground.

        The terrain is sampled over the chassis disc; unknown cells are ignored.
        """
        pts = pose.transform(self._belly_pattern)
        z = self.terrain.height_at(pts, outside="nan")
        if not np.isfinite(z).any():
            return -math.inf
        return float(np.nanmax(z)) + self._half_thickness + self.belly_clearance

    def max_roll(self, stance: Stance, path: ChassisPath, s0: float, s_stop: float) -> RollOutcome:
        """Roll from ``stance`` (at progress ``s0``) as far as possible towards ``s_stop``.

        Follows the paper: advance by ``ds``; when a wheel in contact is impeded, put down
        any lifted leg that no longer is, and lift the impeded leg(s) straight up if the stance
        without them stays stable and torque-feasible, else stop. Returns one Roll/Rotate
        command per chassis-plan segment crossed.
        """
        p0 = path.pose_at(s0)
        rel = p0.inverse_transform(stance.feet[:, :2])
        contacts = stance.contacts.copy()
        lifted_z = {i: float(stance.feet[i, 2]) for i in range(6) if not contacts[i]}
        h_body = stance.height - float(np.mean(stance.feet[contacts, 2]))
        commands: list[Command] = []
        stances: list[Stance] = []
        events: list[tuple[int, str, float]] = []
        seg_start, seg_start_lifted = s0, tuple(sorted(lifted_z))
        seg_events: list[LegEvent] = []
        s, cur = s0, stance
        blocked, impeded_legs = "", ()
        margins: list[float] = []
        seg_min = _support_margin(stance)

        def close_segment(s_here: float, st: Stance) -> None:
            nonlocal seg_start, seg_events, seg_start_lifted, seg_min
            if s_here - seg_start < 1e-6:
                return
            pa, pb = path.pose_at(seg_start), path.pose_at(s_here)
            dist = float(np.linalg.norm(pb.xy - pa.xy))
            dyaw = float(wrap_angle(pb.yaw - pa.yaw))
            if dist < 1e-6:
                commands.append(Rotate(dyaw=dyaw))
            else:
                heading = math.atan2(pb.y - pa.y, pb.x - pa.x)
                sched = tuple(
                    LegEvent(e.leg, e.action, min(max(e.at, 0.0), dist), e.height)
                    for e in seg_events
                )
                commands.append(
                    Roll(
                        distance=dist,
                        heading=heading,
                        schedule=sched,
                        dyaw=dyaw,
                        initially_lifted=seg_start_lifted,
                    )
                )
            stances.append(st)
            margins.append(seg_min)
            seg_min = _support_margin(st)
            seg_start, seg_events = s_here, []
            seg_start_lifted = tuple(sorted(i for i in range(6) if not st.contacts[i]))

        def seg_dist(s_here: float) -> float:
            return float(np.linalg.norm(path.pose_at(s_here).xy - path.pose_at(seg_start).xy))

        s_stop = min(s_stop, path.length)
        while s < s_stop - 1e-9:
            seg_end = path.segment_end(s)
            s_next = min(s + self.ds, s_stop, seg_end)
            pose_n = path.pose_at(s_next)
            pose_c = path.pose_at(s)
            xy_c = pose_c.transform(rel)
            xy_n = pose_n.transform(rel)
            motion = xy_n - xy_c
            # 1. which wheels in contact are impeded on the way to s_next?
            impeded: dict[int, str] = {}
            norms = np.linalg.norm(motion, axis=1)
            moving = np.flatnonzero(contacts & (norms > 1e-9))
            if moving.size:
                whys = self._blocked(
                    xy_n[moving], cur.feet[moving, 2], motion[moving] / norms[moving, None]
                )
                impeded = {int(i): w for i, w in zip(moving, whys, strict=True) if w}
            # 2. put down lifted legs that are no longer impeded (at the current position)
            for i in sorted(lifted_z):
                d = motion[i]
                n = float(np.linalg.norm(d))
                dirn = d / n if n > 1e-9 else path.direction_at(s)
                zg = self._put_down_ok(xy_c[i], dirn)
                if zg is None or self._wheel_blocked(xy_n[i], zg, dirn):
                    continue
                c2 = contacts.copy()
                c2[i] = True
                lz = {k: v for k, v in lifted_z.items() if k != i}
                try:
                    cand = self._stance_at(cur, rel, pose_c, c2, lz, h_body)
                except (Unreachable, AthleteOptError):
                    continue
                if not self.is_stable(cand):
                    continue
                contacts, lifted_z, cur = c2, lz, cand
                seg_min = min(seg_min, _support_margin(cur))
                events.append((i, "put_down", s))
                seg_events.append(LegEvent(i, "put_down", seg_dist(s)))
            # 3. lift the impeded legs if the rest stays stable
            if impeded:
                c2 = contacts.copy()
                for i in impeded:
                    c2[i] = False
                if int((~c2).sum()) > self.max_lifted or c2.sum() < 3:
                    blocked = self._blocked_text(s, impeded, "too many legs would be lifted")
                    impeded_legs = tuple(impeded)
                    break
                lz = dict(lifted_z)
                for i in impeded:
                    lz[i] = self._lift_height(path, s, s_stop, rel, i)
                try:
                    cand = self._stance_at(cur, rel, pose_c, c2, lz, h_body)
                except (Unreachable, AthleteOptError) as exc:
                    blocked = self._blocked_text(s, impeded, f"the lifted leg cannot reach: {exc}")
                    impeded_legs = tuple(impeded)
                    break
                if _support_margin(cand) < self.margin:
                    blocked = self._blocked_text(
                        s, impeded, f"lifting would leave margin {_support_margin(cand):.2f} m"
                    )
                    impeded_legs = tuple(impeded)
                    break
                if not self._torque_ok(cand):
                    blocked = self._blocked_text(s, impeded, "lifting would exceed a joint torque")
                    impeded_legs = tuple(impeded)
                    break
                ground = {i: float(cur.feet[i, 2]) for i in impeded}
                contacts, lifted_z, cur = c2, lz, cand
                seg_min = min(seg_min, _support_margin(cur))
                for i in impeded:
                    events.append((i, "lift", s))
                    raise_by = max(1e-3, lz[i] - ground[i])
                    seg_events.append(LegEvent(i, "lift", seg_dist(s), height=raise_by))
            # 4. advance
            try:
                nxt = self._stance_at(cur, rel, pose_n, contacts, lifted_z, h_body)
            except (Unreachable, AthleteOptError) as exc:
                blocked = f"roll blocked at s={s:.2f} m: {exc}"
                break
            if _support_margin(nxt) < self.margin:
                blocked = f"roll blocked at s={s:.2f} m: margin {_support_margin(nxt):.2f} m"
                break
            cur, s = nxt, s_next
            seg_min = min(seg_min, _support_margin(cur))
            if s >= seg_end - 1e-9:
                close_segment(s, cur)
        # the final stance must pass the torque check; back off to the last verified stance
        if s - seg_start > 1e-6:
            if not self._torque_ok(cur):
                blocked = blocked or f"roll stopped at s={s:.2f} m: torque limit"
                # give up the unverified tail of this segment
                cur = stances[-1] if stances else stance
                s = seg_start
            else:
                close_segment(s, cur)
        return RollOutcome(
            distance=s - s0,
            commands=commands,
            stances=stances,
            s_end=s,
            blocked=blocked,
            lifted_events=events,
            margins=margins,
            impeded_legs=impeded_legs,
        )

    def _blocked_text(self, s: float, impeded: dict[int, str], why: str) -> str:
        parts = ", ".join(f"{v} under leg {k}" for k, v in sorted(impeded.items()))
        return f"roll blocked at s={s:.2f} m by {parts}; {why}"

    def _lift_height(
        self, path: ChassisPath, s: float, s_stop: float, rel: np.ndarray, leg: int
    ) -> float:
        """Height [m] at which a wheel lifted at ``s`` clears its track ahead (2 m lookahead)."""
        ss = np.arange(s, min(s_stop, s + 2.0) + 1e-9, self.ds)
        pts = np.array([path.pose_at(v).transform(rel[leg]) for v in ss])
        z = self.terrain.height_at(pts, outside="nan")
        z0 = float(self.terrain.height_at(pts[0], outside="nan"))
        top = float(np.nanmax(z)) if np.isfinite(z).any() else z0
        return max(z0 + 0.2, top + self.lift_clearance)

    def _step_feasible(self, stance: Stance, leg: int, target: np.ndarray) -> bool:
        """The C-space planner's search-free checks (:func:`trajectory.check_step_target`).

        IK, self-collision and wheel clearance at the target and along the vertical lift-off
        and touch-down lines: a step that fails them would be refused by the C-space planner.
        """
        from athlete_opt import trajectory

        if self._checker is None:
            self._checker = trajectory.get_checker(self.robot, self.terrain)
        status, _ = trajectory.check_step_target(
            self.robot, stance, leg, target, self.terrain, self._checker
        )
        return status is Status.OK

    def _excluded(self, c: Command) -> bool:
        for e in getattr(self, "_exclude", ()):
            if type(e) is not type(c):
                continue
            if isinstance(c, Step) and e.leg == c.leg:
                if np.linalg.norm(np.asarray(e.target) - np.asarray(c.target)) < 0.15:
                    return True
            elif isinstance(c, ShiftChassis):
                if np.linalg.norm(e.delta - c.delta) < 0.05:
                    return True
            elif isinstance(c, Roll):
                if abs(e.distance - c.distance) < 0.1 and abs(e.heading - c.heading) < 0.05:
                    return True
        return False

    # ------------------------------------------------------------------ Algorithm 1
    def select_good_moves(self, node: _Node, path: ChassisPath) -> Iterator[_Move]:
        """Algorithm 1: yield the node's moves, most favoured first (roll, then by progress)."""
        s_goal = path.length
        roll = self.max_roll(node.stance, path, node.s, s_goal)
        if roll.distance > 1e-6 and roll.commands and not self._excluded(roll.commands[0]):
            yield _Move(
                commands=roll.commands,
                stances=roll.stances,
                margins=roll.margins,
                rationale=self._roll_rationale(roll),
                s_after=roll.s_end,
                delta=roll.distance,
            )
        # steps and shifts, ordered by progress
        yield from self._steps_and_shifts(node, path, roll)

    def _roll_rationale(self, roll: RollOutcome) -> list[str]:
        out = []
        for c, st in zip(roll.commands, roll.stances, strict=True):
            lifts = ""
            if isinstance(c, Roll) and c.schedule:
                lifts = "; " + ", ".join(
                    f"{e.action.replace('_', ' ')} leg {e.leg} at {e.at:.2f} m" for e in c.schedule
                )
            end = f"; then {roll.blocked}" if roll.blocked and c is roll.commands[-1] else ""
            out.append(
                f"roll first (Algorithm 1): {c.describe()}{lifts}, margin "
                f"{_support_margin(st):.2f} m{end}"
            )
        return out

    def _steps_and_shifts(
        self, node: _Node, path: ChassisPath, roll: RollOutcome
    ) -> Iterator[_Move]:
        from athlete_opt import footholds

        st = node.stance
        direction = path.direction_at(node.s)
        moves: list[_Move] = []
        needs_shift: list[int] = list(roll.impeded_legs)
        blocking = set(roll.impeded_legs)
        # a free foot is credited with the progress up to its hexagon place ``lookahead``
        # further along the plan; a step aims ``1 / step_pull`` beyond that (both at most
        # the plan's end); the foothold QP pulls to ``aim - d / step_pull``, so that an
        # unconstrained step lands on the aim
        credit = self.robot.nominal_foot_xy(path.pose_at(node.s + self.lookahead))
        aim = self.robot.nominal_foot_xy(
            path.pose_at(node.s + self.lookahead + 1.0 / self.step_pull)
        )
        pull_to = aim - direction[None, :] / self.step_pull
        ahead = (credit - st.feet[:, :2]) @ direction
        # at the end of the plan: how far each foot is behind its final place beyond the
        # settle tolerance (what :meth:`settled` checks)
        at_end = node.s >= path.length - 1e-6
        tol = self._settle if self._settle is not None else math.inf
        excess = np.maximum(0.0, self._end_lag(st, path) - tol)
        # steps: legs whose foot lags behind the chassis first
        for leg in range(6):
            try:
                fh = footholds.solve_foothold(
                    self.robot,
                    st,
                    leg=leg,
                    terrain=self.terrain,
                    direction=tuple(direction),
                    p=self.p,
                    margin=self.margin,
                    solver=self.solver,
                    mu=self.mu,
                    # a lifted foot may be put down anywhere, even behind: it only helps;
                    # so may a foot ahead of its place step back towards it
                    min_progress=0.0 if st.contacts[leg] and ahead[leg] > 0 else None,
                    max_torque=1.0 if not st.contacts[leg] else self.max_torque_ratio,
                    nominal=pull_to[leg],
                    pull=self.step_pull,
                )
            except AthleteOptError:
                continue
            if fh.status is Status.NEEDS_SHIFT:
                needs_shift.append(leg)
                continue
            if fh.status is not Status.OK:
                continue
            swing = st.with_contacts([bool(c) and i != leg for i, c in enumerate(st.contacts)])
            swing_margin = _support_margin(swing)
            lifted_already = not st.contacts[leg]
            if not lifted_already and (
                swing_margin < self.margin - 1e-9 or not self._torque_ok(swing)
            ):
                needs_shift.append(leg)
                continue
            for c in fh.candidates[: self.p]:
                new = c.stance
                if not new.contacts[leg]:
                    continue
                delta = float((c.position[:2] - st.feet[leg, :2]) @ direction)
                if leg not in blocking and at_end:
                    # the chassis is there: only what brings a foot left behind up counts
                    after = max(0.0, float(self._end_lag(new, path)[leg]) - tol)
                    delta = float(excess[leg]) - after
                elif leg not in blocking:
                    # a free leg's step is worth what it catches up on its place ahead (a
                    # foot already there gains nothing by stepping on), or how much nearer
                    # that place it lands (a recentring step)
                    settle = float(
                        np.linalg.norm(st.feet[leg, :2] - credit[leg])
                        - np.linalg.norm(c.position[:2] - credit[leg])
                    )
                    delta = max(min(delta, float(ahead[leg])), settle)
                if lifted_already:
                    delta = max(delta, 0.05) + 10.0  # putting a lifted foot down comes first
                if delta <= 0.02:
                    continue
                if not self.is_stable(new):
                    continue
                pos = np.asarray(c.position, dtype=float)
                if not self._step_feasible(st, leg, pos):
                    continue
                moves.append(
                    _Move(
                        commands=[Step(leg=leg, target=pos)],
                        stances=[new],
                        rationale=[
                            f"step leg {leg} {delta:.2f} m forward onto "
                            f"z={pos[2]:.2f} m (foothold QP candidate), margin "
                            f"{_support_margin(new):.2f} m"
                            + (f"; {roll.blocked}" if roll.blocked else "")
                        ],
                        s_after=node.s,
                        delta=delta,
                        margins=[min(swing_margin, _support_margin(new))],
                        leg=leg,
                    )
                )
        # shifts: chassis moves that let a blocked leg be lifted (the roll's impeded legs and
        # the legs whose foothold QP said NEEDS_SHIFT), else one for the most lagging foot
        if not needs_shift:
            lag = (st.feet[:, :2] - st.chassis.translation[:2]) @ direction
            nominal = (self.robot.nominal_foot_xy(st.pose2) - st.pose2.xy) @ direction
            order = np.argsort(lag - nominal)
            needs_shift = [int(i) for i in order if st.contacts[i]][:1]
        tried = set()
        for leg in needs_shift:
            if leg in tried or not st.contacts[leg]:
                continue
            tried.add(leg)
            # two shifts per leg: the one that makes most progress, and the smallest one
            # (which keeps the rear legs from being stretched behind the chassis)
            for want in (tuple(direction), None):
                try:
                    sh = footholds.solve_shift(
                        self.robot,
                        st,
                        lift_leg=leg,
                        terrain=self.terrain,
                        direction=want,
                        margin=self.margin,
                        solver=self.solver,
                        mu=self.mu,
                        max_torque=self.max_torque_ratio,
                        max_shift=self.max_shift,
                    )
                except AthleteOptError:
                    continue
                if sh.status is not Status.OK:
                    continue
                d = np.asarray(sh.shift, dtype=float)
                if float(np.linalg.norm(d)) < 0.01:
                    continue
                new = sh.stance
                if not self.is_stable(new):
                    continue
                s_new = path.project(new.pose2)
                delta = float(d[:2] @ direction)
                kind = "forward" if want is not None else "smallest"
                moves.append(
                    _Move(
                        commands=[ShiftChassis(float(d[0]), float(d[1]), float(d[2]))],
                        stances=[new],
                        rationale=[
                            f"shift chassis by ({d[0]:.2f}, {d[1]:.2f}, {d[2]:.2f}) m ({kind} "
                            f"shift) so that leg {leg} can be lifted, margin "
                            f"{_support_margin(new):.2f} m"
                        ],
                        s_after=max(node.s, s_new),
                        delta=delta,
                        margins=[min(_support_margin(st), _support_margin(new))],
                        leg=leg,
                        rank=2 if want is not None else 1,
                    )
                )
        # Algorithm 1 orders by progress (delta, largest first); ties: steps before shifts,
        # the smallest shift before the forward one (a forward shift stretches the rear legs)
        moves = [m for m in moves if not self._excluded(m.commands[0])]
        moves.sort(key=lambda m: (-m.delta, m.rank))
        yield from moves[: self.branch]

    # ------------------------------------------------------------------ search
    def plan(
        self,
        stance: Stance,
        chassis_plan: Any,
        max_moves: int = 10,
        timeout: float = 5.0,
        max_nodes: int = 100,
        goal_tolerance: float = 0.05,
        backtrack: bool = True,
        exclude: Sequence[Command] = (),
        settle_tolerance: float | None = 0.6,
    ) -> MovePlan:
        """Plan moves from ``stance`` to the end of ``chassis_plan``.

        Args:
            stance: the current stance (must be stable with ``margin``).
            chassis_plan: a :class:`~athlete_opt.chassis.ChassisPlan` (its ``poses``) or a
                sequence of :class:`Pose2`.
            max_moves: search depth (moves; a roll across several plan segments is one move).
            timeout: wall-time budget [s].
            max_nodes: expansion budget.
            goal_tolerance: progress [m] short of the end that counts as reached.
            backtrack: False gives the pure greedy planner (always the first move of
                Algorithm 1, never an alternative) for comparison.
            exclude: commands not to propose again (a step of the same leg within 0.15 m of
                the same target, a shift within 0.05 m, a roll within 0.1 m): what failed in
                execution or what the operator rejected.
            settle_tolerance: the plan ends only when every foot is in contact and none is
                more than this distance [m] behind its place in the nominal hexagon of the
                last chassis pose (along the direction of travel): no leg is left stretched
                behind, e.g. below a ledge the others have climbed (None: any six-foot stance
                at the end counts).

        Returns:
            A :class:`MovePlan`; when the end is not reached, the deepest-progress plan found
            with status ``PARTIAL`` (or ``NO_PATH`` if nothing moved) and ``failed_goal``.

        Raises:
            InvalidInput: an empty chassis plan, or a start stance that is not stable.
        """
        t0 = time.perf_counter()
        self._exclude = list(exclude)
        self._settle = settle_tolerance
        poses = getattr(chassis_plan, "poses", chassis_plan)
        path = ChassisPath(list(poses))
        if not isinstance(stance, Stance):
            raise InvalidInput("stance must be a Stance")
        if _support_margin(stance) < 0:
            raise InvalidInput(
                f"the start stance is not statically stable (margin {_support_margin(stance):.3f}"
                " m); shift the chassis or put the lifted feet down first"
            )
        s0 = path.project(stance.pose2)
        root = _Node(stance, s0, 0, [], [], [], [], [])
        goal = path.length - goal_tolerance
        best = root
        best_blocked = ""
        nodes = 0
        visited: set[bytes] = set()
        status = Status.NO_PATH
        stack: list[tuple[_Node, Iterator[_Move]]] = [(root, self.select_good_moves(root, path))]
        visited.add(self._key(stance))
        found: _Node | None = None
        while stack:
            if time.perf_counter() - t0 > timeout:
                status = Status.TIMEOUT
                break
            node, it = stack[-1]
            try:
                mv = next(it)
            except StopIteration:
                stack.pop()
                if not backtrack:
                    break
                continue
            except AthleteOptError as exc:  # a QP failed in a way we did not expect
                best_blocked = best_blocked or f"move generation failed: {exc}"
                stack.pop()
                continue
            child = _Node(
                stance=mv.stances[-1],
                s=mv.s_after,
                depth=node.depth + 1,
                commands=node.commands + mv.commands,
                stances=node.stances + mv.stances,
                rationale=node.rationale + mv.rationale,
                progress=node.progress + [mv.s_after] * len(mv.commands),
                margins=node.margins + mv.margins,
            )
            key = self._key(child.stance)
            if key in visited:
                continue
            if not backtrack:
                stack.pop()  # greedy: the first move is the only one ever tried
            visited.add(key)
            if (child.s, child.depth * -1) > (best.s, best.depth * -1) or (
                child.s > best.s - 1e-9
                and child.stance.contacts.all()
                and not best.stance.contacts.all()
            ):
                best = child
            if child.s >= goal and self.settled(child.stance, path, settle_tolerance):
                found = child
                status = Status.OK
                break
            if child.depth >= max_moves:
                continue
            nodes += 1
            if nodes > max_nodes:
                status = Status.NODE_LIMIT
                break
            stack.append((child, self.select_good_moves(child, path)))
        result = found or best
        if found is None:
            if result is not root:
                status = Status.PARTIAL
            why = best_blocked
            if not why:
                probe = self.max_roll(result.stance, path, result.s, path.length)
                why = probe.blocked or "no move makes progress"
            pose = path.pose_at(result.s)
            failed = (
                f"reach the end of the chassis plan (progress {path.length:.2f} m, pose "
                f"({path.poses[-1].x:.2f}, {path.poses[-1].y:.2f}, {path.poses[-1].yaw:.2f})): "
                f"stuck at progress {result.s:.2f} m near ({pose.x:.2f}, {pose.y:.2f}) after "
                f"{len(result.commands)} commands ({status.value}): {why}"
            )
        else:
            failed = None
        return MovePlan(
            status=status,
            commands=result.commands,
            stances=result.stances,
            rationale=result.rationale,
            progress=result.progress,
            margins=result.margins,
            goal_progress=path.length,
            failed_goal=failed,
            nodes_expanded=nodes,
            solve_time=time.perf_counter() - t0,
            start=stance,
            message="" if failed is None else failed,
        )

    def settled(self, stance: Stance, path: ChassisPath, tolerance: float | None) -> bool:
        """All feet down, none more than ``tolerance`` [m] behind its place at the path's end.

        "Behind" is along the final direction of travel, from the foot's place in the nominal
        hexagon of the last chassis pose (a foot may end ahead of it or beside it: its place
        may be on a rock).
        """
        if not stance.contacts.all():
            return False
        return tolerance is None or bool(np.all(self._end_lag(stance, path) <= tolerance))

    def _end_lag(self, stance: Stance, path: ChassisPath) -> np.ndarray:
        """``(6,)`` how far [m] each foot is behind its hexagon place at the path's end."""
        nominal = self.robot.nominal_foot_xy(path.poses[-1])
        return (nominal - stance.feet[:, :2]) @ path.direction_at(path.length)

    @staticmethod
    def _key(stance: Stance) -> bytes:
        p = stance.pose2
        a = np.concatenate(
            [np.round(stance.feet.ravel() / 0.03), np.round([p.x / 0.03, p.y / 0.03, p.yaw / 0.02])]
        )
        return a.astype(np.int64).tobytes() + stance.contacts.tobytes()
