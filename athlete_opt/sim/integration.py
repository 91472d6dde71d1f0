"""One control tick of the physics: servos, wheel contacts, ABA and the semi-implicit Euler step.

See :mod:`athlete_opt.sim.simulator` ("Dynamics", "Cost") for the model, the step and its cost.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["TickIntegration"]


class TickIntegration:
    """How :class:`~athlete_opt.sim.simulator.Simulator` integrates a control tick (a base of it).

    Runs on the simulator's state and buffers (set by its constructor, ``_bind`` and ``reset``):
    the compiled step ``_kernel`` when there is one, else the law on floats.
    """

    def _update_feedforward(self) -> None:
        """One tick of the onboard weight distribution (``limits.load_distribution``)."""
        if self.limits.load_distribution:
            self.loads.update()

    def _advance(self, qa: np.ndarray, qb: np.ndarray, crane: tuple | None = None) -> None:
        """Integrate one control tick with the references ramping from ``qa`` to ``qb``.

        With the compiled step (``self._kernel``, the default) :meth:`_advance_compiled`;
        otherwise (the reference loop, and the fallback) per physics step one forward
        kinematics, the contact law on Python floats through numpy views of the wheels'
        placements, velocities and external forces in Pinocchio's data
        (:meth:`WheelContacts.step`), the servo law on preallocated arrays with its per-tick
        part set once (:class:`~athlete_opt.sim.servos.ServoTick`), ABA (world convention)
        and the semi-implicit Euler step.
        """
        if self._kernel is not None:
            self._advance_compiled(qa, qb, crane)
            return
        m, d = self._model, self._data
        dt = self.dt
        n = self._substeps
        q, v = self._q, self._v
        fext = self._fext
        srv = self.servos
        cont = self.contacts
        contact_step = cont.step
        fk, aba, integrate = pin.forwardKinematics, pin.aba, pin.integrate
        world = pin.Convention.WORLD
        servo = self._servo_tick
        servo.start(qa, (qb - qa) / n, (qb - qa) / (n * dt), self._tau_ff)
        torque = servo.torque
        sat = servo.saturated
        tau = self._tau
        a = self._acc
        for k in range(1, n + 1):
            fk(m, d, q, v)
            contact_step()
            if crane is not None:
                fext[1] = self._crane_wrench(q, v, *crane)
            any_sat = torque(k, q, v)
            if any_sat or self._any_sat:
                if not np.array_equal(sat, self._sat):
                    self._arm[6:] = np.where(sat, 0.0, srv.armature)
                    m.armature = self._arm
                    self._sat = sat.copy()
                self._any_sat = any_sat
            a = aba(m, d, q, v, tau, fext, world)
            v = v + dt * a
            q = integrate(m, q, dt * v)
            if any_sat or self._sat_time_any:
                self._sat_time = (self._sat_time + dt) * sat
                self._sat_time_any = any_sat
            if cont.any_sliding:
                cont.add_slide(self._slide, dt)
        self._end_tick(a, q, v, crane is not None)

    def _advance_compiled(self, qa: np.ndarray, qb: np.ndarray, crane: tuple | None) -> None:
        """:meth:`_advance` with the contact and servo laws in the compiled step.

        The same operations as the loop on floats (to rounding), on fixed buffers: ``q`` and
        ``v`` are updated in place (copied out at the end of the tick), the kernel reads the
        wheels' placements and velocities from Pinocchio's data and writes the external
        forces and the torques where ABA reads them.
        """
        m, d = self._model, self._data
        dt = self.dt
        n = self._substeps
        q, v, dv = self._qb, self._vb, self._dv
        q[:] = self._q
        v[:] = self._v
        fext = self._fext
        srv = self.servos
        cont = self.contacts
        kern = self._kernel
        kstep = kern.step
        flags = kern.flags
        sat = kern.saturated
        fk, aba, integrate = pin.forwardKinematics, pin.aba, pin.integrate
        multiply = np.multiply
        world = pin.Convention.WORLD
        self._servo_tick.start(qa, (qb - qa) / n, (qb - qa) / (n * dt), self._tau_ff)
        buf = self._servo_buf
        last = buf.shape[0] - 1
        tau = self._tau
        a = self._acc
        for k in range(1, n + 1):
            fk(m, d, q, v)
            buf[last] = k
            kstep(cont)
            if crane is not None:
                fext[1] = self._crane_wrench(q, v, *crane)
            any_sat = flags[1] != 0.0
            if any_sat or self._any_sat:
                if not np.array_equal(sat, self._sat):
                    self._arm[6:] = np.where(sat, 0.0, srv.armature)
                    m.armature = self._arm
                    self._sat = sat != 0.0
                self._any_sat = any_sat
            a = aba(m, d, q, v, tau, fext, world)
            multiply(a, dt, out=dv)
            v += dv
            multiply(v, dt, out=dv)
            q[:] = integrate(m, q, dv)
            if any_sat or self._sat_time_any:
                self._sat_time = (self._sat_time + dt) * sat
                self._sat_time_any = any_sat
            if flags[2] != 0.0:
                cont.add_slide(self._slide, dt)
        self._end_tick(a, q.copy(), v.copy(), crane is not None)

    def _end_tick(self, a: np.ndarray, q: np.ndarray, v: np.ndarray, crane: bool) -> None:
        """The state after a tick's steps, the torques the servos applied over the last."""
        if crane:
            self._fext[1] = pin.Force.Zero()
        lim = self.servos.limit
        applied = self._tau[6:] - self._arm[6:] * a[6:]
        np.minimum(applied, lim, out=applied)
        self._tau_applied = np.maximum(applied, -lim, out=applied)
        self._acc = a
        self._q, self._v = q, v
        self._t += self._substeps * self.dt
        self._meas = None

    def _crane_wrench(
        self, q: np.ndarray, v: np.ndarray, p0: np.ndarray, r0: np.ndarray, strength: float
    ) -> pin.Force:
        """Spring-damper holding the chassis at ``(p0, r0)`` (local frame wrench)."""
        r = pin.Quaternion(q[3:7]).matrix()
        p = q[:3]
        k, c = 4e5 * strength, 4e4 * strength
        kr, cr = 4e5 * strength, 4e4 * strength
        f_world = -k * (p - p0) - c * (r @ v[:3])
        m_world = -kr * (r0 @ pin.log3(r0.T @ r)) - cr * (r @ v[3:6])
        return pin.Force(r.T @ f_world, r.T @ m_world)
