"""Joint servos: PD tracking with torque saturation, rate-limited references, implicit in time.

Every joint (the 36 leg joints and the 6 wheels) is a PD servo on the link angle, with a torque
feedforward ``tau_ff`` (the onboard weight-distribution controller's, see
:class:`~athlete_opt.sim.controllers.LoadDistributor`; zero when it is off)::

    tau = sat( kp (q_ref - q) + kd (v_ref - v) + tau_ff,  +- tau_max )

with ``tau_max`` the URDF effort limit. The references are rate limited to the URDF velocity
limits (a motor cannot turn faster; the joint follows the limited reference with a few percent
of overshoot when it starts), so a trajectory that asks for more lags behind and shows up as a
tracking error. A wheel is the same servo: *locked* (a foot) it holds an angle, *unlocked*
(rolling) its reference angle ramps at ``omega``, which makes it a velocity servo with position
feedback (the odometry).

**Joint sag.** The servo has no integral action, so a joint carrying a steady torque ``tau``
settles ``(tau - tau_ff) / kp`` short of its reference -- the torque *not* fed forward over the
stiffness. Pure PD (``tau_ff = 0``): with ``kp = 1e5 N m/rad`` on the big joints the ~500 N m a
hip pitch carries in the nominal stance gives 5 mrad, about 1 cm at the foot, and the achieved
pose differs from the planned one. The weight-distribution controller feeds the load's torque
forward, so only its residual (references that do not quite fit where the feet stand) sags.

**Implicit PD.** The stiff gains are integrated implicitly: the torque uses the state at the end
of the step, ``q + dt v'`` and ``v' = v + dt a``, which is linear in the acceleration ``a``::

    tau = kp (q_ref - q - dt v) + kd (v_ref - v) - (kp dt^2 + kd dt) a

The last term is a joint *armature* ``kp dt^2 + kd dt`` that Pinocchio's ABA adds to the joint
space inertia (``model.armature``), so the implicit step costs nothing extra (as MuJoCo does for
joint damping). The servo is then unconditionally stable whatever its gains; saturated joints
get no armature (their torque is constant over the step).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.robot import AthleteModel
from athlete_opt.sim.bounds import is_number

__all__ = ["ServoGains", "ServoTick", "Servos", "servo_step"]


@dataclass(frozen=True)
class ServoGains:
    """PD gains of the joint servos.

    Attributes:
        kp_leg: stiffness of hip yaw, hip pitch and knee pitch [N m/rad] (sets the joint sag).
        kd_leg: damping of those joints [N m s/rad].
        kp_wrist: stiffness of knee roll, ankle pitch and ankle roll [N m/rad].
        kd_wrist: damping of the wrist joints [N m s/rad].
        kp_wheel: stiffness of the wheel servos [N m/rad].
        kd_wheel: damping of the wheel servos [N m s/rad].
    """

    kp_leg: float = 1.0e5
    kd_leg: float = 4.0e3
    kp_wrist: float = 2.0e4
    kd_wrist: float = 250.0
    kp_wheel: float = 3.0e3
    kd_wheel: float = 120.0

    def __post_init__(self) -> None:
        for name in ("kp_leg", "kd_leg", "kp_wrist", "kd_wrist", "kp_wheel", "kd_wheel"):
            v = getattr(self, name)
            if not is_number(v) or not np.isfinite(v) or v <= 0:
                raise InvalidInput(f"ServoGains.{name} must be a finite number > 0, got {v!r}")


class Servos:
    """The 42 joint servos of the robot (arrays in the order of ``v[6:]``).

    Args:
        robot: the robot (its effort and velocity limits).
        gains: the PD gains.
        dt: integration step [s] (for the implicit armature).

    Attributes:
        kp, kd: gains ``(nj,)``.
        limit: torque limits ``(nj,)`` [N m].
        vlim: velocity limits ``(nj,)`` [rad/s].
        armature: implicit armature ``kp dt^2 + kd dt`` ``(nj,)`` [kg m^2].
        leg_slices: ``(6, 6)`` indices (into the joint arrays) of each leg's six joints.
        wheel: ``(6,)`` indices of the wheel joints.
    """

    def __init__(self, robot: AthleteModel, gains: ServoGains, dt: float) -> None:
        nv = robot.model.nv
        nj = nv - 6
        self.gains = gains
        self.kp = np.zeros(nj)
        self.kd = np.zeros(nj)
        self.leg_slices = np.array([robot.v_indices(i) - 6 for i in range(6)])
        self.wheel = np.array([robot.wheel_v_index(i) - 6 for i in range(6)])
        for i in range(6):
            big, wrist = self.leg_slices[i, :3], self.leg_slices[i, 3:]
            self.kp[big], self.kd[big] = gains.kp_leg, gains.kd_leg
            self.kp[wrist], self.kd[wrist] = gains.kp_wrist, gains.kd_wrist
        self.kp[self.wheel], self.kd[self.wheel] = gains.kp_wheel, gains.kd_wheel
        self.limit = robot.effort_limit[6:].copy()
        self.vlim = robot.velocity_limit[6:].copy()
        if np.any(self.limit <= 0) or np.any(self.vlim <= 0):
            raise InvalidInput("every joint needs an effort limit and a velocity limit > 0")
        self.armature = self.kp * dt * dt + self.kd * dt

    def torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_ref: np.ndarray,
        v_ref: np.ndarray,
        dt: float,
        tau_ff: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Explicit part of the implicit PD torque (plus ``tau_ff``) and the saturation mask.

        Returns:
            ``tau`` ``(nj,)`` [N m] clipped to the limits (add ``-armature * a`` for the joints
            not saturated to get the applied torque) and ``saturated`` ``(nj,)`` bool.
        """
        tau = self.kp * (q_ref - q - dt * v) + self.kd * (v_ref - v)
        if tau_ff is not None:
            tau = tau + tau_ff
        sat = np.abs(tau) >= self.limit
        return np.clip(tau, -self.limit, self.limit), sat


def servo_step(
    kp: np.ndarray,
    kd: np.ndarray,
    limit: np.ndarray,
    tau_ff: np.ndarray,
    q_from: np.ndarray,
    q_step: np.ndarray,
    k: float,
    q: np.ndarray,
    v: np.ndarray,
    v_ref: np.ndarray,
    dt: float,
    tau: np.ndarray,
    saturated: np.ndarray,
    work: np.ndarray | None = None,
) -> bool:
    """The implicit PD law of one physics step, written into ``tau`` in place.

    With ``q_ref = q_from + k q_step`` (the ramp between control ticks) and the robot's
    ``(q, v)`` (free flyer first), ``tau[6 + j] = sat(kp (q_ref - q - dt v) + kd (v_ref - v)
    + tau_ff)`` for each joint ``j`` (the explicit part, see :meth:`Servos.torque`);
    ``saturated[j]`` says whether it was clipped. Returns whether any joint was.

    Vectorized over the joints with ``out=`` arguments, the torque written straight into
    ``tau[6:]`` and clipped only when a joint saturates; ``work`` is ``(nj,)`` scratch (pass a
    preallocated one to avoid allocating per call).
    """
    if work is None:
        work = np.empty(kp.shape[0])
    te, vj = tau[6:], v[6:]
    np.multiply(q_step, k, out=te)
    te += q_from
    te -= q[7:]
    np.multiply(vj, dt, out=work)
    te -= work
    te *= kp
    np.subtract(v_ref, vj, out=work)
    work *= kd
    te += work
    te += tau_ff
    np.abs(te, out=work)
    np.greater_equal(work, limit, out=saturated)
    if not saturated.any():
        return False
    np.negative(limit, out=work)
    np.minimum(te, limit, out=te)
    np.maximum(te, work, out=te)
    return True


class ServoTick:
    """The implicit PD law of the physics steps of one control tick, on preallocated arrays.

    Between two control ticks the reference ramps, ``q_ref = q_from + k q_step`` at physics step
    ``k``, with a constant ``v_ref`` and ``tau_ff``, so :func:`servo_step`'s law regroups as::

        tau = c0 + k c1 - kp q - (kp dt + kd) v,
        c0 = kp q_from + kd v_ref + tau_ff,      c1 = kp q_step

    with ``c0`` and ``c1`` set once per tick (:meth:`start`): five ufunc calls per step instead
    of eleven, the same torque to rounding.

    Args:
        servos: the servos (gains and limits).
        dt: physics step [s].
        tau: the ``(nv,)`` torque array the steps write (its rows ``6:``), kept.
        coef: ``(2, nj)`` array to hold ``c0`` and ``c1`` (a view into a compiled step's
            inputs, :class:`~athlete_opt.sim.kernel.PhysicsKernel`); default a new one.
    """

    def __init__(
        self, servos: Servos, dt: float, tau: np.ndarray, coef: np.ndarray | None = None
    ) -> None:
        nj = servos.kp.shape[0]
        self.kp = servos.kp
        self.kd = servos.kd
        self.limit = servos.limit
        self._neg_limit = -servos.limit
        self._kdd = servos.kp * dt + servos.kd
        if coef is None:
            coef = np.zeros((2, nj))
        self._c0 = coef[0]
        self._c1 = coef[1]
        self._work = np.zeros(nj)
        self._te = tau[6:]
        self.saturated = np.zeros(nj, dtype=bool)

    def start(
        self, q_from: np.ndarray, q_step: np.ndarray, v_ref: np.ndarray, tau_ff: np.ndarray
    ) -> None:
        """Set the tick's ramp: references ``q_from + k q_step``, rates ``v_ref``, ``tau_ff``."""
        c0 = self._c0
        np.multiply(self.kp, q_from, out=c0)
        np.multiply(self.kd, v_ref, out=self._work)
        c0 += self._work
        c0 += tau_ff
        np.multiply(self.kp, q_step, out=self._c1)

    def torque(self, k: float, q: np.ndarray, v: np.ndarray) -> bool:
        """Write step ``k``'s clipped torque into ``tau[6:]``; whether a joint saturated.

        ``q``, ``v``: the robot's configuration and velocity (free flyer first). The mask is
        :attr:`saturated`.
        """
        te, work = self._te, self._work
        np.multiply(self._c1, k, out=te)
        te += self._c0
        np.multiply(self.kp, q[7:], out=work)
        te -= work
        np.multiply(self._kdd, v[6:], out=work)
        te -= work
        np.abs(te, out=work)
        sat = self.saturated
        np.greater_equal(work, self.limit, out=sat)
        if not sat.any():
            return False
        np.minimum(te, self.limit, out=te)
        np.maximum(te, self._neg_limit, out=te)
        return True
