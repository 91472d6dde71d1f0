"""Placing the simulated robot in a stance and letting it settle under a fading crane."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.sim.bounds import describe_bounds, off_map
from athlete_opt.sim.controllers import leg_ik
from athlete_opt.sim.state import RobotState
from athlete_opt.stance import Stance

__all__ = ["StanceReset"]


class StanceReset:
    """:meth:`~athlete_opt.sim.simulator.Simulator.reset` and its helpers (a base of the simulator).

    Sets the state every other part reads (configuration, references, servo and fault state)
    and settles it with the simulator's tick (:meth:`_advance`) and tipping check.
    """

    def reset(self, stance: Stance) -> RobotState:
        """Place the robot in ``stance``, at rest, and let the contacts settle.

        The robot is put at the stance's configuration (wheels touching the ground at zero
        penetration) and held by a virtual crane on the chassis (a stiff spring-damper on its
        pose) for the first 35 % of ``limits.reset_settle``, while the contacts and servos
        settle; the crane then fades out linearly until 70 %, so the ground takes the weight
        gently. With ``limits.load_distribution`` the weight-distribution controller starts
        from the best force distribution of the stance (its feet that touch the ground) and
        runs from the moment the crane starts to let go; without it the loaded feet are then
        preloaded outward by ``limits.splay`` (until 90 %). The robot stands free for the
        rest. The clock then restarts at 0, the servo references are the stance's joint
        angles (plus the preload, without the weight-distribution controller) and the fault
        state is cleared. A stance that cannot stand (its centre of mass outside the support
        polygon) falls when the crane lets go: the next ``hold`` or command reports
        ``TIPPED``.

        Returns:
            The settled state.

        Raises:
            InvalidInput: ``stance`` is not a Stance of this robot, or a wheel is more than
                5 cm inside the terrain.
            OffMap: a wheel or the chassis of ``stance`` is not over the terrain map.
        """
        if not isinstance(stance, Stance):
            raise InvalidInput(f"reset needs a Stance, got {type(stance).__name__}")
        if stance.q.shape != (self._model.nq,):
            raise InvalidInput(f"stance.q has shape {stance.q.shape}, expected ({self._model.nq},)")
        q = np.array(stance.q, dtype=float)
        self.roll_shape = None
        pin.forwardKinematics(self._model, self._kdata, q)
        hom = np.array([self._kdata.oMi[j].homogeneous for j in self._wheel_jids])
        low = hom[:, :3, 3].copy()
        low[:, 2] -= self.wheel_radii
        pen = self.ground.height(low[:, 0], low[:, 1]) - low[:, 2]
        pts = np.vstack([low[:, :2], q[:2]])
        lost = off_map(self.terrain, pts)
        if lost.size:
            i = int(lost[0])
            what = f"wheel {i}" if i < 6 else "the chassis"
            raise OffMap(
                f"{what} of the stance, at {np.round(pts[i], 2).tolist()} m, "
                f"is off the terrain map ({describe_bounds(self.terrain)}): reset on a stance "
                "the map covers"
            )
        if np.max(pen) > 0.05:
            i = int(np.argmax(pen))
            raise InvalidInput(
                f"wheel {i} of the stance is {pen[i]:.3f} m inside the terrain; place the feet on "
                "the ground (robot.nominal_stance / Stance.from_feet with terrain heights)"
            )
        self._q = q
        self._v = np.zeros(self._model.nv)
        self._qref = np.clip(q[7:], self._ref_lo, self._ref_hi)
        self._tau[:] = 0.0
        self._acc = np.zeros(self._model.nv)
        self._tau_applied = np.zeros(self._model.nv - 6)
        self.loads.reset()
        self._arm = np.zeros(self._model.nv)
        self._arm[6:] = self.servos.armature
        self._model.armature = self._arm
        self._sat = np.zeros(self._model.nv - 6, dtype=bool)
        self._any_sat = False
        self._sat_time = np.zeros(self._model.nv - 6)
        self._sat_time_any = False
        self._slide = np.zeros(6)
        self.contacts.reset()
        for f in self._wheel_f:
            f.vector[:] = 0.0
        self.faults._reset()
        if self.limits.load_distribution:  # the feet of the stance that touch the ground
            self.loads.prime(q, stance.contacts & (pen > -0.02), stance.normals)
        self._tau_ff = self.loads.tau_ff
        self._t = 0.0
        self._meas = None
        self._tipped = False
        self._tip_reason = ""
        self._falling = 0.0
        self._ready = True
        p0 = q[:3].copy()
        r0 = pin.Quaternion(q[3:7]).matrix()
        n = max(1, int(round(self.limits.reset_settle / self.tick)))
        splayed = self._splayed_refs(stance)
        for k in range(n):
            strength = min(1.0, max(0.0, 2.0 - 2.85 * (k + 1) / n))  # 1 until 35 %, 0 at 70 %
            w = min(1.0, max(0.0, (k + 1 - 0.7 * n) / (0.2 * n)))  # preload from 70 to 90 %
            qb = (1.0 - w) * q[7:] + w * splayed
            np.clip(qb, self._ref_lo, self._ref_hi, out=qb)
            if strength < 1.0:
                self._update_feedforward()
            self._advance(self._qref, qb, (p0, r0, strength) if strength > 0 else None)
            self._qref = qb
            if strength < 0.5:
                why = self._tipping(k % self._tip_every == 0)
                if why is not None:  # an unstable stance: it fell when the crane let go
                    self._tipped = True
                    self._tip_reason = f"{why}, during reset"
                    break
        self._t = 0.0
        self._slide[:] = 0.0
        self._sat_time[:] = 0.0
        self._events = []
        self._meas = None
        return self.state()

    def _splayed_refs(self, stance: Stance) -> np.ndarray:
        """Joint references of ``stance`` with each contact foot ``limits.splay`` outward."""
        ref = stance.q[7:].copy()
        c = stance.chassis.translation
        if self._splay <= 0:
            return ref
        for i in range(6):
            if not stance.contacts[i]:
                continue
            r = stance.feet[i, :2] - c[:2]
            if np.linalg.norm(r) < 1e-6:
                continue
            tgt = stance.feet[i] + np.r_[self._splay * r / np.linalg.norm(r), 0.0]
            cols = self.servos.leg_slices[i]
            q, _, ok = leg_ik(self, i, stance.chassis, tgt, self._heading_of(stance, i), ref[cols])
            if ok[0]:
                ref[cols] = q[0]
        return ref

    def _heading_of(self, stance: Stance, leg: int) -> float:
        pin.forwardKinematics(self._model, self._kdata, stance.q)
        r = self._kdata.oMi[self._ankle_jids[leg]].rotation
        return math.atan2(r[1, 2], r[0, 2])
