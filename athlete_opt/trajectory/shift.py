"""``plan_shift``: move the chassis along a straight path with every foot fixed on the ground.

The chassis placement follows ``p(s) = p_0 + s (p_1 - p_0)``, ``R(s) = R_0 exp(s log(R_0^T
R_1))`` for ``s`` in ``[0, 1]``; each leg's six joints keep its foot frame's world placement
fixed (position and orientation: the wheel neither slides nor turns on the ground), solved by
Newton steps on the 6x6 foot Jacobian from the previous sample (continuous, and exact at
``s = 0``: the start configuration is the stance's).

Timing: a minimum-jerk profile ``s(t) = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / T`` (rest to
rest), with the shortest ``T`` that keeps every joint within ``speed`` x its velocity limit:
``T = 1.875 max_j max_s |dq_j/ds| / (speed v_max_j)`` (1.875 is the peak of ``ds/du``), and the
chassis within ``max_chassis_speed``. Velocities are ``dq/dt = dq/ds ds/dt`` (base twist in the
base frame), zero at both ends.

Checks: joint limits and reach (``UNREACHABLE`` naming the leg and where), collisions of all
legs and the chassis with the terrain and each other on the dense samples (if a terrain is
given; wheels are in contact by design and left out), and, when ``athlete_opt.stability`` is
available, the contact-force QP (friction and torque limits) at ``stance_samples`` samples
(``TORQUE_LIMIT`` / ``UNSTABLE``).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.commands import ShiftChassis
from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2, se3_from_pose2
from athlete_opt.status import Status
from athlete_opt.trajectory.collision import verify_configurations
from athlete_opt.trajectory.kinematics import scratch_data
from athlete_opt.trajectory.result import ShiftTrajectory
from athlete_opt.trajectory.seed import leg_ids, solve_foot_pose

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = ["min_jerk", "plan_shift"]

#: Peak of d/du of the minimum-jerk profile 10u^3 - 15u^4 + 6u^5.
MIN_JERK_PEAK = 1.875


def min_jerk(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-jerk profile ``s(u) = 10u^3 - 15u^4 + 6u^5`` and ``ds/du`` on ``u`` in ``[0, 1]``."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2


def _target_pose(stance: Stance, new: pin.SE3 | Pose2 | ShiftChassis | np.ndarray) -> pin.SE3:
    if isinstance(new, pin.SE3):
        return pin.SE3(new)
    if isinstance(new, Pose2):
        return se3_from_pose2(new, stance.height)
    if isinstance(new, ShiftChassis):
        return pin.SE3(stance.chassis.rotation, stance.chassis.translation + new.delta)
    try:
        arr = np.asarray(new, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape == (3,) and np.all(np.isfinite(arr)):
        return pin.SE3(stance.chassis.rotation, arr)
    raise InvalidInput(
        "new_chassis_pose must be a pinocchio.SE3, a Pose2 (level, current height), a "
        f"ShiftChassis or a (3,) position [m]; got {type(new).__name__}"
    )


def _chassis_path(m0: pin.SE3, m1: pin.SE3, s: np.ndarray) -> tuple[list[pin.SE3], np.ndarray]:
    """Placements along the straight path and the (local) rotation vector ``log(R0^T R1)``."""
    w = pin.log3(m0.rotation.T @ m1.rotation)
    dp = m1.translation - m0.translation
    out = [pin.SE3(m0.rotation @ pin.exp3(si * w), m0.translation + si * dp) for si in s]
    return out, w


def _feet_placements(robot: AthleteModel, q: np.ndarray) -> list[pin.SE3]:
    data = scratch_data(robot, "shift.feet")
    pin.framesForwardKinematics(robot.model, data, q)
    return [pin.SE3(data.oMf[leg_ids(robot, i)[2]]) for i in range(6)]


def track_feet(
    robot: AthleteModel,
    q_start: np.ndarray,
    chassis: list[pin.SE3],
    feet: list[pin.SE3],
    legs: tuple[int, ...] = tuple(range(6)),
    tol: float = 1e-8,
    guess: np.ndarray | None = None,
) -> tuple[np.ndarray, str]:
    """Configurations ``(n, nq)`` along a chassis path with the feet of ``legs`` held still.

    Each foot keeps its world placement ``feet[i]`` (Newton iterations from ``guess[k]``
    ``(n, nq)`` at sample ``k`` when given, else from the linear extrapolation of the two
    samples before; a close start saves iterations).

    Returns:
        ``(qs, error)``: ``error`` is empty on success, else says which leg failed where (the
        rows from there on are copies of the last good one).
    """
    data = scratch_data(robot, "shift.track_feet")
    q = np.array(q_start, dtype=float)
    out = np.zeros((len(chassis), robot.model.nq))
    limits = {i: robot.leg_limits(i) for i in legs}
    iqs = {i: leg_ids(robot, i)[0] for i in legs}  # slices: views, no copies
    for k, m in enumerate(chassis):
        q[:7] = pin.SE3ToXYZQUAT(m)
        if guess is not None and k > 0:
            for i in legs:
                q[iqs[i]] = guess[k, iqs[i]]
        elif k > 1:  # linear extrapolation of the last two samples: a closer start
            for i in legs:
                q[iqs[i]] = 2.0 * out[k - 1, iqs[i]] - out[k - 2, iqs[i]]
        for i in legs:
            err = solve_foot_pose(robot, q, i, feet[i], data=data, tol=tol)
            lo, hi = limits[i]
            ql = q[iqs[i]]
            if err > 1e-6:
                out[k:] = out[k - 1] if k else q
                return out, (
                    f"leg {i} cannot keep its foot at {np.round(feet[i].translation, 3).tolist()} "
                    f"m with the chassis at {np.round(m.translation, 3).tolist()} m (out of reach "
                    f"or singular; residual {err:.2e})"
                )
            if (ql < lo - 1e-9).any() or (ql > hi + 1e-9).any():
                j = int(np.argmax(np.maximum(lo - ql, ql - hi)))
                out[k:] = out[k - 1] if k else q
                return out, (
                    f"leg {i} needs {robot.joint_names(i)[j]} = {ql[j]:.3f} rad (limits "
                    f"[{lo[j]:.3f}, {hi[j]:.3f}]) with the chassis at "
                    f"{np.round(m.translation, 3).tolist()} m"
                )
        out[k] = q
    return out, ""


def _stance_at(stance: Stance, q: np.ndarray, contacts: np.ndarray | None = None) -> Stance:
    from athlete_opt.stance import Stance

    robot = stance.robot
    c = stance.contacts if contacts is None else contacts
    return Stance(
        pin.XYZQUATToSE3(q[:7]), robot.foot_positions(q), c, q, robot.com(q), stance.normals, robot
    )


def plan_shift(
    robot: AthleteModel,
    stance: Stance,
    new_chassis_pose: pin.SE3 | Pose2 | ShiftChassis | np.ndarray,
    terrain: Terrain | None = None,
    *,
    speed: float = 0.9,
    max_chassis_speed: float = 0.2,
    sample_step: float = 0.02,
    time_step: float = 0.2,
    check_stance: bool | None = None,
    stance_samples: int = 5,
) -> ShiftTrajectory:
    """Joint trajectory of all six legs moving the chassis to ``new_chassis_pose``, feet fixed.

    Args:
        robot: the robot.
        stance: the start stance (all its feet stay where they are).
        new_chassis_pose: the end chassis placement: a ``pin.SE3``, a :class:`Pose2` (level,
            at the current height), a :class:`~athlete_opt.commands.ShiftChassis` (a
            translation) or a ``(3,)`` position (orientation kept).
        terrain: the terrain, for the collision check (None: self-collisions only).
        speed: fraction of the joint velocity limits used at the peak [-], in (0, 1].
        max_chassis_speed: peak chassis speed [m/s].
        sample_step: path resolution for the feasibility pass [m of chassis motion, or rad].
        time_step: largest time between output samples [s].
        check_stance: contact-force QP along the shift (None or True: check; False: skip).
        stance_samples: samples at which the QP is solved.

    Returns:
        A :class:`~athlete_opt.trajectory.result.ShiftTrajectory` (legs 0-5 in its
        ``JointMove``).

    Raises:
        InvalidInput: bad pose or settings.
    """
    from athlete_opt.trajectory.step import stance_torque_check

    t_start, c_start = time.perf_counter(), time.process_time()
    if not (0.0 < speed <= 1.0) or max_chassis_speed <= 0 or sample_step <= 0 or time_step <= 0:
        raise InvalidInput("speed must be in (0, 1]; max_chassis_speed, sample_step, time_step > 0")
    if stance.robot is not robot:
        raise InvalidInput("the stance was computed with another robot model")
    m0 = pin.SE3(stance.chassis)
    m1 = _target_pose(stance, new_chassis_pose)
    dist = float(np.linalg.norm(m1.translation - m0.translation))
    ang = float(np.linalg.norm(pin.log3(m0.rotation.T @ m1.rotation)))
    label = "shift chassis by ({:.2f}, {:.2f}, {:.2f}) m".format(*(m1.translation - m0.translation))
    out = ShiftTrajectory(status=Status.OK, legs=tuple(range(6)), label=label, robot=robot)
    out.start = stance

    def finish(status: Status, message: str) -> ShiftTrajectory:
        out.status, out.message = status, message
        out.solve_time = time.perf_counter() - t_start
        out.cpu_time = time.process_time() - c_start
        return out

    feet = _feet_placements(robot, stance.q)
    n_pass = max(2, int(math.ceil(max(dist, ang) / sample_step)) + 1)
    s_pass = np.linspace(0.0, 1.0, n_pass)
    path, w = _chassis_path(m0, m1, s_pass)
    qs_pass, err = track_feet(robot, stance.q, path, feet)
    if err:
        return finish(Status.UNREACHABLE, f"shift: {err}")
    joints = np.concatenate([robot.v_indices(i) for i in range(6)])
    qj = np.concatenate([robot.q_indices(i) for i in range(6)])
    dqds = np.abs(np.gradient(qs_pass[:, qj], s_pass, axis=0)).max(axis=0)
    vmax = robot.velocity_limit[joints]
    t_joint = MIN_JERK_PEAK * float(np.max(dqds / (speed * vmax)))
    duration = max(t_joint, MIN_JERK_PEAK * dist / max_chassis_speed, 0.5)
    n = max(3, int(math.ceil(duration / time_step)) + 1)
    t = np.linspace(0.0, duration, n)
    s, dsdu = min_jerk(t / duration)
    sdot = dsdu / duration
    chassis, _ = _chassis_path(m0, m1, s)
    # start each sample's Newton iterations from the fine pass, interpolated
    guess = np.repeat(np.asarray(stance.q, float)[None], n, axis=0)
    for j in qj:
        guess[:, j] = np.interp(s, s_pass, qs_pass[:, j])
    qs, err = track_feet(robot, stance.q, chassis, feet, guess=guess)
    if err:
        return finish(Status.UNREACHABLE, f"shift: {err}")
    # velocities: dq/ds on a fine grid, times ds/dt
    nv = robot.model.nv
    vs = np.zeros((n, nv))
    dq_ds = np.stack([np.interp(s, s_pass, np.gradient(qs_pass[:, j], s_pass)) for j in qj], 1)
    vs[:, joints] = dq_ds * sdot[:, None]
    dp = m1.translation - m0.translation
    for k in range(n):
        vs[k, :3] = chassis[k].rotation.T @ dp * sdot[k]
        vs[k, 3:6] = w * sdot[k]
    out.t, out.q, out.v = t, qs, vs
    out.chassis = np.array([pin.SE3ToXYZQUAT(m) for m in chassis])
    out.wheel_angles = np.tile([stance.q[robot.wheel_q_index(i)] for i in range(6)], (n, 1))
    out.max_joint_speed_ratio = float(np.max(np.abs(vs[:, joints]) / vmax))
    fk = np.array([robot.foot_positions(qk) for qk in qs])
    out.foot_error = float(np.max(np.linalg.norm(fk - stance.feet[None], axis=2)))
    out.end = _stance_at(stance, qs[-1])
    # collisions on the fine feasibility pass (every sample_step of chassis motion)
    rep = verify_configurations(
        robot, terrain, qs_pass, range(6), static_check=True, clearance=False, chassis_moves=True
    )
    if not rep.ok:
        return finish(
            Status.COLLISION,
            f"shift: {rep.first_pair[0]} hits {rep.first_pair[1]} at s = "
            f"{s_pass[rep.first_index]:.2f} of the path",
        )
    notes = []
    worst = math.nan
    for k in np.linspace(0, n - 1, max(2, stance_samples)).round().astype(int):
        st, ratio, note = stance_torque_check(
            robot, _stance_at(stance, qs[k]), check_stance, terrain
        )
        if st is None:
            notes.append(note)
            break
        worst = ratio if not math.isfinite(worst) else max(worst, ratio)
        if not st.success:
            out.max_torque_ratio = worst
            return finish(
                st,
                f"shift: the stance fails at t = {t[k]:.2f} s ({st.value}, torque ratio "
                f"{ratio:.2f}): {note}",
            )
    out.max_torque_ratio = worst
    text = (
        f"{label} in {duration:.2f} s ({n} samples), peak joint speed "
        f"{out.max_joint_speed_ratio:.2f} of the limit, feet within {out.foot_error * 1e3:.2f} mm"
    )
    if math.isfinite(worst):
        text += f", max stance torque ratio {worst:.2f}"
    if notes:
        text += "; " + notes[0]
    return finish(Status.OK, text)
