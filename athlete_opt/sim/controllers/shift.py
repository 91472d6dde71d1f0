"""A chassis shift or small twist with every foot fixed on the ground."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.fork_ik import PATH_SAMPLES, planted_leg_path
from athlete_opt.sim.controllers.common import interp, min_jerk, path_duration, sag_offset
from athlete_opt.sim.controllers.controller import Controller

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Onboard

__all__ = ["ShiftController"]


class ShiftController(Controller):
    """Move the chassis by ``delta`` [m] (world) and turn it by ``dyaw`` [rad] about its centre.

    Every foot on the ground (in the weight distribution's contact set, or sensing more than
    ``touch_force``) stays fixed there, its wheel as it stands
    (:func:`~athlete_opt.fork_ik.planted_leg_path`: the IK that keeps the measured fork frame,
    along a minimum-jerk chassis path); lifted legs ride along unchanged.

    After :meth:`start`: ``legs`` (the planted legs), ``u`` ``(K,)`` (the path samples),
    ``joint_paths`` ``{leg: (K, 6)}`` (their IK along the path, ``s = 0`` the measured joint
    angles) and ``paths`` ``{leg: (columns, (K, 6))}`` (the references: the IK plus the delta
    IK's sag offset).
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
        # the feet on the ground: the weight distribution's contact set (a lightly loaded foot
        # below touch_force is still on the ground and must stay put), or the force sensors
        on = sim.loads.contact if sim.load_distribution else np.zeros(6, dtype=bool)
        self.legs = [i for i in range(6) if on[i] or m.sensed[i] > self.touch_force]
        self.ref = sim.q_ref.copy()
        self.u = np.linspace(0.0, 1.0, PATH_SAMPLES)
        self.paths = {}
        self.joint_paths = {}
        allq = []
        q_meas = sim.q
        for leg in self.legs:
            q_leg = q_meas[sim.robot.q_indices(leg)]
            q, miss, ok = planted_leg_path(
                sim.robot, leg, m.base, q_leg, self.delta, self.dyaw, self.u
            )
            if not ok.all():
                k = int(np.argmin(ok))
                p = m.feet[leg]
                return (
                    f"chassis shift by {np.round(self.delta, 3).tolist()} m, yaw "
                    f"{math.degrees(self.dyaw):.1f} deg: leg {leg} cannot keep its foot at "
                    f"{np.round(p, 3).tolist()} m at {100 * self.u[k]:.0f} % of the "
                    f"path (miss {miss[k]:.3f} m)"
                )
            cols = sim.servos.leg_slices[leg]
            self.joint_paths[leg] = q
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
