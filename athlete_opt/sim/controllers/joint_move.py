"""Tracking a planned joint-space move (the C-space planners' output)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.sim.controllers.common import (
    leg_ik,
    min_jerk,
    path_duration,
)
from athlete_opt.sim.controllers.controller import Controller
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.commands import JointMove
    from athlete_opt.sim.onboard import Measurement, Onboard

__all__ = ["JointMoveController"]


class JointMoveController(Controller):
    """Track a :class:`~athlete_opt.commands.JointMove`; legs not listed hold.

    Between samples: cubic Hermite if the move has velocities, linear otherwise. If the move
    does not start at the current references, a minimum-jerk transition to its first sample is
    prepended. Ends with a settle period at the last sample. With the weight-distribution
    controller (``unload`` given) and at least three loaded legs not in the move (so the base
    stays put), a listed leg that is on the ground and whose foot the move raises by more than
    2 cm is unloaded first (weight shift, as :class:`StepController`); the
    move starts when those feet are unloaded (or the wait is over), and the mark is cleared
    once the foot is 2 cm up.

    A listed leg whose foot the move raises is *guarded*: once it is off the ground, a sensed
    force above ``bump_factor * touch_force`` while the planned foot is still more than
    ``bump_clearance`` above its planned end height (forward kinematics of the references,
    base fixed) means the swing struck terrain the plan did not know about; the move stops
    there, holding, with ``TRACKING_ERROR`` (a real leg's collision stop) instead of pushing the
    foot on into the obstacle until a standing leg saturates. A guarded foot that ends the
    move without carrying ``seek_load * touch_force`` (the ground is lower than the plan's
    map, or the foot only grazes it) is lowered along the vertical at ``seek_speed`` until it
    does, at most ``seek_depth`` (a guarded move to contact), so the weight distribution counts
    it and loads it; the settle period starts after that.
    """

    bump_factor = 1.5
    bump_clearance = 0.05
    seek_speed = 0.05
    seek_depth = 0.10
    seek_load = 2.0

    def __init__(
        self,
        cmd: JointMove,
        settle: float,
        unload: tuple[float, float] | None = None,
        touch_force: float = 300.0,
    ) -> None:
        super().__init__()
        self.cmd = cmd
        self.settle = settle
        self.unload = unload
        self.touch = touch_force

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        cmd = self.cmd
        self.cols = np.concatenate([sim.servos.leg_slices[leg] for leg in cmd.legs])
        self.ref = sim.q_ref.copy()
        q0 = self.ref[self.cols]
        gap = np.abs(cmd.q[0] - q0)
        self.t0 = 0.0
        if gap.max() > 1e-3:
            self.t0 = path_duration(np.stack([q0, cmd.q[0]]), sim.servos.vlim[self.cols], 0.3)
            sim.event(f"transition of {gap.max():.3f} rad to the first sample ({self.t0:.2f} s)")
        self.q_start = q0
        self.nominal_duration = self.t0 + cmd.duration + self.settle
        self.seeking: dict[int, tuple[np.ndarray, float]] | None = None
        self.t_seek_end: float | None = None
        self.t_shift: float | None = 0.0
        self.raised: dict[int, float] = {}
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        self._guard(sim, m)
        holding = [i for i in range(6) if i not in cmd.legs and m.sensed[i] > self.touch]
        if self.unload is not None and len(holding) >= 3:  # the base stays where it is
            for leg in cmd.legs:
                if m.sensed[leg] > self.unload[0] and self._rise(leg) > 0.02:
                    self.raised[leg] = float(m.feet[leg, 2])
                    sim.loads.unload.add(leg)
            if self.raised:
                self.t_shift = None
                self.nominal_duration += self.unload[1]
        return None

    def _guard(self, sim: Onboard, m: Measurement) -> None:
        """Per raised leg: the samples where the planned foot is above its end height."""
        self.guarded: dict[int, np.ndarray] = {}  # leg -> bool per sample
        self.airborne: set[int] = set()
        self.bump: tuple[int, np.ndarray, float] | None = None
        self.z0: dict[int, float] = {}  # foot height at the start
        # per listed leg: the foot height now and at every sample (forward kinematics, base
        # fixed)
        self.heights: dict[int, tuple[float, np.ndarray]] = {}
        q = sim.q.copy()
        for k, leg in enumerate(self.cmd.legs):
            qi = sim.robot.q_indices(leg)
            now = float(sim.robot.foot_position(q, leg)[2])
            z = np.empty(len(self.cmd.q))
            for j, row in enumerate(self.cmd.q[:, 6 * k : 6 * k + 6]):
                q[qi] = row
                z[j] = sim.robot.foot_position(q, leg)[2]
            q[qi] = sim.q[qi]
            self.heights[leg] = (now, z)
            if m.sensed[leg] <= self.touch:
                continue  # a leg already in the air: nothing to tell a bump from
            if z.max() - z[0] > 0.02:
                self.guarded[leg] = z - z[-1] > self.bump_clearance
                self.z0[leg] = float(m.feet[leg, 2])

    def _seek(self, sim: Onboard, t: float) -> bool:
        """Lower the guarded feet that did not touch; False once every one touched or gave up."""
        m = sim.measure()
        if self.seeking is None:
            light = [leg for leg in self.guarded if m.sensed[leg] < self.seek_load * self.touch]
            self.seeking = {leg: (m.feet[leg].copy(), t) for leg in light}
            self.nominal_duration += self.seek_depth / self.seek_speed
        for leg, (p0, ts) in list(self.seeking.items()):
            dz = self.seek_speed * (t - ts)
            found = m.sensed[leg] > self.seek_load * self.touch
            if found or dz > self.seek_depth:
                sim.event(
                    f"leg {leg} {'touched' if found else 'found no ground'} "
                    f"{dz:.3f} m below its planned end"
                )
                del self.seeking[leg]
                continue
            cols = sim.servos.leg_slices[leg]
            q, _, ok = leg_ik(
                sim, leg, m.base, p0 - np.array([0.0, 0.0, dz]), m.headings[leg], self.ref[cols]
            )
            if ok[0]:
                self.ref[cols] = q[0]
        if self.seeking:
            return True
        self.t_seek_end = t
        return False

    def _bumped(self, sim: Onboard, tm: float) -> bool:
        """Whether a guarded swing struck the terrain at move time ``tm``."""
        if not self.guarded:
            return False
        m = sim.measure()
        k = int(np.clip(np.searchsorted(self.cmd.t, tm, side="right") - 1, 0, len(self.cmd.t) - 1))
        for leg, above in self.guarded.items():
            if leg not in self.airborne:
                if m.feet[leg, 2] > self.z0[leg] + 0.02 and m.sensed[leg] < self.touch:
                    self.airborne.add(leg)
                continue
            # still above the end at this sample and the next, and pressing on something
            if above[k : k + 2].all() and m.sensed[leg] > self.bump_factor * self.touch:
                self.bump = (leg, m.feet[leg].copy(), float(m.sensed[leg]))
                return True
        return False

    def finish(self, sim: Onboard) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        if self.bump is None:
            return None
        leg, p, f = self.bump
        return (
            Status.TRACKING_ERROR,
            f"leg {leg} struck the terrain at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m during its "
            f"swing ({f:.0f} N sensed): the terrain there is higher than the plan's map; "
            "the move stopped with the foot on it",
        )

    def _rise(self, leg: int) -> float:
        """Highest rise [m] of ``leg``'s foot along the move (forward kinematics, base fixed)."""
        now, z = self.heights[leg]
        return max(float(z.max()), now) - now

    def _sample(self, t: float) -> np.ndarray:
        cmd = self.cmd
        tt, qq = cmd.t, cmd.q
        if t >= tt[-1]:
            return qq[-1]
        k = int(np.searchsorted(tt, t, side="right")) - 1
        h = tt[k + 1] - tt[k]
        s = (t - tt[k]) / h
        if cmd.v is None:
            return (1.0 - s) * qq[k] + s * qq[k + 1]
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        return h00 * qq[k] + h10 * h * cmd.v[k] + h01 * qq[k + 1] + h11 * h * cmd.v[k + 1]

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        if self.t_shift is None:  # the weight shift before the move
            m = sim.measure()
            light = all(m.sensed[leg] < self.unload[0] for leg in self.raised)
            if not light and t < self.unload[1]:
                return self.ref
            sim.event(
                f"leg(s) {sorted(self.raised)} unloaded to "
                f"{', '.join(f'{m.sensed[leg]:.0f}' for leg in self.raised)} N in {t:.2f} s"
            )
            self.t_shift = t
            self.nominal_duration += t - self.unload[1]
        if self.raised:
            feet = sim.measure().feet
            for leg, z0 in list(self.raised.items()):
                if feet[leg, 2] > z0 + 0.02:
                    sim.loads.unload.discard(leg)
                    del self.raised[leg]
        t = t - self.t_shift
        t_end = self.t0 + self.cmd.duration
        if t > t_end and self.guarded and self.t_seek_end is None:
            if self._seek(sim, t):
                return self.ref
        if t > (self.t_seek_end or t_end) + self.settle + 1e-9:
            return None
        if t >= self.t0 and self._bumped(sim, t - self.t0):
            sim.event(self.finish(sim)[1])
            return None
        if t < self.t0:
            s = min_jerk(t / self.t0)
            self.ref[self.cols] = (1.0 - s) * self.q_start + s * self.cmd.q[0]
        else:
            self.ref[self.cols] = self._sample(t - self.t0)
        return self.ref
