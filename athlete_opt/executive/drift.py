r"""Force-sensor drift seen from the joint torques: which legs to recalibrate before they refuse.

Each foot's force sensor drifts with use, and the motors refuse every command once one has
drifted too far (:class:`athlete_opt.sim.faults.Faults`: the robot's own check). The refusal
comes wherever the robot happens to stand, perhaps on four feet with a neighbour's knee at its
limit, where the leg cannot be lifted to re-zero its sensor (base camp seed 4 at x = 61 m).
The executive can see the drift coming: in a static stance the servos' measured torques hold
the foot force, ``tau = g(q) - J_i(q)^T f_i`` on the joints of leg ``i``, so

.. math:: \hat f_i = \arg\min_f |J_{i,\text{big}}^T f - (g - \tau)_{i,\text{big}}|^2

over the big joints (hip yaw, hip pitch, knee pitch: the wrist torques also depend on where the
rim touches) estimates the force the sensor should read, and ``sensed - n . f_hat`` is the
sensor's drift. Recalibrating a drifted leg while the stance can spare it
(:func:`athlete_opt.executive.reactors.cspace.maintain`) keeps the refusal from coming at all.
"""

from __future__ import annotations

import numpy as np

from athlete_opt.robot import AthleteModel

__all__ = ["BIG_JOINTS", "estimated_drift", "foot_forces_from_torques"]

BIG_JOINTS = 3
"""Joints from the hip that carry the foot force in the estimate (hip yaw, hip pitch, knee)."""


def foot_forces_from_torques(robot: AthleteModel, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Foot forces ``(6, 3)`` [N] (ground on foot, world frame) that the joint torques hold.

    Static equilibrium of each leg: ``tau_j = g_j(q) - (J_i^T f_i)_j`` on the
    :data:`BIG_JOINTS` joints of leg ``i`` (foot Jacobian :meth:`AthleteModel.foot_jacobian`,
    translational, world-aligned), solved for ``f_i`` in the least-squares sense. A leg in the
    air gives about zero; during fast motion the estimate includes the inertial torques.

    Args:
        robot: the robot model.
        q: configuration ``(nq,)``.
        tau: joint torques ``(nv,)`` [N m] (the servos' measured torques; base rows ignored).
    """
    q = np.asarray(q, dtype=float)
    tau = np.asarray(tau, dtype=float)
    residual = robot.gravity(q) - tau
    out = np.zeros((6, 3))
    for leg in range(6):
        jac = robot.foot_jacobian(q, leg)
        cols = robot.v_indices(leg)[:BIG_JOINTS]
        out[leg] = np.linalg.lstsq(jac[:, cols].T, residual[cols], rcond=None)[0]
    return out


def estimated_drift(
    robot: AthleteModel, q: np.ndarray, tau: np.ndarray, sensed: np.ndarray
) -> np.ndarray:
    """Force-sensor drift ``(6,)`` [N] per leg: ``sensed`` minus the torques' vertical force.

    Args:
        robot: the robot model.
        q: configuration ``(nq,)``.
        tau: joint torques ``(nv,)`` [N m].
        sensed: force-sensor readings ``(6,)`` [N] (normal force plus drift).
    """
    f = foot_forces_from_torques(robot, q, tau)
    return np.asarray(sensed, dtype=float) - f[:, 2]
