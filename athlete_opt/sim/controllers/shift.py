"""A chassis shift or small twist with every foot fixed on the ground."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.geometry import rot_z
from athlete_opt.sim.controllers.common import (
    interp,
    leg_ik,
    min_jerk,
    path_duration,
    sag_offset,
)
from athlete_opt.sim.controllers.controller import Controller

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Onboard

__all__ = ["ShiftController"]


class ShiftController(Controller):
    """Move the chassis by ``delta`` [m] (world) and turn it by ``dyaw`` [rad] about its centre.

    Every foot on the ground (in the weight distribution's contact set, or sensing more than
    ``touch_force``) stays fixed there (IK of each such leg along a minimum-jerk chassis path,
    with ``IK(T C0, p) = IK(C0, T^-1 p)`` for the world transform ``T``); lifted legs ride
    along unchanged.
    """

    def __init__(self, delta: np.ndarray, dyaw: float, settle: float, touch_force: float) -> None:
        super().__init__()
        self.delta = np.asarray(delta, dtype=float)
        self.dyaw = float(dyaw)
        self.settle = settle
        self.touch_force = touch_force
        self.expected_delta = self.delta.copy()
        self.expected_dyaw = self.dyaw

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        c0 = m.base.translation.copy()
        # the feet on the ground: the weight distribution's contact set (a lightly loaded foot
        # below touch_force is still on the ground and must stay put), or the force sensors
        on = sim.loads.contact if sim.load_distribution else np.zeros(6, dtype=bool)
        self.legs = [i for i in range(6) if on[i] or m.sensed[i] > self.touch_force]
        self.ref = sim.q_ref.copy()
        n = 25
        self.u = np.linspace(0.0, 1.0, n)
        self.paths = {}
        allq = []
        for leg in self.legs:
            p = m.feet[leg]
            rows = []
            for s in self.u:
                # IK(T(s) C0, p) = IK(C0, T(s)^-1 p) for T a yaw about c0 plus a translation
                local = c0 + rot_z(-self.dyaw * s) @ (p - c0 - self.delta * s)
                rows.append(local)
            pts = np.array(rows)
            near = self.ref[sim.servos.leg_slices[leg]]
            # sample by sample, each wrist solution next to the previous one (a batch against
            # the start alone flips the wrist by pi where the other solution gets closer)
            out = []
            for k, s in enumerate(self.u):
                o = leg_ik(sim, leg, m.base, pts[k : k + 1], m.headings[leg] - self.dyaw * s, near)
                out.append(o)
                if o[2][0]:
                    near = o[0][0]
            q = np.concatenate([o[0] for o in out])
            miss = np.concatenate([o[1] for o in out])
            ok = np.concatenate([o[2] for o in out])
            if not ok.all():
                k = int(np.argmin(ok))
                return (
                    f"chassis shift by {np.round(self.delta, 3).tolist()} m, yaw "
                    f"{math.degrees(self.dyaw):.1f} deg: leg {leg} cannot keep its foot at "
                    f"{np.round(p, 3).tolist()} m beyond {100 * self.u[k]:.0f} % of the path "
                    f"(miss {miss[k]:.3f} m)"
                )
            cols = sim.servos.leg_slices[leg]
            self.paths[leg] = (cols, q + sag_offset(self.ref[cols], q[0]))
            allq.append(q)
        vl = np.concatenate([sim.servos.vlim[sim.servos.leg_slices[leg]] for leg in self.legs])
        self.T = path_duration(np.concatenate(allq, axis=1), vl, 1.0) if allq else 1.0
        self.nominal_duration = self.T + self.settle
        return None

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        if t > self.nominal_duration + 1e-9:
            return None
        s = min_jerk(t / self.T)
        for cols, q in self.paths.values():
            self.ref[cols] = interp(self.u, q, s)
        return self.ref
