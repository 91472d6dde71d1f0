"""``plan_step``: a verified, collision-free, torque-feasible joint trajectory for one step.

Pipeline (each stage timed in the result):

1. **checks** of the target: on the map (else :class:`~athlete_opt.errors.OffMap`), on known
   ground, not below the surface by more than ``target_tolerance`` (inside a rock:
   ``INFEASIBLE``), within the leg's reach (``UNREACHABLE``), the wheel and the leg free of the
   terrain just above it (``COLLISION``); and, when ``athlete_opt.stability`` is available,
   that the five other legs can hold the robot with this leg lifted (``UNSTABLE`` /
   ``TORQUE_LIMIT`` with a hint to shift the chassis first);
2. **seed** (:func:`~athlete_opt.trajectory.seed.plan_seed`): vertical lift-off line, OMPL
   swing, vertical touch-down line;
3. **smooth** (:mod:`~athlete_opt.trajectory.smooth`): the CasADi trajectory optimization;
4. **verify** densely (``samples_per_interval`` samples of the exact piecewise-quadratic motion
   per interval, both ends included; a knot, the end of one interval and the start of the
   next, is checked once for collisions and twice for torques): collisions on the independent
   coal check
   (:func:`~athlete_opt.trajectory.collision.verify_configurations`: the swing leg against the
   terrain, the chassis, its neighbours and itself; its wheel except within ``touch_zone``
   above the lift-off and touch-down points), joint position and velocity limits, the swing
   leg's torques by Pinocchio's RNEA (the chassis and the other legs at rest) within the effort
   limits, the foot within 5 mm of the target, and the five-leg stance along the swing. The
   clearance to the terrain is exact below :data:`CLEARANCE_EXACT_BELOW` (0.1 m); a sample
   whose links are provably farther (the highest terrain under their footprint) skips the mesh
   distance query and records that bound.

A failed verification re-seeds (``seed + attempt``, the clearance margin raised by 3 cm per
attempt) up to ``max_retries`` times; a torque excess re-solves with the torque constraint on
every interval first. Solver failures never raise: they come back as a status and a message
(``StepTrajectory.log`` keeps why each attempt was rejected).

The torque of the swing leg is its own dynamics only (the chassis rests on the other five
legs); whether those five can carry the robot (friction, torques) is the contact-force QP of
``athlete_opt.stability.contact_forces``, solved before the swing and at five samples along
it (``check_stance=False`` skips it, noted in the message).

The collision checker of each terrain, the CasADi functions of each leg and the generated
smoothing NLP of each leg shape are cached (:func:`get_checker`, :func:`get_kinematics`,
:func:`~athlete_opt.trajectory.solver.get_step_solver`): the first step of a process pays about
0.5 s more of CPU (0.05 s more on a new terrain), and the first on a machine the one-time
compilation of the NLP's derivative blocks (:mod:`~athlete_opt.trajectory.compiled`).

Deterministic: the OMPL search is bounded by a count of validity checks (``planner_budget``),
not by a clock (``planner_time`` adds one only when given), and ipopt starts from the seed of
the same step, never from an earlier plan, so the same step gives the same arrays under any
load.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from athlete_opt._checks import check_stance as valid_stance
from athlete_opt.errors import InvalidInput, OffMap, UnknownName, Unreachable
from athlete_opt.stability import contact_forces
from athlete_opt.status import Status
from athlete_opt.trajectory.collision import CollisionChecker, verify_configurations
from athlete_opt.trajectory.kinematics import LegKinematics, leg_kinematics, scratch_data
from athlete_opt.trajectory.result import StepTrajectory
from athlete_opt.trajectory.seed import (
    DEFAULT_BUDGET,
    PLANNERS,
    SeedPath,
    check_budget,
    end_lines,
    foot_path,
    leg_ids,
    plan_seed,
)
from athlete_opt.trajectory.smooth import SOLVERS, check_smooth_options, smooth_step

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = [
    "check_step_target",
    "get_checker",
    "get_kinematics",
    "plan_step",
    "stance_torque_check",
]

#: QP backend of the stance check (:func:`stance_torque_check`): the dual active-set daqp,
#: about twice as fast here as proxqp on this small QP, the same answer (the QP is strictly
#: convex; the two agree to 1e-8).
STANCE_QP_SOLVER = "daqp"
#: The dense check's clearance is exact below this [m]; farther samples get this value (a
#: lower bound, see :func:`~athlete_opt.trajectory.collision.verify_configurations`).
CLEARANCE_EXACT_BELOW = 0.1

_CHECKERS: dict[tuple[int, int], tuple[Any, Any, CollisionChecker]] = {}
_CACHE_SIZE = 4


def get_checker(robot: AthleteModel, terrain: Terrain) -> CollisionChecker:
    """A :class:`CollisionChecker` of ``robot`` on ``terrain``, cached (the last 4 pairs).

    Terrains and robot models are immutable, so a checker can be reused by every plan on the
    same terrain (building one costs about 30 ms for a 20 m x 20 m map at 5 cm).
    """
    key = (id(robot), id(terrain))
    hit = _CHECKERS.get(key)
    if hit is not None and hit[0] is robot and hit[1] is terrain:
        return hit[2]
    checker = CollisionChecker(robot, terrain)
    if len(_CHECKERS) >= _CACHE_SIZE:
        _CHECKERS.pop(next(iter(_CHECKERS)))
    _CHECKERS[key] = (robot, terrain, checker)
    return checker


def get_kinematics(robot: AthleteModel, leg: int) -> LegKinematics:
    """The cached :class:`~athlete_opt.trajectory.kinematics.LegKinematics` of ``leg``.

    Its CasADi functions and their derivatives are reused by every step of that leg.
    """
    return leg_kinematics(robot, leg)


def stance_torque_check(
    robot: AthleteModel,
    stance: Stance,
    required: bool | None = None,
    terrain: Terrain | None = None,
) -> tuple[Status | None, float, str]:
    """Whether the legs in contact of ``stance`` can hold the robot within their torque limits.

    Calls ``athlete_opt.stability.contact_forces(robot, stance, q=stance.q)`` (the contact-force
    QP with friction and torque limits, solved by :data:`STANCE_QP_SOLVER`). A stance the QP
    refuses (``InvalidInput``: a foot in contact off the terrain surface) is ``INFEASIBLE``;
    any other exception propagates.

    Args:
        robot: the robot.
        stance: the stance (its ``contacts`` say which feet bear load).
        required: True or None: check; False: skip (the note says so).
        terrain: gives the friction coefficients under the feet (default: the QP's default).

    Returns:
        ``(status, max torque ratio, note)``: status None if the check was disabled, else the
        QP's status (``OK``, ``UNSTABLE``, ``TORQUE_LIMIT``, ``INFEASIBLE``, ...).

    Raises:
        InvalidInput: ``robot`` or ``stance`` is not an ``AthleteModel`` / a ``Stance`` of it.
    """
    if required is False:
        return None, math.nan, "stance torque check disabled"
    valid_stance(robot, stance)  # a wrong argument raises here, not as a failed check
    try:
        res = contact_forces(robot, stance, terrain=terrain, q=stance.q, solver=STANCE_QP_SOLVER)
    except InvalidInput as exc:  # e.g. a foot in contact off the terrain surface
        return Status.INFEASIBLE, math.nan, f"contact-force QP refused the stance: {exc}"
    return res.status, float(res.max_utilization), res.message


def _check_target(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    terrain: Terrain,
    checker: CollisionChecker,
    tolerance: float,
    touch_zone: float,
) -> tuple[Status, str, np.ndarray | None]:
    z = terrain.height_at(target[:2])  # raises OffMap
    if not math.isfinite(z):
        return Status.INFEASIBLE, f"leg {leg}: target {_fmt(target)} m is on unknown terrain", None
    if target[2] < z - tolerance:
        return (
            Status.INFEASIBLE,
            f"leg {leg}: target {_fmt(target)} m is {z - target[2]:.3f} m below the terrain "
            f"surface (z = {z:.3f} m): inside the ground or a rock; put it on the surface",
            None,
        )
    try:
        q_t = robot.leg_ik(leg, stance.chassis, target)
    except Unreachable as exc:
        return Status.UNREACHABLE, str(exc), None
    q = np.array(stance.q, dtype=float)
    iq = robot.q_indices(leg)
    q[iq] = q_t
    bad = checker.collisions(q, leg=leg, wheel=False)
    if bad:
        names = ", ".join(f"{p.first}-{p.second}" for p in bad[:3])
        return Status.COLLISION, f"leg {leg}: the leg collides at the target ({names})", None
    try:
        q_up = robot.leg_ik(leg, stance.chassis, target + np.array([0.0, 0.0, touch_zone]))
    except Unreachable as exc:
        return Status.UNREACHABLE, f"leg {leg}: cannot approach the target from above: {exc}", None
    q[iq] = q_up
    if not checker.is_valid(q, leg=leg, wheel=True):
        return (
            Status.COLLISION,
            f"leg {leg}: the wheel intersects the terrain {touch_zone:.2f} m above the target "
            f"{_fmt(target)} m (a rock or a slope steeper than the wheel can sit on)",
            None,
        )
    return Status.OK, "", q_t


def check_step_target(
    robot: AthleteModel,
    stance: Stance,
    leg: int | str,
    target: np.ndarray,
    terrain: Terrain,
    checker: CollisionChecker | None = None,
    *,
    lift_height: float = 0.3,
    touch_zone: float = 0.06,
    target_tolerance: float = 0.02,
    line_step: float = 0.03,
) -> tuple[Status, str]:
    """Can :func:`plan_step` put ``leg`` down on ``target``? The checks that need no search.

    The foot on the terrain (not below it by more than ``target_tolerance``), the leg's IK at
    the target, the leg free of itself and of the robot there, the wheel clear of the terrain
    ``touch_zone`` above it, and the vertical lift-off (from the stance foot) and touch-down
    lines of the swing within reach and collision free (sampled every ``line_step`` m;
    :func:`plan_step` samples every 1 cm). The move
    planner calls this on every foothold candidate so that it never proposes a step the
    C-space planner must refuse.

    Returns:
        ``(Status.OK, "")`` or the failing status (``INFEASIBLE``, ``UNREACHABLE``,
        ``COLLISION``) with the reason.
    """
    i = robot.leg_index(leg)
    p_t = np.asarray(target, dtype=float).reshape(3)
    checker = checker if checker is not None else get_checker(robot, terrain)
    status, msg, q_t = _check_target(
        robot, stance, i, p_t, terrain, checker, target_tolerance, touch_zone
    )
    if status is not Status.OK:
        return status, msg
    q = np.array(stance.q, dtype=float)
    q[robot.q_indices(i)] = q_t
    # the vertical lines plan_step's seed starts and ends with (the same function)
    p_s = np.asarray(stance.feet[i], dtype=float)
    _, _, status, msg = end_lines(
        robot, stance, i, q, p_s, p_t, lift_height, checker, touch_zone, line_step
    )
    if status is not Status.OK:
        return status, msg
    return Status.OK, ""


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(x):.3f}" for x in p) + ")"


def _dense(t: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray, m: int):
    """Samples of the piecewise-quadratic motion, both ends of every interval included."""
    ts, qs, vs, acc = [], [], [], []
    for k in range(len(a)):
        h = t[k + 1] - t[k]
        tau = np.linspace(0.0, h, m + 1)[:, None]
        ts.append(t[k] + tau[:, 0])
        qs.append(q[k] + v[k] * tau + 0.5 * a[k] * tau * tau)
        vs.append(v[k] + a[k] * tau)
        acc.append(np.repeat(a[k][None], m + 1, axis=0))
    return np.concatenate(ts), np.concatenate(qs), np.concatenate(vs), np.concatenate(acc)


def plan_step(
    robot: AthleteModel,
    stance: Stance,
    leg: int | str,
    target: np.ndarray,
    terrain: Terrain,
    lift_height: float = 0.3,
    planner: str = "RRTConnect",
    solver: str = "ipopt",
    seed: int = 0,
    max_retries: int = 3,
    *,
    knots: int = 16,
    margin: float = 0.05,
    planner_time: float | None = None,
    planner_budget: int = DEFAULT_BUDGET,
    min_manipulability: float = 0.05,
    touch_zone: float = 0.06,
    target_tolerance: float = 0.02,
    check_stance: bool | None = None,
    samples_per_interval: int = 5,
    checker: CollisionChecker | None = None,
    smooth_options: dict[str, Any] | None = None,
) -> StepTrajectory:
    """Plan, smooth and verify the joint trajectory that steps ``leg`` onto ``target``.

    Args:
        robot: the robot.
        stance: the start stance (the chassis and the other five legs stay fixed).
        leg: the swing leg (index or name).
        target: ``(3,)`` foot target (wheel contact point), world frame [m].
        terrain: the terrain.
        lift_height: swing apex above the higher of start and target [m].
        planner: OMPL planner name (see :data:`~athlete_opt.trajectory.seed.PLANNERS`).
        solver: NLP solver, ``"ipopt"`` (default) or ``"fatrop"`` (see the fatrop caveat in
            :mod:`~athlete_opt.trajectory.smooth`).
        seed: random seed of the OMPL seeding (attempt ``k`` uses ``seed + k``).
        max_retries: re-seeds after a failed verification or solve.
        knots: NLP intervals.
        margin: clearance margin of the optimization above the terrain interpolant [m]
            (raised by 3 cm per retry).
        planner_time: optional OMPL wall-clock limit per attempt [s] (None, the default: the
            search is bounded by ``planner_budget`` only, so the result does not depend on the
            machine's load).
        planner_budget: OMPL search budget per attempt [state validity checks].
        min_manipulability: singularity guard of the seed [m^3].
        touch_zone: height above the lift-off / touch-down points within which the swinging
            wheel is not checked against the terrain [m].
        target_tolerance: how far below the terrain surface a target may lie [m].
        check_stance: check the five-leg stance with ``athlete_opt.stability`` (None or True:
            check; False: skip).
        samples_per_interval: dense verification samples per NLP interval.
        checker: a :class:`CollisionChecker` of ``terrain`` to reuse (default: a cached one).
        smooth_options: extra keyword arguments of
            :func:`~athlete_opt.trajectory.smooth.build_step_nlp` (e.g. ``duration_weight``,
            ``acc_limit``, ``solver_options``).

    Returns:
        A :class:`~athlete_opt.trajectory.result.StepTrajectory`; on success ``t``, ``q``,
        ``v``, ``a`` hold the ``knots + 1`` samples and ``as_command()`` gives the
        ``JointMove``. On failure the status says why (``UNREACHABLE``, ``INFEASIBLE``,
        ``COLLISION``, ``NO_PATH``, ``TIMEOUT``, ``ITERATION_LIMIT``, ``TORQUE_LIMIT``,
        ``UNSTABLE``, ``SOLVER_ERROR``) and the message gives the figures.

    Raises:
        UnknownName: unknown leg, planner, solver or ``smooth_options`` key (the message lists
            the valid ones).
        InvalidInput: a malformed target or setting (``knots < 4``, a budget < 1, ...).
        OffMap: the target is off the terrain map.
    """
    t_start, c_start = time.perf_counter(), time.process_time()
    i = robot.leg_index(leg)
    if planner not in PLANNERS:
        raise UnknownName("planner", planner, PLANNERS)
    if solver not in SOLVERS:
        raise UnknownName("solver", solver, SOLVERS)
    p_t = np.asarray(target, dtype=float).reshape(-1)
    if p_t.shape != (3,) or not np.all(np.isfinite(p_t)):
        raise InvalidInput(f"target must be 3 finite numbers (x, y, z) [m], got {target!r}")
    if not (isinstance(lift_height, (int, float)) and 0 < lift_height < math.inf):
        raise InvalidInput(f"lift_height must be a positive number [m], got {lift_height!r}")
    check_budget(planner_budget, planner_time)
    if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or knots < 4:
        raise InvalidInput(f"knots must be an integer >= 4 (NLP intervals), got {knots!r}")
    if (
        isinstance(samples_per_interval, bool)
        or not isinstance(samples_per_interval, (int, np.integer))
        or samples_per_interval < 1
    ):
        raise InvalidInput(
            f"samples_per_interval must be an integer >= 1, got {samples_per_interval!r}"
        )
    options = check_smooth_options(smooth_options)
    if not isinstance(max_retries, int) or max_retries < 0:
        raise InvalidInput(f"max_retries must be an integer >= 0, got {max_retries!r}")
    if stance.robot is not robot:
        raise InvalidInput("the stance was computed with another robot model")
    checker = checker if checker is not None else get_checker(robot, terrain)
    if checker.terrain is not terrain:
        raise InvalidInput("checker was built for another terrain")
    out = StepTrajectory(
        status=Status.OK,
        leg=i,
        target=p_t.copy(),
        legs=(i,),
        label=f"step leg {i}",
        robot=robot,
        planner=planner,
        solver=solver,
        start=stance,
    )

    def finish(status: Status, message: str) -> StepTrajectory:
        out.status = status
        out.message = message
        out.solve_time = time.perf_counter() - t_start
        out.cpu_time = time.process_time() - c_start
        return out

    status, msg, q_target = _check_target(
        robot, stance, i, p_t, terrain, checker, target_tolerance, touch_zone
    )
    if status is not Status.OK:
        return finish(status, msg)
    lifted = _with_leg(stance, i, stance.q, contact=False)
    st_status, st_ratio, note = stance_torque_check(robot, lifted, check_stance, terrain)
    if st_status is not None and not st_status.success:
        return finish(
            st_status,
            f"leg {i} cannot be lifted: the other five legs cannot hold the robot "
            f"({st_status.value}, torque ratio {st_ratio:.2f}: {note}); shift the chassis first",
        )
    if st_status is not None:
        note = ""
    out.stance_torque_ratio = st_ratio
    kin = get_kinematics(robot, i)
    last = (Status.SOLVER_ERROR, "no attempt made")
    for attempt in range(max_retries + 1):
        out.attempts = attempt + 1
        t0, c0 = time.perf_counter(), time.process_time()
        sp: SeedPath = plan_seed(
            robot,
            stance,
            i,
            p_t,
            checker,
            lift_height=lift_height,
            planner=planner,
            seed=seed + attempt,
            time_limit=planner_time,
            budget=planner_budget,
            min_manipulability=min_manipulability,
            touch_zone=touch_zone,
            q_target=q_target,
        )
        out.seed_time += time.perf_counter() - t0
        out.seed_cpu_time += time.process_time() - c0
        if not sp.success:
            if sp.status in (Status.UNREACHABLE, Status.COLLISION):
                return finish(sp.status, sp.message)  # deterministic: no retry helps
            last = (sp.status, sp.message)
            out.log.append(f"attempt {attempt + 1}: {sp.message}")
            continue
        out.seed_path = sp.q
        t0, c0 = time.perf_counter(), time.process_time()
        opts = dict(options)
        opts.setdefault("margin", margin + 0.03 * attempt)
        try:
            sm = smooth_step(
                robot, stance, i, sp, terrain, knots=knots, solver=solver, kinematics=kin, **opts
            )
        except (RuntimeError, OffMap) as exc:  # casadi failed / the swing leaves the map
            out.smooth_time += time.perf_counter() - t0
            out.smooth_cpu_time += time.process_time() - c0
            last = (Status.SOLVER_ERROR, f"smoothing failed: {exc}")
            continue
        out.smooth_time += time.perf_counter() - t0
        out.smooth_cpu_time += time.process_time() - c0
        if not sm.success:
            last = (sm.status, f"attempt {attempt + 1}: {sm.message}")
            out.log.append(last[1])
            continue
        t0, c0 = time.perf_counter(), time.process_time()
        verdict = _verify(robot, stance, i, p_t, terrain, sm, touch_zone, samples_per_interval)
        if verdict["torque_excess"] and opts.get("torque_screen", 0.7) > 0:
            opts["torque_screen"] = 0.0  # constrain the torques on every interval
            if solver == "fatrop":  # a fixed, slower timing keeps fatrop's problem tame
                opts.setdefault("duration", 1.2 * sm.duration)
            out.verify_time += time.perf_counter() - t0
            out.verify_cpu_time += time.process_time() - c0
            t1, c1 = time.perf_counter(), time.process_time()
            try:
                sm2 = smooth_step(
                    robot,
                    stance,
                    i,
                    sp,
                    terrain,
                    knots=knots,
                    solver=solver,
                    kinematics=kin,
                    **opts,
                )
            except (RuntimeError, OffMap) as exc:  # casadi failed / the swing leaves the map
                sm2 = None
                out.log.append(f"attempt {attempt + 1}: re-solve with torques failed: {exc}")
            out.smooth_time += time.perf_counter() - t1
            out.smooth_cpu_time += time.process_time() - c1
            t0, c0 = time.perf_counter(), time.process_time()
            if sm2 is not None and sm2.success:
                sm = sm2
                verdict = _verify(
                    robot, stance, i, p_t, terrain, sm, touch_zone, samples_per_interval
                )
        out.verify_time += time.perf_counter() - t0
        out.verify_cpu_time += time.process_time() - c0
        if not verdict["ok"]:
            last = (verdict["status"], f"attempt {attempt + 1}: {verdict['message']}")
            out.log.append(last[1])
            continue
        # five-leg stance along the swing (its start, the stance checked above, excluded)
        st_msg = note
        for k in np.linspace(0, len(sm.q) - 1, 5).round().astype(int)[1:]:
            qk = _full(stance, i, sm.q[k])
            st_status, ratio, note_k = stance_torque_check(
                robot, _with_leg(stance, i, qk, contact=False), check_stance, terrain
            )
            if st_status is None:
                st_msg = note_k
                break
            if math.isfinite(ratio):
                prev = out.stance_torque_ratio
                out.stance_torque_ratio = ratio if not math.isfinite(prev) else max(prev, ratio)
            if not st_status.success:
                return finish(
                    st_status,
                    f"leg {i}: the five-leg stance fails during the swing at t = "
                    f"{sm.t[k]:.2f} s ({st_status.value}); shift the chassis first",
                )
        n = len(sm.t)
        qf = np.array([_full(stance, i, qk) for qk in sm.q])
        vf = np.zeros((n, robot.model.nv))
        af = np.zeros((n, robot.model.nv))
        iv = robot.v_indices(i)
        vf[:, iv] = sm.v
        af[:-1, iv] = sm.a
        af[-1, iv] = sm.a[-1]
        out.t, out.q, out.v, out.a = sm.t, qf, vf, af
        out.foot = foot_path(robot, stance.q, i, sm.q)
        out.wheel_angles = np.tile([stance.q[robot.wheel_q_index(j)] for j in range(6)], (n, 1))
        out.min_clearance = verdict["min_clearance"]
        out.max_torque_ratio = verdict["max_torque_ratio"]
        out.dense_t = verdict["t"]
        out.clearance = verdict["clearance"]
        out.torque_ratio = verdict["torque_ratio"]
        out.iterations = sm.iterations
        miss = float(np.linalg.norm(out.foot[-1] - p_t))
        text = (
            f"leg {i} step to {_fmt(p_t)} m: {sm.duration:.2f} s, {sm.message}; min clearance "
            f"{out.min_clearance:.3f} m, max torque ratio {out.max_torque_ratio:.2f}, foot "
            f"{miss * 1e3:.1f} mm from the target; attempt {attempt + 1}"
        )
        if st_msg:
            text += f"; {st_msg}"
        return finish(Status.OK, text)
    return finish(
        last[0], f"leg {i}: no verified trajectory after {max_retries + 1} attempts: {last[1]}"
    )


def _full(stance: Stance, leg: int, q_leg: np.ndarray) -> np.ndarray:
    q = np.array(stance.q, dtype=float)
    q[stance.robot.q_indices(leg)] = q_leg
    return q


def _with_leg(stance: Stance, leg: int, q: np.ndarray, contact: bool) -> Stance:
    from athlete_opt.stance import Stance

    robot = stance.robot
    feet = stance.feet.copy()
    feet[leg] = robot.foot_position(q, leg)
    contacts = stance.contacts.copy()
    contacts[leg] = contact
    return Stance(stance.chassis, feet, contacts, q, robot.com(q), stance.normals, robot)


def _verify(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    target: np.ndarray,
    terrain: Terrain,
    sm: Any,
    touch_zone: float,
    m: int,
) -> dict[str, Any]:
    """Dense verification of a smoothed step (see the module docstring)."""
    t, ql, vl, al = _dense(sm.t, sm.q, sm.v, sm.a, m)
    n = len(t)
    iq, iv = robot.q_indices(leg), robot.v_indices(leg)
    qs = np.repeat(np.asarray(stance.q, float)[None], n, axis=0)
    qs[:, iq] = ql
    model, data = robot.model, scratch_data(robot, "step.verify")
    fid = leg_ids(robot, leg)[2]
    feet = np.zeros((n, 3))
    for k in range(n):
        pin.framesForwardKinematics(model, data, qs[k])
        feet[k] = data.oMf[fid].translation
    p_s = feet[0]
    in_zone = (
        (np.linalg.norm(feet[:, :2] - p_s[:2], axis=1) < 0.02) & (feet[:, 2] - p_s[2] < touch_zone)
    ) | (
        (np.linalg.norm(feet[:, :2] - target[:2], axis=1) < 0.02)
        & (feet[:, 2] - target[2] < touch_zone)
    )
    wc = np.zeros((n, 6), bool)
    wc[:, leg] = ~in_zone
    # the first sample of an interval is the last of the one before (the knot, to the NLP's
    # tolerance): both are kept for the torques (the acceleration jumps there), one is
    # checked for collisions
    keep = (np.arange(n) % (m + 1) != 0) | (np.arange(n) == 0)
    rep = verify_configurations(
        robot,
        terrain,
        qs[keep],
        [leg],
        wc[keep],
        static_check=False,
        exact_below=CLEARANCE_EXACT_BELOW,
    )
    kept = np.flatnonzero(keep)
    clearance = np.empty(n)
    clearance[keep] = rep.clearance
    for k in np.flatnonzero(~keep):
        clearance[k] = clearance[k - 1]
    lo, hi = robot.leg_limits(leg)
    vmax = robot.velocity_limit[iv]
    emax = robot.effort_limit[iv]
    v = np.zeros(model.nv)
    a = np.zeros(model.nv)
    tau = np.empty((n, len(iv)))
    for k in range(n):
        v[iv], a[iv] = vl[k], al[k]
        tau[k] = pin.rnea(model, data, qs[k], v, a)[iv]
    ratios = np.max(np.abs(tau) / emax, axis=1)
    out: dict[str, Any] = {
        "ok": True,
        "status": Status.OK,
        "message": "",
        "t": t,
        "clearance": clearance,
        "min_clearance": rep.min_clearance,
        "torque_ratio": ratios,
        "max_torque_ratio": float(ratios.max()),
        "torque_excess": bool(ratios.max() > 1.0),
    }
    miss = float(np.linalg.norm(feet[-1] - target))
    if not rep.ok:
        k = int(kept[rep.first_index])
        out.update(
            ok=False,
            status=Status.COLLISION,
            message=f"the dense check finds {rep.first_pair[0]} hitting {rep.first_pair[1]} at "
            f"t = {t[k]:.2f} s (foot at {_fmt(feet[k])} m)",
        )
    elif np.any(ql < lo - 1e-6) or np.any(ql > hi + 1e-6):
        j = int(np.argmax(np.maximum(lo - ql, ql - hi).max(axis=0)))
        out.update(ok=False, status=Status.INFEASIBLE, message=f"joint {j} leaves its limits")
    elif np.any(np.abs(vl) > vmax * (1 + 1e-6)):
        out.update(ok=False, status=Status.INFEASIBLE, message="a joint exceeds its velocity limit")
    elif out["torque_excess"]:
        out.update(
            ok=False,
            status=Status.TORQUE_LIMIT,
            message=f"torque ratio {ratios.max():.2f} > 1 at t = {t[int(ratios.argmax())]:.2f} s",
        )
    elif miss > 0.005:
        out.update(
            ok=False, status=Status.INFEASIBLE, message=f"the foot ends {miss * 1e3:.1f} mm off"
        )
    return out
