"""Memoised feasibility checks of the move planner: stability, torque, footholds, shifts.

Every check is a pure function of the stance (chassis placement, joint configuration, contact
flags) and the planner's settings, so its answer is kept per stance key (per ``(stance, leg)``
for the foothold and shift QPs): backtracking re-visits siblings' stances without re-solving.
Only the failures a QP or an IK is expected to raise (:class:`~athlete_opt.errors.SolveError`)
read as "infeasible"; anything else is a programming error and propagates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from athlete_opt import footholds
from athlete_opt.errors import SolveError
from athlete_opt.footholds.problem import StanceMemo
from athlete_opt.fork_ik import fork_frame
from athlete_opt.geometry import joint_travel, wrap_angle
from athlete_opt.moves.settings import MoveSettings
from athlete_opt.robot import AthleteModel
from athlete_opt.stability import contact_forces, support_margin
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = [
    "MAX_STEP_DURATION",
    "MAX_WRIST_JUMP",
    "REACH_MARGIN",
    "STEP_HEADINGS",
    "Feasibility",
    "margin_of",
    "stance_key",
    "step_duration",
    "step_duration_bound",
    "step_lift_height",
    "swing_in_reach",
    "swing_key",
    "wheel_heading",
    "wrist_wraps",
]


def margin_of(stance: Stance) -> float:
    """Support margin [m] of ``stance`` (``-inf`` with fewer than three contacts)."""
    if int(np.count_nonzero(stance.contacts)) < 3:
        return -math.inf
    return float(support_margin(stance))


def stance_key(stance: Stance) -> bytes:
    """Exact identity of a stance for memoisation (configuration to 1e-6, contacts)."""
    return np.round(stance.q, 6).tobytes() + stance.contacts.tobytes()


def swing_key(robot: AthleteModel, stance: Stance, leg: int) -> bytes:
    """The part of ``stance`` a swing of ``leg`` depends on, exactly (bytes of the floats).

    :func:`step_lift_height` (:func:`swing_in_reach`, :func:`step_duration_bound`) reads
    of the stance only the chassis placement, the leg's foot, contact flag and joint angles:
    two stances with the same key give the same answers for every target of that leg.
    """
    return (
        bytes((int(leg), bool(stance.contacts[leg])))
        + np.asarray(stance.chassis.homogeneous, dtype=float).tobytes()
        + stance.feet[leg].tobytes()
        + stance.q[robot.q_indices(leg)].tobytes()
    )


class Feasibility:
    """The checks one planner makes, memoised per stance (and leg).

    Args:
        robot: the robot model.
        terrain: the terrain the feet stand on.
        settings: the planner's validated settings (margin, mu, torque ratio, solver...).
    """

    def __init__(self, robot: AthleteModel, terrain: Terrain, settings: MoveSettings) -> None:
        self.robot = robot
        self.terrain = terrain
        self.settings = settings
        self._torque: dict[bytes, bool] = {}
        self._step: dict[tuple[bytes, int, bytes], bool] = {}
        self._lift: dict[tuple[bytes, int, bytes], float] = {}
        self._lift_exact: dict[bytes, float] = {}
        self._foothold: dict[tuple[Any, ...], Any] = {}
        self._shift: dict[tuple[Any, ...], Any] = {}
        self._checker: Any = None
        #: what the shift QPs compute from a stance alone (kept per stance object)
        self._shift_memo = StanceMemo(size=1024, by_value=True)
        self.counts = {"force_qp": 0, "foothold_qp": 0, "shift_qp": 0, "step_check": 0}

    def torque_ok(
        self, stance: Stance, ratio: float | None = None, objective: str = "min_max"
    ) -> bool:
        """The contact-force QP finds forces within ``ratio`` x every joint's torque limit.

        ``objective="min_max"``: the best force distribution (what the stance could hold);
        ``"quadratic"``: the least-squares one (sum of squared utilisations), nearer how
        the simulator's compliant legs share the load while a roll goes on with a leg lifted.
        """
        r = self.settings.max_torque_ratio if ratio is None else ratio
        key = stance_key(stance) + np.float64(r).tobytes() + objective.encode()
        hit = self._torque.get(key)
        if hit is None:
            self.counts["force_qp"] += 1
            try:
                fr = contact_forces(
                    self.robot,
                    stance,
                    mu=self.settings.mu,
                    solver=self.settings.solver,
                    objective=objective,  # type: ignore[arg-type]
                )
                hit = fr.status is Status.OK and fr.max_utilization <= r + 1e-9
            except SolveError:
                hit = False
            self._torque[key] = hit
        return hit

    def is_stable(self, stance: Stance) -> bool:
        """Support margin >= ``margin`` and torque utilisation <= ``max_torque_ratio``."""
        return margin_of(stance) >= self.settings.margin - 1e-9 and self.torque_ok(stance)

    def step_ok(self, stance: Stance, leg: int, target: np.ndarray) -> bool:
        """The C-space planner's search-free checks (:func:`trajectory.check_step_target`).

        IK, self-collision and wheel clearance at the target and along the vertical lift-off
        and touch-down lines: a step that fails them would be refused by the C-space planner.
        Also the swing the robot's step controller flies (:func:`swing_in_reach`): straight up
        to ``lift_height`` above the higher of start and target, across, straight down.
        """
        t = np.asarray(target, dtype=float)
        key = (stance_key(stance), int(leg), np.round(t, 6).tobytes())
        hit = self._step.get(key)
        if hit is None:
            self.counts["step_check"] += 1
            from athlete_opt import trajectory  # heavy (OMPL, coal): only when a step is checked

            if self._checker is None:
                self._checker = trajectory.get_checker(self.robot, self.terrain)
            try:
                status, _ = trajectory.check_step_target(
                    self.robot, stance, leg, t, self.terrain, self._checker
                )
                hit = status is Status.OK and self.lift_height(stance, leg, t) > 0
            except SolveError:
                hit = False
            self._step[key] = hit
        return hit

    def lift_height(self, stance: Stance, leg: int, target: np.ndarray) -> float:
        """:func:`step_lift_height` [m] (0 if no swing fits), memoised per (stance, leg, target)."""
        t = np.asarray(target, dtype=float)
        key = (stance_key(stance), int(leg), np.round(t, 6).tobytes())
        hit = self._lift.get(key)
        if hit is None:
            # the swing depends on the stance only through the leg's own part of it: the
            # sibling nodes' stances that differ in another leg share the answer (exact key)
            exact = swing_key(self.robot, stance, leg) + t.tobytes()
            hit = self._lift_exact.get(exact)
            if hit is None:
                hit = step_lift_height(self.robot, stance, leg, t)
                self._lift_exact[exact] = hit
            self._lift[key] = hit
        return hit

    def foothold(self, stance: Stance, leg: int, **kw: Any) -> Any:
        """:func:`athlete_opt.footholds.solve_foothold`, memoised; None if it raised SolveError."""
        key = (stance_key(stance), int(leg), _kw_key(kw))
        if key not in self._foothold:
            self.counts["foothold_qp"] += 1
            s = self.settings
            try:
                self._foothold[key] = footholds.solve_foothold(
                    self.robot,
                    stance,
                    leg=leg,
                    terrain=self.terrain,
                    p=s.p,
                    margin=s.margin,
                    solver=s.solver,
                    mu=s.mu,
                    **kw,
                )
            except SolveError:
                self._foothold[key] = None
        return self._foothold[key]

    def shift(self, stance: Stance, leg: int, **kw: Any) -> Any:
        """:func:`athlete_opt.footholds.solve_shift`, memoised; None if it raised SolveError."""
        key = (stance_key(stance), int(leg), _kw_key(kw))
        if key not in self._shift:
            self.counts["shift_qp"] += 1
            s = self.settings
            try:
                self._shift[key] = footholds.solve_shift(
                    self.robot,
                    stance,
                    lift_leg=leg,
                    terrain=self.terrain,
                    margin=s.margin,
                    solver=s.solver,
                    mu=s.mu,
                    max_shift=s.max_shift,
                    memo=self._shift_memo,
                    **kw,
                )
            except SolveError:
                self._shift[key] = None
        return self._shift[key]


def swing_in_reach(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    lift_height: float = 0.3,
    joint_margin: float = 0.0,
    reach_margin: float = 0.0,
) -> bool:
    """The step's box-shaped swing is within ``leg``'s reach from the stance's chassis.

    The executed step (a :class:`~athlete_opt.commands.Step` with its default
    ``lift_height``) lifts the foot straight up to ``apex = max(z_start, z_target) +
    lift_height``, swings it across at that height and lowers it onto the target; the robot
    refuses a step whose lines leave the leg's workspace, even for a foot already in the air
    (the C-space planner then swings from where the foot is). Sampled every ~5 cm; the hip and
    knee joints (which do not depend on the wrist solution) within their limits; across the
    top, by ``joint_margin`` [rad] and with the ankle ``reach_margin`` [m] short of full
    extension (the planner keeps both margins there: the robot flies the swing from its
    measured chassis, which rides a little lower than the rigid stance's).
    """
    p0 = np.asarray(stance.feet[leg], dtype=float)
    pt = np.asarray(target, dtype=float)
    apex = max(float(p0[2]), float(pt[2])) + lift_height
    a0, a1 = np.r_[p0[:2], apex], np.r_[pt[:2], apex]
    span = float(np.linalg.norm(a1 - a0))
    lines = [
        np.linspace(p0, a0, 6),
        np.linspace(a0, a1, max(2, int(span / 0.05) + 2)),
        np.linspace(a1, pt, 6),
    ]
    pts = np.concatenate(lines)
    q, miss, _ = robot.leg_ik_batch(leg, stance.chassis, pts)
    lo, hi = robot.leg_limits(leg)
    # the margins along the swing at the apex (the vertical lines end where the foot stands)
    top = np.zeros(len(pts), dtype=bool)
    top[len(lines[0]) : len(lines[0]) + len(lines[1])] = True
    d = np.where(top, joint_margin, 0.0)[:, None] - 1e-9
    inside = np.all((q[:, :3] >= lo[:3] + d) & (q[:, :3] <= hi[:3] - d), axis=1)
    if not (np.all(miss <= 1e-9) and np.all(inside)):
        return False
    if reach_margin > 0.0:  # the slack across the top (only once the swing is in reach)
        _, slack, _ = robot.leg_ik_batch(
            leg, stance.chassis, pts[top], extension_margin=reach_margin
        )
        return bool(np.all(slack <= 1e-9))
    return True


#: Slack [m] the planner keeps between a swinging leg's ankle and full extension across the
#: top of the swing: the robot flies the swing from its measured chassis, which rides ~2 cm
#: lower than the rigid stance's and ends commands a few centimetres off the planned pose.
#: (A margin on the joint limits there too, 0.03 rad, left the 0.1 m drop at 30 deg without
#: a plan.)
REACH_MARGIN = 0.03


#: Swing lift heights [m] tried for a foot already in the air, highest first (a foot on the
#: ground always lifts by the first).
LIFT_HEIGHTS = (0.3, 0.2, 0.1, 0.05)


def step_lift_height(robot: AthleteModel, stance: Stance, leg: int, target: np.ndarray) -> float:
    """The :class:`~athlete_opt.commands.Step` ``lift_height`` [m] whose swing the robot flies.

    A foot on the ground lifts by ``LIFT_HEIGHTS[0]`` (0.3 m, the default); a foot already in
    the air (lifted over an obstacle by a roll) is high enough already and lifts by the
    largest of ``LIFT_HEIGHTS`` whose swing :func:`swing_in_reach` with the planner's margins
    (``REACH_MARGIN``: the robot refuses a step whose apex is out of reach
    from its measured chassis) and takes at most ``MAX_STEP_DURATION`` for every wheel
    heading in ``STEP_HEADINGS`` (:func:`step_duration`). 0 if none does.
    """
    heights = LIFT_HEIGHTS if not stance.contacts[leg] else LIFT_HEIGHTS[:1]
    for h in heights:
        if swing_in_reach(robot, stance, leg, target, h, reach_margin=REACH_MARGIN) and (
            step_duration_bound(robot, stance, leg, target, h) <= MAX_STEP_DURATION
        ):
            return h
    return 0.0


#: Longest a planned step may take [s]: half the robot's cap on one command (600 s, which
#: also counts the weight shift and settling). A swing whose wrist must turn round on the way
#: takes ~600 s; an ordinary one 15-40 s.
MAX_STEP_DURATION = 300.0
#: Wheel headings [rad] about the chassis yaw a foot may hold when its step starts. The step
#: controller keeps the wheel's heading through the swing (the heading the last roll steered
#: it to: along that roll's direction, within ~20 deg of the chassis yaw on a chassis plan),
#: which the rigid stance does not record, so every one of these is checked.
STEP_HEADINGS = tuple(math.radians(a) for a in (-20.0, -10.0, 0.0, 10.0, 20.0))
#: Fraction of a joint's velocity limit the robot's step paths use, and the minimum-jerk peak
#: speed factor (the step controller's timing law).
_SPEED_FRACTION = 0.6
_MIN_JERK_PEAK = 1.875


def _flip_wrist(q: np.ndarray) -> np.ndarray:
    """The other wrist solution ``(n, 6)``: the same fork with the wheel turned by pi.

    ``R' = Rx(a) Ry(b) Rz(c) Rx(pi)`` in the wrist's X-Y-Z angles (knee roll, ankle pitch,
    ankle roll).
    """
    a, b, c = q[:, 3], q[:, 4], q[:, 5]
    cb = np.cos(b)
    out = q.copy()
    out[:, 4] = np.arcsin(np.clip(-np.sin(b), -1.0, 1.0))
    out[:, 3] = np.arctan2(-np.sin(a) * cb, -np.cos(a) * cb)
    out[:, 5] = np.arctan2(-cb * np.sin(c), cb * np.cos(c))
    return out


def _wrist_near(
    robot: AthleteModel,
    leg: int,
    stance: Stance,
    pts: np.ndarray,
    heading: float | None,
) -> np.ndarray:
    """Leg IK ``(n, 6)`` of ``pts`` with the wrist the robot's step controller flies.

    The first point is where the foot is: its wrist solution is the one nearer the stance's
    own (the heading the wheel holds); every point then takes, of its two wrist solutions, the
    one nearer that start (within the limits), the +-pi wrist joints unwrapped next to it.
    """
    return _wrists_near(robot, leg, stance, pts, None if heading is None else [heading])[0]


def _wrists_near(
    robot: AthleteModel,
    leg: int,
    stance: Stance,
    pts: np.ndarray,
    headings: list[float] | None,
) -> np.ndarray:
    """:func:`_wrist_near` ``(H, n, 6)`` for each of ``headings`` (None: radial, H = 1).

    One IK call for every heading (the rows of one call per heading, bitwise).
    """
    n = len(pts)
    if headings is None:
        q, miss, ok = robot.leg_ik_batch(leg, stance.chassis, pts)
        h = 1
    else:
        h = len(headings)
        q, miss, ok = robot.leg_ik_batch(
            leg, stance.chassis, np.tile(pts, (h, 1)), heading=np.repeat(headings, n)
        )
    alt = _flip_wrist(q)
    lo, hi = robot.leg_limits(leg)
    alt_ok = np.all((alt >= lo - 1e-9) & (alt <= hi + 1e-9), axis=1) & (miss <= 0.0)
    q, alt = q.reshape(h, n, 6), alt.reshape(h, n, 6)
    alt_ok, ok = alt_ok.reshape(h, n), ok.reshape(h, n)
    out = q.copy()
    near = np.broadcast_to(stance.q[robot.q_indices(leg)], (h, 6))
    for rows in (slice(0, 1), slice(None)):
        # the robot's onboard IK's choice: the wrist the servos turn less to
        d1 = joint_travel(q[:, rows, 3:], near[:, None, 3:], lo[3:], hi[3:])
        d2 = joint_travel(alt[:, rows, 3:], near[:, None, 3:], lo[3:], hi[3:])
        pick = (alt_ok[:, rows] & ((d2 < d1) | ~ok[:, rows]))[..., None]
        out[:, rows] = np.where(pick, alt[:, rows], q[:, rows])
        for j in (3, 5):
            cand = near[:, None, j] + wrap_angle(out[:, rows, j] - near[:, None, j])
            out[:, rows, j] = np.where((cand >= lo[j]) & (cand <= hi[j]), cand, out[:, rows, j])
        near = out[:, 0].copy()
    return out


def _step_lines(
    stance: Stance, leg: int, target: np.ndarray, lift_height: float
) -> tuple[np.ndarray, np.ndarray | None]:
    """The lift line (12 samples) and the swing line (one every ~5 cm, None if no swing)."""
    p0 = np.asarray(stance.feet[leg], dtype=float)
    pt = np.asarray(target, dtype=float)
    apex = max(float(p0[2]), float(pt[2])) + lift_height
    a0, a1 = np.r_[p0[:2], apex], np.r_[pt[:2], apex]
    span = float(np.linalg.norm(a1[:2] - a0[:2]))
    swing = np.linspace(a0, a1, max(2, int(span / 0.05) + 2)) if span > 1e-3 else None
    return np.linspace(p0, a0, 12), swing


def _path_time(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    pts: np.ndarray,
    heading: float | None,
    t_min: float,
) -> float:
    """Minimum-jerk time [s] of the IK path through ``pts`` (the steepest sample pair)."""
    return _path_times(robot, stance, leg, pts, None if heading is None else [heading], t_min)[0]


def _path_times(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    pts: np.ndarray,
    headings: list[float] | None,
    t_min: float,
) -> list[float]:
    """:func:`_path_time` [s] for each of ``headings`` (None: radial), one IK call."""
    p0 = np.asarray(stance.feet[leg], dtype=float)[None]
    q = _wrists_near(robot, leg, stance, np.vstack([p0, pts]), headings)[:, 1:]
    return _times_of(robot, leg, q, t_min)


def _times_of(robot: AthleteModel, leg: int, q: np.ndarray, t_min: float) -> list[float]:
    """:func:`_path_times` [s] of the wrist paths ``q`` ``(H, n, 6)`` (one per heading)."""
    steep = np.abs(np.diff(q, axis=1)).max(axis=1) * (q.shape[1] - 1)
    vlim = _SPEED_FRACTION * robot.velocity_limit[robot.v_indices(leg)]
    return [max(t_min, float(v)) for v in np.max(_MIN_JERK_PEAK * steep / vlim, axis=1)]


def step_duration(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    lift_height: float = 0.3,
    heading: float | None = None,
) -> float:
    """Time [s] the robot's step of ``leg`` to ``target`` takes from ``stance``.

    The step's timing law: the foot goes straight up to ``apex = max(z_start, z_target) +
    lift_height``, across and down, each line a minimum-jerk motion along its IK path (12
    samples up and down, one every ~5 cm across) whose steepest sample-to-sample joint change
    sets its duration at ``_SPEED_FRACTION`` of the joint's velocity limit; the lift takes at
    least 1 s, the swing 0.5 s, the descent and touch-down about twice the lift, plus 2.5 s of
    loading and settling. The wheel keeps its world ``heading`` [rad] (None: radial, the
    stance's own wrist) all the way, so a swing that takes the hip yaw far round can make the
    wrist turn by ~pi between two samples (the other wrist solution becomes the nearer one to
    where it started): such a swing takes minutes.
    """
    up, swing = _step_lines(stance, leg, target, lift_height)
    t_lift = _path_time(robot, stance, leg, up, heading, 1.0)
    t_swing = 0.0 if swing is None else _path_time(robot, stance, leg, swing, heading, 0.5)
    return 3.0 * t_lift + t_swing + 2.5


#: step_duration_bound's answers per (robot, stance, leg, target, lift); cleared when full
_BOUNDS: dict[tuple[Any, ...], float] = {}


def step_duration_bound(
    robot: AthleteModel, stance: Stance, leg: int, target: np.ndarray, lift_height: float = 0.3
) -> float:
    """The longest :func:`step_duration` [s] over the headings the wheel may hold.

    The radial heading (the rigid stance's own wrist), the heading the stance's own joint
    angles give the wheel (:func:`wheel_heading`: what a measured stance's wheel holds, the
    robot's step controller keeps it) and each of ``STEP_HEADINGS`` about the chassis yaw.
    The vertical lift keeps the hip yaw (the wrist turns little whatever the heading): it is
    timed once, with the stance's own wrist. ``inf`` when, for a held heading, a wrist joint
    of the path (lift, swing, descent) jumps by more than pi between two samples
    (:func:`wrist_wraps`): the robot refuses such a step. Memoised.
    """
    t = np.asarray(target, dtype=float)
    key = (id(robot), stance_key(stance), int(leg), np.round(t, 6).tobytes(), float(lift_height))
    hit = _BOUNDS.get(key)
    if hit is not None:
        return hit
    up, swing = _step_lines(stance, leg, t, lift_height)
    yaw = stance.pose2.yaw
    headings = [wheel_heading(robot, stance, leg)] + [yaw + a for a in STEP_HEADINGS]
    # the held headings' IK of the whole path serves both the wrap test and the swing's
    # timing (:func:`_wrists_near` decides each row from the foot's own row alone, and the
    # path starts at the foot: its swing rows are those :func:`_path_times` computes); the
    # radial lift and swing share one IK call the same way
    q_h = _wrist_path(robot, stance, leg, t, up, swing, headings)
    if _wraps(q_h):
        out = math.inf
    else:
        p0 = np.asarray(stance.feet[leg], dtype=float)[None]
        n_up = len(up)
        lines = [p0, up] if swing is None else [p0, up, swing]
        q_r = _wrists_near(robot, leg, stance, np.vstack(lines), None)
        t_swing = 0.0
        if swing is not None:
            t_swing = _times_of(robot, leg, q_r[:, 1 + n_up :], 0.5)[0]
            for t_h in _times_of(robot, leg, q_h[:, n_up : n_up + len(swing)], 0.5):
                t_swing = max(t_swing, t_h)
        out = 3.0 * _times_of(robot, leg, q_r[:, 1 : 1 + n_up], 1.0)[0] + t_swing + 2.5
    if len(_BOUNDS) >= 20000:
        _BOUNDS.clear()
    _BOUNDS[key] = out
    return out


def wheel_heading(robot: AthleteModel, stance: Stance, leg: int) -> float:
    """World yaw [rad] of ``leg``'s wheel rolling direction at the stance's joint angles.

    The fork's z axis (the rolling direction) projected on the ground, as the robot measures
    the heading its step controller then holds (forward kinematics of the leg,
    :func:`~athlete_opt.fork_ik.fork_frame`).
    """
    _, fork = fork_frame(robot, leg, stance.chassis, stance.leg_q(leg))
    return math.atan2(float(fork[1, 2]), float(fork[0, 2]))


#: Largest joint change [rad] between two samples of a step's path the robot's step
#: controller accepts: more is a +-pi wrist joint that the path takes past its limit, which
#: the IK gives back at the other end of its range (a ~2 pi jump no servo follows).
MAX_WRIST_JUMP = math.pi


def wrist_wraps(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    lift_height: float,
    headings: list[float],
) -> bool:
    """Whether, for one of ``headings`` [rad] held, the step's joint path wraps a wrist joint.

    The step controller's path: from the foot straight up to ``max(z_start, z_target) +
    lift_height`` (12 samples), across (one every ~5 cm), straight down onto ``target`` (12
    samples), each sample's wrist the solution nearer the foot's start (within the limits,
    the +-pi joints unwrapped next to it: :func:`_wrists_near`); it wraps where two
    consecutive samples differ by more than ``MAX_WRIST_JUMP``. The robot refuses such a step
    (its wheel would spin round under the servo) for the heading its wheel holds.
    """
    up, swing = _step_lines(stance, leg, target, lift_height)
    return _wraps(_wrist_path(robot, stance, leg, target, up, swing, headings))


def _wrist_path(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    up: np.ndarray,
    swing: np.ndarray | None,
    headings: list[float],
) -> np.ndarray:
    """:func:`_wrists_near` ``(H, n, 6)`` of the step's path: lift, swing (if any), descent."""
    down = np.linspace(np.r_[np.asarray(target, dtype=float)[:2], up[-1, 2]], target, 12)
    lines = [up] if swing is None else [up, swing]
    pts = np.vstack([*lines, down])
    return _wrists_near(robot, leg, stance, pts, list(headings))


def _wraps(q: np.ndarray) -> bool:
    """Whether two consecutive samples of a wrist path differ by more than MAX_WRIST_JUMP."""
    return bool(np.any(np.abs(np.diff(q, axis=1)) > MAX_WRIST_JUMP))


def _kw_key(kw: dict[str, Any]) -> tuple[Any, ...]:
    out = []
    for k in sorted(kw):
        v = kw[k]
        if isinstance(v, (np.ndarray, list, tuple)):
            v = np.round(np.asarray(v, dtype=float), 9).tobytes()
        out.append((k, v))
    return tuple(out)
