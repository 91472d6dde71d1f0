"""Tracking a planned joint-space move (the C-space planners' output)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.sim.controllers.common import (
    interp,
    leg_ik,
    min_jerk,
    path_duration,
    sag_offset,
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
    does not start at the current references (it was planned from the planner's stance, the
    robot stands where it measured), the raised feet (below) lift straight up from where they
    stand and join the move in the air, else a minimum-jerk transition to its first sample is
    prepended (:meth:`_start_gap`). Ends with a settle period at the last sample.

    With the weight-distribution controller (``unload`` given) a listed leg goes through the
    phases of a :class:`StepController`'s foot:

    * *unload*: with at least three loaded legs not in the move (so the base stays put), a
      listed leg that is on the ground and whose foot the move raises by more than 2 cm is
      marked (``loads.unload``: its desired force is zero) before anything moves; the
      move starts when those feet are unloaded (or the wait is over).
    * *lift*: when the lift starts (after a transition on the ground) the leg is marked as lifting
      (:meth:`LoadDistributor.lift`: its correction fades out) and released
      (:meth:`LoadDistributor.release`: it leaves the contact set, whatever its drifted force
      sensor reads, until its touch-down above ``touch_force``) once its foot is 2 cm up and
      ``release_delay`` s have passed (the correction has faded: the ground legs' feedforward
      stays continuous).
    * *load*: a listed leg whose foot the move lowers by more than 2 cm at its end (it puts
      the foot down: the raised legs, and a foot that starts in the air) is, after the last
      sample, lowered along the vertical at ``seek_speed`` until the weight distribution has
      it in its contact set (at most ``seek_depth``: a drifted sensor that reads low, a ground
      lower than the plan's map), then loaded by force -- the reference following the foot
      down as the ground compresses -- until its sensor reads ``load_fraction`` of its
      desired force (or the unload wait is over). A foot left in the air by the move would
      otherwise carry nothing of the next command's load.

    A listed leg whose foot the move raises is *guarded*: once it is off the ground, a sensed
    force above ``bump_factor * touch_force`` while the planned foot is still more than
    ``bump_clearance`` above its planned end height (forward kinematics of the references,
    base fixed) means the swing struck terrain the plan did not know about; the move stops
    there, holding, with ``TRACKING_ERROR`` (a real leg's collision stop) instead of pushing the
    foot on into the obstacle until a standing leg saturates. Without the weight distribution,
    a guarded foot the move puts down that ends it without carrying ``seek_load *
    touch_force`` (the ground is lower than the plan's map, or the foot only grazes it) is
    lowered along the vertical at ``seek_speed`` until it does, at most ``seek_depth`` (a
    guarded move to contact). The settle period starts after the landing and holds where it
    left the feet.
    """

    bump_factor = 1.5
    bump_clearance = 0.05
    seek_speed = 0.05
    seek_depth = 0.10
    seek_load = 2.0
    release_delay = 1.0
    clear_height = 0.05
    load_fraction = 0.9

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
        self.q_start = q0
        self.seeking: dict[int, tuple[str, np.ndarray, float]] | None = None
        self.t_seek_end: float | None = None
        self.t_shift: float | None = 0.0
        self.raised: dict[int, float] = {}  # marked leg -> its foot height at the start
        self.lifted: dict[int, float] = {}  # marked leg -> move time of its lift mark
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        self._guard(sim, m)
        # the legs whose feet the move puts down (at its end: loaded, or sought if guarded)
        self.placing = [leg for leg in cmd.legs if self._drop(leg) > 0.02]
        holding = [i for i in range(6) if i not in cmd.legs and m.sensed[i] > self.touch]
        if self.unload is not None and len(holding) >= 3:  # the base stays where it is
            for leg in cmd.legs:
                if m.sensed[leg] > self.unload[0] and self._rise(leg) > 0.02:
                    self.raised[leg] = float(m.feet[leg, 2])
                    sim.loads.unload.add(leg)
        self._start_gap(sim, gap, m)
        self.nominal_duration = self.t0 + cmd.duration + self.settle
        if self.raised:
            self.t_shift = None
            self.nominal_duration += self.unload[1]
        return None

    def _start_gap(self, sim: Onboard, gap: np.ndarray, m: Measurement) -> None:
        """How the move joins the references it starts from: lifted into it, or a transition.

        Where the move lifts every listed leg from the ground (all raised) and does not start
        at the references, the feet lift first, straight up ``clear_height`` from where they
        stand (the IK from the measured chassis, the references' sag offset blended out as a
        step does), then a minimum-jerk joint transition in the air joins the first sample at
        which the plan has every foot ``clear_height`` up, and the move goes on from there:
        a foot is not dragged on the ground to where the plan (made from the planner's
        stance) put it. Otherwise (or where that lift is out of reach) a minimum-jerk
        transition to the first sample is prepended.
        """
        cmd = self.cmd
        self.t0 = 0.0
        self.t_skip = 0.0
        self.pre: tuple[np.ndarray, float] | None = None
        if gap.max() <= 1e-3:
            return
        vlim = sim.servos.vlim[self.cols]
        if self.raised and all(leg in self.raised for leg in cmd.legs):
            k = self._clear_sample()
            pts = np.linspace(0.0, self.clear_height, 6)
            path = np.empty((len(pts), len(self.cols)))
            ok = k is not None
            for n, leg in enumerate(cmd.legs if ok else ()):
                cols = slice(6 * n, 6 * n + 6)
                up = m.feet[leg] + np.outer(pts, [0.0, 0.0, 1.0])
                q, _, fine = leg_ik(sim, leg, m.base, up, m.headings[leg], self.q_start[cols])
                q = q + np.outer(
                    np.linspace(1.0, 0.0, len(pts)), sag_offset(self.q_start[cols], q[0])
                )
                # the lift starts at the references (no jump: not another IK branch)
                ok = bool(np.all(fine)) and float(np.abs(q[0] - self.q_start[cols]).max()) < 0.05
                if not ok:
                    break
                path[:, cols] = q
            if ok:
                t_lift = path_duration(path, vlim, 1.0)
                t_join = path_duration(np.stack([path[-1], cmd.q[k]]), vlim, 0.3)
                self.pre = (path, t_lift)
                self.t0 = t_lift + t_join
                self.t_skip = float(cmd.t[k])
                self._k_join = k
                sim.event(
                    f"start {gap.max():.3f} rad off the first sample: lift {self.clear_height:.2f}"
                    f" m ({t_lift:.2f} s), join sample {k} in the air ({t_join:.2f} s)"
                )
                return
        self.t0 = path_duration(np.stack([self.q_start, cmd.q[0]]), vlim, 0.3)
        sim.event(f"transition of {gap.max():.3f} rad to the first sample ({self.t0:.2f} s)")

    def _clear_sample(self) -> int | None:
        """First sample with every listed foot ``clear_height`` above its start, before its top."""
        n = len(self.cmd.t)
        ok = np.ones(n, dtype=bool)
        for leg in self.cmd.legs:
            _, z = self.heights[leg]
            rise = z - z[0] >= self.clear_height
            rise[int(np.argmax(z)) + 1 :] = False
            ok &= rise
        k = np.flatnonzero(ok)
        return int(k[0]) if k.size else None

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
        """Put down and load the feet the move placed; False once every one is done.

        Per foot: ``("probe", p0, ts)`` lowers it from ``p0`` (from time ``ts``) until it
        touches (``"load"``: the weight distribution has it in its contact set) or gives up;
        ``("load", p0, ts)`` follows the foot down as the ground compresses until it carries
        ``load_fraction`` of its desired force or the unload wait is over. Without the weight
        distribution a guarded foot is lowered until its sensor reads ``seek_load *
        touch_force`` (``"seek"``).
        """
        m = sim.measure()
        if self.seeking is None:
            self._end_lifts(sim, m)
            self.seeking = {}
            for leg in self.placing:
                if self.unload is None:  # no weight distribution: pressed by position
                    if leg in self.guarded and m.sensed[leg] < self.seek_load * self.touch:
                        self.seeking[leg] = ("seek", m.feet[leg].copy(), t)
                elif sim.loads.contact[leg]:
                    self.seeking[leg] = ("load", self._ref_foot(sim, leg), t)
                else:
                    self.seeking[leg] = ("probe", m.feet[leg].copy(), t)
            if any(p[0] != "load" for p in self.seeking.values()):
                self.nominal_duration += self.seek_depth / self.seek_speed
            if self.unload is not None and self.placing:
                self.nominal_duration += self.unload[1]
        for leg, (phase, p0, ts) in list(self.seeking.items()):
            if phase == "load":
                want = self._loaded(sim, leg)
                if want is not None or t - ts >= self.unload[1]:
                    sim.event(f"leg {leg} loaded: {m.sensed[leg]:.0f} N")
                    del self.seeking[leg]
                    continue
                if m.feet[leg, 2] >= p0[2]:
                    continue  # the reference holds
                p = m.feet[leg].copy()  # follow the foot down as the ground compresses
                self.seeking[leg] = (phase, p, ts)
            else:
                dz = self.seek_speed * (t - ts)
                if phase == "seek":
                    found = m.sensed[leg] > self.seek_load * self.touch
                else:
                    found = bool(sim.loads.contact[leg])
                if found or dz > self.seek_depth:
                    sim.event(
                        f"leg {leg} {'touched' if found else 'found no ground'} "
                        f"{dz:.3f} m below its planned end"
                    )
                    if found and phase == "probe":
                        self.seeking[leg] = ("load", self._ref_foot(sim, leg), t)
                    else:
                        del self.seeking[leg]
                    continue
                p = p0 - np.array([0.0, 0.0, dz])
            cols = sim.servos.leg_slices[leg]
            q, _, ok = leg_ik(sim, leg, m.base, p, m.headings[leg], self.ref[cols])
            if ok[0]:
                self.ref[cols] = q[0]
        if self.seeking:
            return True
        self.t_seek_end = t
        return False

    def _ref_foot(self, sim: Onboard, leg: int) -> np.ndarray:
        """Where the references put ``leg``'s foot [m] (forward kinematics, measured base)."""
        q = sim.q.copy()
        q[sim.robot.q_indices(leg)] = self.ref[sim.servos.leg_slices[leg]]
        return np.asarray(sim.robot.foot_position(q, leg), dtype=float)

    def _loaded(self, sim: Onboard, leg: int) -> float | None:
        """The sensed force [N] of ``leg`` once it carries its share, else None."""
        loads = sim.loads
        if leg not in loads.support:
            return None
        f = sim.sensed(leg)
        return f if f >= self.load_fraction * float(loads.desired[leg, 2]) else None

    def _lift_marks(self, sim: Onboard, t: float) -> None:
        """Mark the raised legs as lifting at the move's start; release them once up."""
        feet = None
        for leg, z0 in list(self.raised.items()):
            if leg not in self.lifted:
                sim.loads.lift(leg)
                self.lifted[leg] = t
                continue
            if t - self.lifted[leg] < self.release_delay:
                continue
            if feet is None:
                feet = sim.measure().feet
            if feet[leg, 2] > z0 + 0.02:
                sim.loads.release(leg)
                del self.raised[leg]

    def _end_lifts(self, sim: Onboard, m: Measurement) -> None:
        """Clear the marks still set at the move's end: released if up, on the ground if not."""
        for leg, z0 in self.raised.items():
            if m.feet[leg, 2] > z0 + 0.02:
                sim.loads.release(leg)
            else:
                sim.loads.unload.discard(leg)
        self.raised.clear()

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

    def _drop(self, leg: int) -> float:
        """How far [m] ``leg``'s foot comes down from its highest point to the move's end."""
        now, z = self.heights[leg]
        return max(float(z.max()), now) - float(z[-1])

    def _before(self, t: float) -> np.ndarray:
        """The listed legs' references at time ``t`` before the move joins its samples."""
        if self.pre is None:  # transition on the ground
            s = min_jerk(t / self.t0)
            return (1.0 - s) * self.q_start + s * self.cmd.q[0]
        path, t_lift = self.pre
        if t < t_lift:
            return interp(np.linspace(0.0, 1.0, len(path)), path, min_jerk(t / t_lift))
        s = min_jerk((t - t_lift) / (self.t0 - t_lift))
        return (1.0 - s) * path[-1] + s * self.cmd.q[int(self._k_join)]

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
        t = t - self.t_shift
        t_end = self.t0 + self.cmd.duration - self.t_skip
        if self.raised and t >= (0.0 if self.pre is not None else self.t0):
            self._lift_marks(sim, t)
        if t > t_end and self.placing and self.t_seek_end is None:
            if self._seek(sim, t):
                return self.ref
        if t > (self.t_seek_end or t_end) + self.settle + 1e-9:
            return None
        tm = t - self.t0 + self.t_skip  # the move's own time
        if t >= self.t0 and self._bumped(sim, tm):
            sim.event(self.finish(sim)[1])
            return None
        if t < self.t0:
            self.ref[self.cols] = self._before(t)
        elif t <= t_end or self.seeking is None:
            self.ref[self.cols] = self._sample(tm)
        # else: the settle holds where the landing left the feet (the samples' end would lift
        # a foot lowered to the ground back off it)
        return self.ref
