"""Seeding a step: a collision-free joint path of the swing leg, found by OMPL.

The swing leg's path has three parts:

1. **lift-off**: the foot straight up from its contact point to the apex height, with the fork
   orientation held (a Cartesian line, solved by Newton steps on the 6x6 foot Jacobian);
2. **swing**: the straight joint-space segment between the apexes if OMPL's motion validator
   accepts it, else an OMPL path (``RRTConnect`` by default) in the leg's 6-D joint space from
   the lift-off apex to the touch-down apex, with the joint limits as bounds and as validity the
   leg's collision pairs (:class:`~athlete_opt.trajectory.collision.CollisionChecker`) and a
   singularity guard, ``w(q) >= min_manipulability``, simplified (``simplifyMax``);
3. **touch-down**: straight down from the touch-down apex onto the target (the closed-form IK
   of the target, upright wheel, then a Cartesian line up from it).

The apex is ``max(z_start, z_target) + lift_height`` (the :class:`~athlete_opt.commands.Step`
convention); if a vertical line cannot reach it (out of reach or joint limits), the apex of that
end drops to ``z + lift_height``.

The manipulability is that of the positioning joints (hip yaw, hip pitch, knee pitch) for the
ankle point, ``w = |det J_ankle|`` [m^3]; for this leg ``w = l_thigh l_shin |sin q_knee| r``,
``r`` the ankle's distance from the hip-yaw axis. It vanishes with the knee straight (the
workspace boundary) and with the ankle over the yaw axis.

OMPL (2.0, nanobind) is quiet (``LOG_WARN``, restored afterwards), reproducible (``seed`` goes to
``ompl.util.RNG.setSeed(seed + 1)`` before the planner is created, since 0 is rejected), and
all its objects live inside :func:`plan_seed`, so none outlives the call (no nanobind leak
reports at exit).

Deterministic by default: the search budget counts validity checks (``budget``, a
``PlannerTerminationCondition`` on the checker's call count), so the same step gives the same
path under any machine load. A wall-clock limit (``time_limit``) is added only when asked.
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dgesv as _dgesv

from athlete_opt.errors import InvalidInput, UnknownName, Unreachable
from athlete_opt.status import Status
from athlete_opt.trajectory.kinematics import scratch_data

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.trajectory.collision import CollisionChecker

__all__ = [
    "DEFAULT_BUDGET",
    "PLANNERS",
    "SeedPath",
    "cartesian_line",
    "check_budget",
    "end_lines",
    "leg_ids",
    "line_collision",
    "manipulability",
    "plan_seed",
    "solve_foot_pose",
    "vertical_line",
]

#: OMPL geometric planners selectable by name.
PLANNERS = (
    "BITstar",
    "BKPIECE1",
    "FMT",
    "InformedRRTstar",
    "KPIECE1",
    "LBKPIECE1",
    "PRM",
    "PRMstar",
    "RRT",
    "RRTConnect",
    "RRTstar",
)

LIFT, SWING, TOUCH = 0, 1, 2

#: Default OMPL search budget of a swing [state validity checks] (about 0.5 s of search).
DEFAULT_BUDGET = 30_000


def check_budget(budget: object, time_limit: object) -> None:
    """Validate an OMPL budget (an int >= 1) and an optional time limit (> 0 s or None).

    Raises:
        InvalidInput: either is malformed.
    """
    if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1:
        raise InvalidInput(f"the OMPL budget must be an integer >= 1 (checks), got {budget!r}")
    if time_limit is not None and not (
        isinstance(time_limit, (int, float)) and np.isfinite(time_limit) and time_limit > 0
    ):
        raise InvalidInput(f"the OMPL time limit must be None or > 0 s, got {time_limit!r}")


def manipulability(robot: AthleteModel, q: np.ndarray, leg: int) -> float:
    """Positioning manipulability ``|det J|`` [m^3] of ``leg`` at full configuration ``q``.

    ``J`` is the ``3x3`` Jacobian of the ankle point (the origin of the ankle-pitch joint) with
    respect to hip yaw, hip pitch and knee pitch (see the module docstring).
    """
    i = robot.leg_index(leg)
    jid = robot.joint_id(f"leg{i}_ankle_pitch")
    data = scratch_data(robot, "seed.manipulability")
    jac = pin.computeJointJacobian(robot.model, data, np.asarray(q, float), jid)
    return float(abs(np.linalg.det(jac[:3, robot.v_indices(i)[:3]])))


def cartesian_line(
    robot: AthleteModel,
    q_full: np.ndarray,
    leg: int,
    displacement: np.ndarray,
    n: int = 10,
    tol: float = 1e-9,
) -> np.ndarray:
    """Joint path ``(n + 1, 6)`` moving ``leg``'s foot along a straight line, fork orientation held.

    Starts at the leg's joints in ``q_full`` (the rest of ``q_full`` is fixed) and ends with the
    foot displaced by ``displacement`` ``(3,)`` [m] (world frame), through ``n`` equal steps;
    each waypoint is solved by Newton iterations on the 6x6 foot Jacobian (``LOCAL`` frame,
    damped near singularities) to ``tol`` [m, rad].

    Memoised per robot on the exact bytes of what the line depends on (the joints of the foot
    frame's kinematic chain in ``q_full``, ``displacement``, ``n``, ``tol``): the move planner
    asks for the same lift-off line many times while backtracking. A repeat returns a copy of
    the first answer (or raises the same :class:`Unreachable` again), bit for bit what
    :func:`_cartesian_line` computes.

    Raises:
        Unreachable: a waypoint is out of reach or outside the joint limits.
    """
    i = robot.leg_index(leg)
    q = np.array(q_full, dtype=float)
    d = np.asarray(displacement, dtype=float)
    memo = _LINES.get(robot)
    if memo is None:
        memo = _LINES[robot] = {}
    key = (i, q[_chain_q(robot, i)].tobytes(), d.tobytes(), d.shape, n, tol)
    hit = memo.get(key)
    if hit is None:
        try:
            hit = _cartesian_line(robot, q, i, d, n, tol)
        except Unreachable as exc:
            hit = exc
        if len(memo) >= _LINES_MAX:
            memo.clear()
        memo[key] = hit
    if isinstance(hit, Unreachable):
        raise Unreachable(str(hit), miss=hit.miss)
    return hit.copy()


#: Memo of :func:`cartesian_line`, per robot (weak: it goes with the robot).
_LINES: weakref.WeakKeyDictionary[Any, dict[tuple, Any]] = weakref.WeakKeyDictionary()
_LINES_MAX = 4096


def _chain_q(robot: AthleteModel, leg: int) -> np.ndarray:
    """Indices into ``q`` of every joint on the chain from the world to ``leg``'s foot frame.

    The foot frame's placement and Jacobian (all :func:`solve_foot_pose` reads) depend on
    these entries of ``q`` only: forward kinematics composes a joint's placement from its
    ancestors'.
    """
    hit = _CHAINS.get((id(robot), leg))
    if hit is not None and hit[0] is robot:
        return hit[1]
    model = robot.model
    j = model.frames[leg_ids(robot, leg)[2]].parentJoint
    idx: list[int] = []
    while j > 0:
        idx[:0] = range(model.idx_qs[j], model.idx_qs[j] + model.nqs[j])
        j = model.parents[j]
    out = np.array(sorted(idx), dtype=int)
    _CHAINS[(id(robot), leg)] = (robot, out)
    return out


_CHAINS: dict[tuple[int, int], tuple[object, np.ndarray]] = {}


def _cartesian_line(
    robot: AthleteModel, q: np.ndarray, i: int, d: np.ndarray, n: int, tol: float
) -> np.ndarray:
    """:func:`cartesian_line` computed (``q`` a float copy of ``q_full``, changed in place)."""
    model = robot.model
    data = scratch_data(robot, "seed.cartesian_line")
    iq, _, fid = leg_ids(robot, i)
    lo, hi = robot.leg_limits(i)
    pin.framesForwardKinematics(model, data, q)
    start = pin.SE3(data.oMf[fid])
    path = [q[iq].copy()]
    for k in range(1, n + 1):
        goal = pin.SE3(start.rotation, start.translation + d * (k / n))
        err = solve_foot_pose(robot, q, i, goal, data=data, tol=tol)
        if err > tol:
            raise Unreachable(
                f"leg {i}: the straight foot line to {np.round(goal.translation, 3).tolist()} m "
                f"does not converge (residual {err:.2e}); it leaves the workspace",
                miss=float(err),
            )
        if np.any(q[iq] < lo - 1e-9) or np.any(q[iq] > hi + 1e-9):
            j = int(np.argmax(np.maximum(lo - q[iq], q[iq] - hi)))
            raise Unreachable(
                f"leg {i}: the straight foot line to {np.round(goal.translation, 3).tolist()} m "
                f"needs {robot.joint_names(i)[j]} = {q[iq][j]:.3f} rad, outside "
                f"[{lo[j]:.3f}, {hi[j]:.3f}] rad"
            )
        path.append(q[iq].copy())
    return np.array(path)


_IDS: dict[tuple[int, int], tuple[object, tuple[np.ndarray, np.ndarray, int]]] = {}


def leg_ids(robot: AthleteModel, leg: int) -> tuple[Any, Any, int]:
    """``(q indices, v indices, foot frame id)`` of ``leg`` (cached: the look-ups are slow).

    The indices are slices when contiguous (they are on the product's model: views, no copies).
    """
    hit = _IDS.get((id(robot), leg))
    if hit is not None and hit[0] is robot:
        return hit[1]
    ids = (
        _as_slice(robot.q_indices(leg)),
        _as_slice(robot.v_indices(leg)),
        robot.frame_id(f"leg{leg}_foot"),
    )
    _IDS[(id(robot), leg)] = (robot, ids)
    return ids


def _as_slice(idx: np.ndarray) -> Any:
    """``slice(a, b)`` if ``idx`` is ``a, a + 1, ..., b - 1``, else ``idx`` itself."""
    idx = np.asarray(idx, int)
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


def solve_foot_pose(
    robot: AthleteModel,
    q: np.ndarray,
    leg: int,
    goal: pin.SE3,
    data: pin.Data | None = None,
    tol: float = 1e-9,
    max_iter: int = 30,
) -> float:
    """Move ``leg``'s joints in ``q`` (in place) until its foot frame is at ``goal``.

    Newton iterations towards the world placement ``goal``; the rest of ``q`` is fixed.

    Uses the 6x6 ``LOCAL`` foot Jacobian (lightly damped; the step solved by LAPACK's
    ``dgesv`` directly, a fifth of ``numpy.linalg.solve``'s overhead on a 6x6 system, the same
    joints to about 1e-15 rad). Returns
    the final error norm ``|log6(oMf^-1 goal)|`` [m, rad]; the caller decides whether it is
    small enough.
    """
    i = robot.leg_index(leg)
    model = robot.model
    data = model.createData() if data is None else data
    iq, iv, fid = leg_ids(robot, i)
    norm = math.inf
    for _ in range(max_iter):
        pin.framesForwardKinematics(model, data, q)
        err = pin.log6(data.oMf[fid].actInv(goal)).vector
        norm = math.sqrt(float(err @ err))
        if norm < tol:
            break
        jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)[:, iv]
        jt = jac.T
        _, _, step, info = _dgesv(jt @ jac + _DAMPING, jt @ err)
        if info != 0:  # singular even with the damping: no step; the caller sees the residual
            break
        q[iq] += step
    return norm


#: Damping of the Newton steps of :func:`solve_foot_pose` (a tiny Levenberg-Marquardt term).
_DAMPING = 1e-10 * np.eye(6)


@dataclass
class SeedPath:
    """A seed joint path of the swing leg (the output of :func:`plan_seed`).

    Attributes:
        status: ``OK``, ``UNREACHABLE`` (an end or a vertical line out of reach), ``COLLISION``
            (a vertical line or an apex collides), ``ITERATION_LIMIT`` (OMPL found no exact path
            within its budget of checks), ``TIMEOUT`` (nor within ``time_limit``, if given),
            ``NO_PATH`` (the planner gave up before either).
        q: ``(M, 6)`` joint waypoints [rad], lift-off, swing and touch-down in order.
        segment: ``(M,)`` int, 0 on the lift-off line, 1 on the swing, 2 on the touch-down.
        foot: ``(M, 3)`` foot positions [m] at the waypoints.
        apex: ``(2, 3)`` lift-off and touch-down apex foot positions [m].
        planner: the OMPL planner's name.
        plan_time: OMPL solve time [s].
        simplify_time: OMPL simplification time [s].
        solve_time: total time of :func:`plan_seed` [s].
        n_swing_states: states of the simplified OMPL path.
        direct: the straight joint-space segment between the apexes was collision-free, so no
            search was needed (it is tried first).
        message: what happened.
    """

    status: Status
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    segment: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    foot: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    apex: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    planner: str = "RRTConnect"
    plan_time: float = 0.0
    simplify_time: float = 0.0
    solve_time: float = 0.0
    n_swing_states: int = 0
    direct: bool = False
    message: str = ""

    @property
    def success(self) -> bool:
        """True if :attr:`status` is OK."""
        return self.status.success


def _ompl():
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError as exc:  # pragma: no cover - ompl is a dependency
        raise ImportError(f"athlete_opt.trajectory needs OMPL (pip install ompl): {exc}") from exc
    return ob, og, ou


def _vertical(
    robot: AthleteModel, q_full: np.ndarray, leg: int, height: float, n: int
) -> np.ndarray:
    return cartesian_line(robot, q_full, leg, np.array([0.0, 0.0, height]), n=n)


def _refine(qs: np.ndarray, feet: np.ndarray, step: float) -> np.ndarray:
    """Joint-space linear refinement of a path so that the foot moves at most ~``step`` [m]."""
    out = [qs[0]]
    for k in range(1, len(qs)):
        m = max(1, int(np.ceil(np.linalg.norm(feet[k] - feet[k - 1]) / step)))
        for j in range(1, m + 1):
            out.append(qs[k - 1] + (qs[k] - qs[k - 1]) * (j / m))
    return np.array(out)


def foot_path(robot: AthleteModel, q_full: np.ndarray, leg: int, qs: np.ndarray) -> np.ndarray:
    """Foot positions ``(len(qs), 3)`` [m] of ``leg`` at joint rows ``qs`` (the rest ``q_full``).

    The same kinematics as ``robot.foot_position``, on this site's own data, without its
    per-call input check (every row here comes from this module).
    """
    q = np.array(q_full, dtype=float)
    iq, _, fid = leg_ids(robot, leg)
    model, data = robot.model, scratch_data(robot, "seed.foot_path")
    out = np.empty((len(qs), 3))
    for k, ql in enumerate(qs):
        q[iq] = ql
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


def vertical_line(
    robot: AthleteModel, q_full: np.ndarray, leg: int, heights: Sequence[float], n: int = 8
) -> tuple[np.ndarray | None, str]:
    """The leg's joint path moving its foot straight up by the first reachable of ``heights``.

    Returns ``(path (n, 6), "")``, or ``(None, why)`` when no height is reachable.
    """
    why = ""
    for h in heights:
        try:
            return _vertical(robot, q_full, leg, float(h), n), ""
        except Unreachable as exc:
            why = str(exc)
    return None, why


def line_collision(
    robot: AthleteModel,
    q_full: np.ndarray,
    leg: int,
    line: np.ndarray,
    z_contact: float,
    checker: CollisionChecker,
    touch_zone: float,
    step: float,
) -> str:
    """Where the leg's joint path ``line`` collides ('' if nowhere), checked every ~``step`` m.

    The wheel is checked against the terrain only where the foot is more than ``touch_zone``
    above ``z_contact`` (it touches the ground there by design).
    """
    iq = robot.q_indices(leg)
    fine = _refine(line, foot_path(robot, q_full, leg, line), step)
    feet = foot_path(robot, q_full, leg, fine)
    qf = np.array(q_full, dtype=float)
    for ql, f in zip(fine, feet, strict=True):
        qf[iq] = ql
        wheel = bool(f[2] - z_contact > touch_zone)
        if not checker.is_valid(qf, leg=leg, wheel=wheel):
            bad = checker.collisions(qf, leg=leg, wheel=wheel)
            names = ", ".join(f"{p.first}-{p.second}" for p in bad[:3])
            return f"at foot {np.round(f, 3).tolist()} m ({names})"
    return ""


def end_lines(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    q_goal: np.ndarray,
    p_s: np.ndarray,
    p_t: np.ndarray,
    lift_height: float,
    checker: CollisionChecker,
    touch_zone: float,
    step: float,
    n: int = 8,
) -> tuple[np.ndarray | None, np.ndarray | None, Status, str]:
    """The swing's vertical lift-off and touch-down lines, within reach and collision free.

    The lift-off rises from ``p_s`` (the stance's configuration), the touch-down descends onto
    ``p_t`` (``q_goal``: the stance with the leg at the target), each to ``apex = max(z_s, z_t)
    + lift_height`` or, out of reach, by ``lift_height``; a foot already in the air that cannot
    rise further swings from where it is (a zero-height lift-off). Collisions are checked every
    ~``step`` m (the wheel only ``touch_zone`` above the contact). Returns ``(up, down, OK, "")``
    (``down`` ending on the target) or ``(None, None, status, why)``.
    """
    q0 = np.array(stance.q, dtype=float)
    apex = max(float(p_s[2]), float(p_t[2])) + lift_height
    airborne = (0.0,) if not stance.contacts[leg] else ()
    lines = []
    for q_end, p_end, name in ((q0, p_s, "lift-off"), (q_goal, p_t, "touch-down")):
        heights = (apex - p_end[2], lift_height) + (airborne if name == "lift-off" else ())
        line, why = vertical_line(robot, q_end, leg, heights, n)
        if line is None:
            return (
                None,
                None,
                Status.UNREACHABLE,
                (f"leg {leg}: the vertical {name} line is out of reach: {why}"),
            )
        lines.append(line)
    up, down = lines[0], lines[1][::-1]
    for line, p_end, name in ((up, p_s, "lift-off"), (down, p_t, "touch-down")):
        where = line_collision(robot, q0, leg, line, p_end[2], checker, touch_zone, step)
        if where:
            return (
                None,
                None,
                Status.COLLISION,
                (f"leg {leg}: the vertical {name} line collides {where}"),
            )
    return up, down, Status.OK, ""


def plan_seed(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    checker: CollisionChecker,
    lift_height: float = 0.3,
    planner: str = "RRTConnect",
    seed: int = 0,
    time_limit: float | None = None,
    min_manipulability: float = 0.05,
    touch_zone: float = 0.06,
    resolution: float = 0.002,
    line_points: int = 8,
    q_target: np.ndarray | None = None,
    budget: int = DEFAULT_BUDGET,
) -> SeedPath:
    """Plan a seed path for stepping ``leg`` from its stance foot to ``target``.

    Args:
        robot: the robot.
        stance: the stance the step starts from (the chassis and the other legs stay fixed).
        leg: the swing leg.
        target: ``(3,)`` foot target [m], world frame.
        checker: collision checker of the terrain.
        lift_height: apex clearance above the higher of start and target [m].
        planner: OMPL planner name, one of :data:`PLANNERS`.
        seed: random seed (reproducible paths).
        time_limit: optional OMPL wall-clock limit [s] on top of ``budget`` (None: none; a
            clock makes the outcome depend on the machine's load).
        min_manipulability: singularity guard ``w >= min_manipulability`` [m^3].
        touch_zone: height [m] above the contact points within which the wheel is not checked
            against the terrain (it touches it there by design).
        resolution: OMPL validity-checking resolution (fraction of the space's extent).
        line_points: waypoints per vertical line.
        q_target: the leg's joints at the target (default: closed-form IK, upright wheel).
        budget: OMPL search budget, in state validity checks (about 20 us each).

    Returns:
        A :class:`SeedPath` (check its ``status``).

    Raises:
        UnknownName: unknown planner name (the message lists the valid ones) or leg.
        InvalidInput: a bad target, budget or time limit.
    """
    t_start = time.perf_counter()
    i = robot.leg_index(leg)
    if planner not in PLANNERS:
        raise UnknownName("planner", planner, PLANNERS)
    p_t = np.asarray(target, dtype=float)
    if p_t.shape != (3,) or not np.all(np.isfinite(p_t)):
        raise InvalidInput(f"target must be 3 finite numbers [m], got {target!r}")
    check_budget(budget, time_limit)
    q0 = np.array(stance.q, dtype=float)
    iq = robot.q_indices(i)
    p_s = robot.foot_position(q0, i)
    out = SeedPath(status=Status.OK, planner=planner)

    def fail(status: Status, msg: str) -> SeedPath:
        out.status, out.message = status, msg
        out.solve_time = time.perf_counter() - t_start
        return out

    if q_target is None:
        try:
            q_t = robot.leg_ik(i, stance.chassis, p_t)
        except Unreachable as exc:
            return fail(Status.UNREACHABLE, str(exc))
    else:
        q_t = np.asarray(q_target, dtype=float)
    q_goal_full = q0.copy()
    q_goal_full[iq] = q_t
    up, down, status, msg = end_lines(
        robot, stance, i, q_goal_full, p_s, p_t, lift_height, checker, touch_zone, 0.01, line_points
    )
    if status is not Status.OK:
        return fail(status, msg)
    valid = checker.leg_validity(i, q0, wheel=True, min_manipulability=min_manipulability)
    for qa, name in ((up[-1], "lift-off"), (down[0], "touch-down")):
        if not valid(qa):
            qf = q0.copy()
            qf[iq] = qa
            w = manipulability(robot, qf, i)
            if w < min_manipulability:
                return fail(
                    Status.UNREACHABLE,
                    f"leg {i}: the {name} apex is near a singularity (manipulability "
                    f"{w:.3f} < {min_manipulability} m^3)",
                )
            bad = checker.collisions(qf, leg=i)
            names = ", ".join(f"{p.first}-{p.second}" for p in bad[:3])
            return fail(Status.COLLISION, f"leg {i}: the {name} apex collides ({names})")
    swing, n_states, t_plan, t_simp, status, msg = _ompl_swing(
        robot, i, up[-1], down[0], valid, planner, seed, time_limit, resolution, budget
    )
    out.plan_time, out.simplify_time, out.n_swing_states = t_plan, t_simp, n_states
    if status is not Status.OK:
        return fail(status, msg)
    q = np.concatenate([up, swing[1:-1], down])
    seg = np.concatenate(
        [np.full(len(up), LIFT), np.full(len(swing) - 2, SWING), np.full(len(down), TOUCH)]
    )
    out.q, out.segment = q, seg
    out.foot = foot_path(robot, q0, i, q)
    out.apex = np.array([out.foot[len(up) - 1], out.foot[len(up) + len(swing) - 2]])
    out.direct = msg == "direct"
    if out.direct:
        out.message = (
            f"seed: the straight joint-space swing is free (checked in {t_plan * 1e3:.1f} ms)"
        )
    else:
        out.message = (
            f"seed: {planner} in {t_plan * 1e3:.1f} ms, {n_states} states after simplification"
        )
    out.solve_time = time.perf_counter() - t_start
    return out


def _ompl_swing(
    robot: AthleteModel,
    leg: int,
    qa: np.ndarray,
    qb: np.ndarray,
    valid,
    planner: str,
    seed: int,
    time_limit: float | None,
    resolution: float,
    budget: int,
) -> tuple[np.ndarray, int, float, float, Status, str]:
    """OMPL joint-space path from ``qa`` to ``qb``; all OMPL objects stay local.

    The search stops after ``budget`` validity checks (or ``time_limit`` seconds, if given).
    """
    ob, og, ou = _ompl()
    previous = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # re-seeding logs an error line once RNGs exist
    ou.RNG.setSeed(int(seed) % 2_147_483_646 + 1)
    ou.setLogLevel(ou.LOG_WARN)
    try:
        lo, hi = robot.leg_limits(leg)
        space = ob.RealVectorStateSpace(6)
        bounds = ob.RealVectorBounds(6)
        for j in range(6):
            bounds.setLow(j, float(lo[j]))
            bounds.setHigh(j, float(hi[j]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        calls = [0]

        def counted(s) -> bool:
            calls[0] += 1
            return valid((s[0], s[1], s[2], s[3], s[4], s[5]))

        si.setStateValidityChecker(counted)
        si.setStateValidityCheckingResolution(resolution)
        si.setup()
        start, goal = si.allocState(), si.allocState()
        for j in range(6):
            start[j] = float(qa[j])
            goal[j] = float(qb[j])
        t0 = time.perf_counter()
        if si.checkMotion(start, goal):  # the straight joint-space swing is free: no search
            t_plan = time.perf_counter() - t0
            states = np.array([qa, qb], dtype=float)
            t_simp = 0.0
            del start, goal, si, space, bounds
            return _densify(states), 2, t_plan, t_simp, Status.OK, "direct"
        ss = og.SimpleSetup(si)
        ss.setStartAndGoalStates(start, goal)
        ss.setPlanner(getattr(og, planner)(si))
        limit = calls[0] + int(budget)
        ptc = ob.PlannerTerminationCondition(lambda: calls[0] >= limit)
        if time_limit is not None:
            ptc = ob.plannerOrTerminationCondition(
                ptc, ob.timedPlannerTerminationCondition(float(time_limit))
            )
        st = ss.solve(ptc)
        t_plan = time.perf_counter() - t0
        if not ss.haveExactSolutionPath():
            if calls[0] >= limit:
                status, why = Status.ITERATION_LIMIT, f"within its budget of {budget} checks"
            elif time_limit is not None and t_plan >= 0.95 * time_limit:
                status, why = Status.TIMEOUT, f"in {time_limit:g} s"
            else:
                status, why = Status.NO_PATH, f"({calls[0]} checks)"
            del ptc
            return (
                np.zeros((0, 6)),
                0,
                t_plan,
                0.0,
                status,
                f"leg {leg}: {planner} found no collision-free swing {why} (OMPL status: "
                f"{st}); raise planner_budget or move the target",
            )
        path = ss.getSolutionPath()
        t0 = time.perf_counter()
        og.PathSimplifier(si).simplifyMax(path)
        t_simp = time.perf_counter() - t0
        states = np.array([s[0:6] for s in path.getStates()])
        n_states = len(states)
        del path, ss, ptc, start, goal, si, space, bounds
    finally:
        ou.setLogLevel(previous)
    return _densify(states), n_states, t_plan, t_simp, Status.OK, ""


def _densify(states: np.ndarray, step: float = 0.05) -> np.ndarray:
    """Linear joint-space interpolation with at most ``step`` [rad] per joint between states."""
    dense = [states[0]]
    for a, b in zip(states[:-1], states[1:], strict=True):
        m = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        for k in range(1, m + 1):
            dense.append(a + (b - a) * (k / m))
    return np.array(dense)
