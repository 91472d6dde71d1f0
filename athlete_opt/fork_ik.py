r"""Leg IK that holds a planted wheel as it stands: the fork's full orientation given, not upright.

The robot's closed-form leg IK (:meth:`~athlete_opt.robot.AthleteModel.leg_ik_batch`) puts
the fork along ``-normal`` (world down by default) and the rolling direction along a heading
it chooses. A stance measured on rough ground holds its wheels as the ground left them, the
fork a fraction of a degree off the vertical: re-solved upright, the ankle moves by that
angle times ``ankle_to_ground`` and the hip angles with it, most on a folded leg (base camp
seed 7: leg 2's fork 0.19 deg off the vertical, its foot near the hip, stands at hip yaw
-1.0456 rad; the upright IK of the same foot needs -1.0638, past the -1.05 limit), so the
upright IK does not reproduce the measured configuration. A move that keeps a foot where it
stands (a chassis shift or twist) keeps the whole wheel still, fork frame included;
:func:`leg_ik_fork` solves for that.

Leg kinematics (:mod:`athlete_opt.robot`): in leg ``i``'s mount frame ``M``, hip_yaw (z),
hip_pitch (y), knee_pitch (y) place the ankle; the wrist knee_roll (x), ankle_pitch (y),
ankle_roll (z) meets at the ankle and orients the fork; the foot frame is
``ankle_to_ground`` [m] along the fork's x axis. With ``F`` the fork's world rotation
(columns: x from the ankle to the foot, y the axle, z the rolling direction) and ``p`` the
foot (world frame):

.. math::

    a = p - d_{ag} F e_x, \qquad
    R_M R_z(q_0) R_y(q_1 + q_2) R_x(q_3) R_y(q_4) R_z(q_5) = F,

the first solved as the upright IK solves it (knee up), the second as X-Y-Z Euler angles of
``R_w = (R_M R_z(q_0) R_y(q_1 + q_2))^T F``: ``q_4 = asin(R_w[0, 2])``,
``q_3 = atan2(-R_w[1, 2], R_w[2, 2])``, ``q_5 = atan2(-R_w[0, 1], R_w[0, 0])``, or the other
wrist ``(q_3 + pi, pi - q_4, q_5 + pi)`` (wrapped). Of the two the one within the limits
nearest ``near`` is kept, the +-pi rolls unwrapped next to it, so the configuration a wheel
stands in is reproduced to rounding and a path solved sample by sample is continuous.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.geometry import rot_z

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = ["PATH_SAMPLES", "REACH_TOLERANCE", "fork_frame", "leg_ik_fork", "planted_leg_path"]

#: Samples of the chassis path (equally spaced in its parameter, both ends included).
PATH_SAMPLES = 25
#: Ankle distance [m] past full extension read as rounding (a leg's own stretched pose).
REACH_TOLERANCE = 1e-9


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def fork_frame(
    robot: AthleteModel, leg: int, chassis: pin.SE3, q_leg: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Foot position ``(3,)`` [m] and fork rotation ``(3, 3)`` (world) of ``leg`` at ``q_leg``.

    Forward kinematics of one leg from the chassis placement ``chassis`` (world frame) and its
    six joint angles ``q_leg`` [rad], in the closed form the module docstring states (equal to
    Pinocchio's ``leg{i}_foot`` frame and ankle-roll joint placement to rounding).
    """
    g = robot.leg
    q0, q1, q2, q3, q4, q5 = (float(v) for v in q_leg)
    mf = robot.mount_frame(leg, chassis)
    r_hip = mf.rotation @ rot_z(q0)
    pitch = _rot_y(q1)
    ankle = mf.translation + r_hip @ (
        np.array([g.hip_offset, 0.0, 0.0])
        + pitch @ (np.array([g.thigh, 0.0, 0.0]) + _rot_y(q2) @ np.array([g.shin, 0.0, 0.0]))
    )
    fork = r_hip @ _rot_y(q1 + q2) @ _rot_x(q3) @ _rot_y(q4) @ rot_z(q5)
    return ankle + g.ankle_to_ground * fork[:, 0], fork


def leg_ik_fork(
    robot: AthleteModel,
    leg: int,
    chassis: pin.SE3,
    foot: np.ndarray,
    fork: np.ndarray,
    near: np.ndarray | None = None,
    limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, float, bool]:
    """Joint angles ``(6,)`` [rad] that put ``leg``'s foot at ``foot`` with fork rotation ``fork``.

    Args:
        robot: the robot model (link lengths, mount frames, joint limits).
        leg: leg index 0-5.
        chassis: chassis placement (world frame).
        foot: ``(3,)`` foot frame position [m], world frame.
        fork: ``(3, 3)`` fork rotation, world frame (as :func:`fork_frame` returns).
        near: ``(6,)`` joint angles [rad] the wrist solution is chosen next to (default: the
            smaller ``|knee_roll| + |ankle_roll|``).
        limits: ``(lo (6,), hi (6,))`` joint limits [rad] (default: the URDF's).

    Returns:
        ``q (6,)``, ``miss`` [m] (how far the ankle is out of the leg's workspace, 0 inside,
        rounding below ``REACH_TOLERANCE`` ignored), ``ok`` (within reach and every joint
        within its limits).
    """
    f = np.asarray(fork, dtype=float)
    q, miss, ok = _legs_ik_fork(robot, leg, chassis, np.asarray(foot, dtype=float)[None], f[None])
    lo, hi = robot.leg_limits(leg) if limits is None else limits
    nr = None if near is None else np.asarray(near, dtype=float).tolist()
    lo_l, hi_l = np.asarray(lo, dtype=float).tolist(), np.asarray(hi, dtype=float).tolist()
    qq, good = _wrist(q[0].tolist(), nr, lo_l, hi_l)
    return np.array(qq), float(miss[0]), bool(ok[0]) and good


def _legs_ik_fork(
    robot: AthleteModel, leg: int, chassis: pin.SE3, feet: np.ndarray, forks: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IK of ``(n,)`` targets: ``q (n, 6)`` (the principal wrist solution), miss, reach ok.

    The ankle of a foot at ``p`` with fork ``F`` is at ``p - ankle_to_ground F e_x``: the
    robot's IK with the fork along ``-normal = F e_x`` places it (its hip yaw, hip pitch,
    knee pitch); only its wrist, chosen for another fork frame, is replaced.
    """
    q, miss, _ = robot.leg_ik_batch(leg, chassis, feet, normal=-forks[:, :, 0])
    miss = np.where(miss <= REACH_TOLERANCE, 0.0, miss)  # a stretched leg's own pose, rounded
    rm = robot.mount_frame(leg, chassis).rotation
    # R_w = (R_M Rz(q0) Ry(q1 + q2))^T F; R_M Rz Ry = [R_M (c0 c12, s0 c12, -s12),
    # R_M (-s0, c0, 0), R_M (c0 s12, s0 s12, c12)] (columns)
    c0, s0 = np.cos(q[:, 0]), np.sin(q[:, 0])
    c12, s12 = np.cos(q[:, 1] + q[:, 2]), np.sin(q[:, 1] + q[:, 2])
    zero = np.zeros_like(c0)
    cols = np.stack(
        [
            np.stack([c0 * c12, s0 * c12, -s12], -1),
            np.stack([-s0, c0, zero], -1),
            np.stack([c0 * s12, s0 * s12, c12], -1),
        ],
        -1,
    )  # (n, 3, 3): Rz(q0) Ry(q1 + q2)
    rb = rm @ cols
    rw = np.swapaxes(rb, 1, 2) @ forks
    q[:, 4] = np.arcsin(np.clip(rw[:, 0, 2], -1.0, 1.0))
    q[:, 3] = np.arctan2(-rw[:, 1, 2], rw[:, 2, 2])
    q[:, 5] = np.arctan2(-rw[:, 0, 1], rw[:, 0, 0])
    return q, miss, miss <= 0.0


def _wrist(
    q: list[float], near: list[float] | None, lo: list[float], hi: list[float]
) -> tuple[list[float], bool]:
    """Of the two wrist solutions of ``q`` (its principal Euler angles) the one to keep.

    The other is ``(a + pi, pi - b, c + pi)`` (each wrapped to ``[-pi, pi)``); the one within
    the limits ``lo``, ``hi`` nearest ``near`` (the +-pi rolls unwrapped next to it), or with
    the smaller ``|a| + |c|``. On Python floats (a path's samples one after the other).
    Returns the leg's six angles and whether every one is within the limits.
    """
    q0, q1, q2, a, b, c = q
    best: list[float] = []
    best_key = (True, math.inf)
    for w3, w4, w5 in ((a, b, c), (_wrap(a + math.pi), _wrap(math.pi - b), _wrap(c + math.pi))):
        if near is not None:
            d3, d5 = _wrap(w3 - near[3]), _wrap(w5 - near[5])
            if lo[3] - 1e-9 <= near[3] + d3 <= hi[3] + 1e-9:  # unwrapped next to ``near``
                w3 = near[3] + d3
            if lo[5] - 1e-9 <= near[5] + d5 <= hi[5] + 1e-9:
                w5 = near[5] + d5
            cost = max(abs(d3), abs(_wrap(w4 - near[4])), abs(d5))
        else:
            cost = abs(w3) + abs(w5)
        outside = not (
            lo[3] - 1e-9 <= w3 <= hi[3] + 1e-9
            and lo[4] - 1e-9 <= w4 <= hi[4] + 1e-9
            and lo[5] - 1e-9 <= w5 <= hi[5] + 1e-9
        )
        if not best or (outside, cost) < best_key:
            best, best_key = [q0, q1, q2, w3, w4, w5], (outside, cost)
    inside = not best_key[0] and all(lo[j] - 1e-9 <= best[j] <= hi[j] + 1e-9 for j in range(3))
    return best, inside


def planted_leg_path(
    robot: AthleteModel,
    leg: int,
    chassis: pin.SE3,
    q_leg: np.ndarray,
    delta: np.ndarray,
    dyaw: float,
    u: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint path of a planted leg while the chassis moves by ``delta`` and turns by ``dyaw``.

    The leg stands at joint angles ``q_leg`` ``(6,)`` [rad] from the chassis placement
    ``chassis`` (world frame); its wheel stays where it stands, fork frame included (a tilted
    wheel stays tilted, its rolling direction unchanged). The chassis at path parameter ``s``
    is ``T(s) C0`` with ``T(s)`` the world transform ``x -> c0 + s delta + Rz(s dyaw)(x - c0)``
    (``c0`` the chassis origin, ``delta`` [m] world, ``dyaw`` [rad]), so
    ``IK(T C0, p, F) = IK(C0, T^-1 p, Rz(-s dyaw) F)``, solved by
    :func:`~athlete_opt.fork_ik.leg_ik_fork` sample by sample, each wrist solution next to the
    previous one (the first next to ``q_leg``: ``s = 0`` gives ``q_leg`` back to rounding).

    A joint that stands past its URDF limit at the start (a servo held at the limit, the joint
    sagging under load beyond it: its reference, the IK plus the sag, is within the limit) may
    stay as far past it along the path, not farther: the limits checked are the URDF limits
    widened to ``q_leg``, so ``s = 0`` is always ok and a path that moves such a joint back
    inside is too.

    Args:
        robot: the robot model.
        leg: leg index 0-5.
        chassis: chassis placement at the start (world frame).
        q_leg: the leg's joint angles at the start [rad].
        delta: ``(3,)`` chassis translation [m], world frame.
        dyaw: chassis turn about its origin [rad].
        u: ``(K,)`` path parameters in [0, 1].

    Returns:
        ``q (K, 6)`` [rad], ``miss (K,)`` [m], ``ok (K,)`` as
        :func:`~athlete_opt.fork_ik.leg_ik_fork` per sample.
    """
    c0 = chassis.translation
    d = np.asarray(delta, dtype=float)
    p, fork = fork_frame(robot, leg, chassis, q_leg)
    q_start = np.asarray(q_leg, dtype=float)
    lo, hi = robot.leg_limits(leg)
    lo_l = np.minimum(lo, q_start).tolist()
    hi_l = np.maximum(hi, q_start).tolist()
    uu = np.asarray(u, dtype=float)
    backs = np.array([rot_z(-dyaw * s) for s in uu.tolist()])
    feet = c0 + np.einsum("kij,kj->ki", backs, p - c0 - np.outer(uu, d))
    forks = backs @ fork
    q, miss, reach = _legs_ik_fork(robot, leg, chassis, feet, forks)
    rows, ok = q.tolist(), []
    near = q_start.tolist()
    for k, reached in enumerate(reach.tolist()):
        rows[k], inside = _wrist(rows[k], near, lo_l, hi_l)
        ok.append(reached and inside)
        if ok[-1]:
            near = rows[k]
    return np.array(rows), miss, np.array(ok, dtype=bool)
