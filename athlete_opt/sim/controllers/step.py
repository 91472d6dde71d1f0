"""One leg's step: weight shift, lift, swing, put down with touch-down detection, load."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.robot import LEG_JOINTS
from athlete_opt.sim.controllers.common import (
    desired_loads,
    hip_levers,
    interp,
    leg_ik,
    min_jerk,
    path_duration,
    sag_offset,
)
from athlete_opt.sim.controllers.controller import Controller
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Onboard

__all__ = ["StepController"]

_MAX_JUMP = math.pi
"""Largest joint change [rad] between two samples of a step's path: a wrist near its
singularity may turn fast (up to pi: :func:`path_duration` gives it the time), a joint that
turns more has come back from the IK at the other end of its +-pi range (a 2 pi wrap)."""


def _wrapped_joint(path: np.ndarray) -> tuple[int, float] | None:
    """The joint and the jump [rad] where ``path (K, 6)`` jumps more than ``_MAX_JUMP``."""
    if len(path) < 2:
        return None
    jump = np.abs(np.diff(path, axis=0)).max(axis=0)
    j = int(np.argmax(jump))
    return (j, float(jump[j])) if jump[j] > _MAX_JUMP else None


class StepController(Controller):
    """Lift a foot vertically, move it over, put it down with touch-down detection and loading.

    Phases: with the weight-distribution controller, *unload* first (weight shift: the leg's
    desired force is zero, the foot's reference rises ``k_unload`` m/(N s) times the sensed
    force, until the sensor reads less than the unload force or the wait is over); *lift* the
    foot straight up to ``max(start z, target z) + lift_height``; optional
    *pause* (``on_apex`` is called then: Recalibrate re-zeroes the force sensor there); *swing*
    horizontally over the target; *descend* to the target height (re-planned from the chassis
    pose measured at the end of the swing, so chassis sway during the swing is compensated);
    *probe* further down at 4 cm/s until the force sensor reads ``touch_force`` (touch-down; if
    the ground is not found within ``search_depth`` the step fails with ``TRACKING_ERROR``); *load*:
    with the weight-distribution controller the foot joins its support set and is loaded by
    force (the reference only follows the foot down as the ground compresses) until it carries
    ``load_fraction`` of its desired force (or the unload wait is over); without it, keep
    pressing at 3 cm/s until the leg carries ``load_fraction`` of its share of the weight
    (:func:`desired_loads`, at most 6 cm past touch-down), the reference moving ``splay``
    outward (radially from the chassis centre) over the first 2 cm: friction holds the foot,
    so this is a tangential preload -- the ground pushes the foot inward, which unloads the
    hip pitch joints as the torque-optimal force distribution does; *settle*.
    """

    k_unload = 2.0e-5

    def __init__(
        self,
        leg: int,
        target: np.ndarray | None,
        lift_height: float,
        settle: float,
        touch_force: float,
        search_depth: float = 0.12,
        pause: float = 0.0,
        on_apex: object = None,
        load_fraction: float = 0.9,
        splay: float = 0.0,
        unload: tuple[float, float] | None = None,
    ) -> None:
        super().__init__()
        self.leg = leg
        self.unload = unload
        self.target = None if target is None else np.asarray(target, dtype=float)
        self.lift = float(lift_height)
        self.settle = settle
        self.touch_force = touch_force
        self.search = search_depth
        self.pause = pause
        self.on_apex = on_apex
        self.load_fraction = load_fraction
        self.splay = float(splay)
        self.q_splay = None
        self.nominal_duration = 4.0 + self.pause + self.settle  # estimate until start()

    def _ik(self, sim: Onboard, chassis: pin.SE3, pts: np.ndarray) -> tuple[np.ndarray, bool]:
        q, _, ok = leg_ik(sim, self.leg, chassis, pts, self.heading, self.near)
        return q, bool(np.all(ok))

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        sim.roll_shape = None  # the stance changes shape
        m = sim.measure()
        leg = self.leg
        p0 = m.feet[leg].copy()
        tgt = p0.copy() if self.target is None else self.target
        self.tgt = tgt
        self.heading = float(m.headings[leg])
        self.chassis = m.base
        self.near = sim.q_ref[sim.servos.leg_slices[leg]]
        zc = max(p0[2], tgt[2]) + self.lift
        n = 12
        lift_pts = np.linspace(p0, [p0[0], p0[1], zc], n)
        q_lift, ok1 = self._ik(sim, m.base, lift_pts)
        dxy = float(np.hypot(*(tgt[:2] - p0[:2])))
        swing_pts = np.linspace(
            [p0[0], p0[1], zc], [tgt[0], tgt[1], zc], max(2, int(dxy / 0.05) + 2)
        )
        q_swing, ok2 = self._ik(sim, m.base, swing_pts)
        down_pts = np.linspace([tgt[0], tgt[1], zc], tgt, n)
        q_down, ok3 = self._ik(sim, m.base, down_pts)
        if not (ok1 and ok2 and ok3):
            return (
                f"step of leg {leg} from {np.round(p0, 3).tolist()} to "
                f"{np.round(tgt, 3).tolist()} m with lift {self.lift:.2f} m is out of the leg's "
                "reach (or joint limits) from the measured chassis pose"
            )
        wrap = _wrapped_joint(np.vstack([q_lift, q_swing, q_down]))
        if wrap is not None:
            # a +-pi wrist joint that the path takes past its limit comes back from the IK at
            # the other end of its range: the path jumps ~2 pi between two samples (base camp
            # seed 5: leg 4's knee roll, a 1125 s swing), which no servo can follow
            return (
                f"step of leg {leg} from {np.round(p0, 3).tolist()} to "
                f"{np.round(tgt, 3).tolist()} m takes leg{leg}_{LEG_JOINTS[wrap[0]]} past its "
                f"joint limit on the way (a {wrap[1]:.2f} rad jump between two samples of its "
                "path): out of the leg's joint limits from the measured chassis pose"
            )
        cols = sim.servos.leg_slices[leg]
        self.cols = cols
        self.vlim = sim.servos.vlim[cols]
        self.ref = sim.q_ref.copy()
        self.offset = sag_offset(self.ref[cols], q_lift[0])
        self.q_lift = q_lift
        self.u_lift = np.linspace(0.0, 1.0, n)
        self.T_lift = path_duration(q_lift, self.vlim, 1.0)
        self.q_swing = q_swing
        self.u_swing = np.linspace(0.0, 1.0, len(q_swing))
        self.T_swing = path_duration(q_swing, self.vlim, 0.5) if dxy > 1e-3 else 0.0
        self.zc = zc
        self.phase = "lift"
        self.t_phase = 0.0
        self.nominal_duration = self.T_lift + self.pause + self.T_swing + 2.0 * self.T_lift + 2.5
        self.nominal_duration += self.settle
        self.dq_unload = np.zeros(6)
        self.dz_unload = 0.0
        if self.unload is not None and m.sensed[leg] > self.unload[0]:
            # shift the weight off the foot before lifting it
            sim.loads.unload.add(leg)
            self.phase = "unload"
            self.nominal_duration += self.unload[1]
            self.z_grid_unload = np.linspace(0.0, 0.05, 6)
            self.q_unload, _ = self._ik(sim, m.base, p0 + np.outer(self.z_grid_unload, [0, 0, 1]))
        return None

    def _plan_descent(self, sim: Onboard) -> None:
        m = sim.measure()
        tgt = self.tgt
        z_end = tgt[2] - self.search
        self.z_grid = np.linspace(self.zc, z_end, max(8, int((self.zc - z_end) / 0.02) + 1))
        pts = np.column_stack(
            [np.full_like(self.z_grid, tgt[0]), np.full_like(self.z_grid, tgt[1]), self.z_grid]
        )
        near = self.ref[self.cols]
        self.chassis_descent = m.base
        q, _, ok = leg_ik(sim, self.leg, m.base, pts, self.heading, near)
        if not ok[: int(np.searchsorted(-self.z_grid, -tgt[2])) + 1].all():
            self.chassis_descent = self.chassis
            q, _, ok = leg_ik(sim, self.leg, self.chassis, pts, self.heading, near)
        last = int(np.argmin(ok)) if not ok.all() else len(ok)
        self.z_grid, self.q_down = self.z_grid[: max(last, 2)], q[: max(last, 2)]
        self.T_down = path_duration(self.q_down[self.z_grid >= tgt[2] - 1e-9], self.vlim, 0.8)

    def _q_at_z(self, z: float) -> np.ndarray:
        return interp(-self.z_grid, self.q_down, -z)

    def _goto(self, phase: str, t: float) -> None:
        self.phase = phase
        self.t_phase = t

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        tau = t - self.t_phase
        cols = self.cols
        if self.phase == "unload":
            f = sim.sensed(self.leg)
            # admittance: the reference rises with the remaining load, which unloads a leg the
            # servos hold stiffly (near-stretched) faster than the torque feedforward can
            self.dz_unload = min(0.05, self.dz_unload + self.k_unload * max(f, 0.0) * sim.tick)
            lifted = interp(self.z_grid_unload, self.q_unload, self.dz_unload)
            self.dq_unload = lifted - self.q_lift[0]
            self.ref[cols] = self.q_lift[0] + self.offset + self.dq_unload
            if f < self.unload[0] or tau >= self.unload[1]:
                sim.event(f"leg {self.leg} unloaded to {f:.0f} N in {tau:.2f} s")
                sim.loads.lift(self.leg)
                self._goto("lift", t)
                tau = 0.0
        if self.phase == "lift":
            s = min_jerk(tau / self.T_lift)
            self.ref[cols] = interp(self.u_lift, self.q_lift, s) + (1.0 - s) * (
                self.offset + self.dq_unload
            )
            if tau >= self.T_lift:
                if self.leg in sim.loads.unload:
                    sim.loads.release(self.leg)
                self._goto("pause" if self.pause > 0 else "swing", t)
                if self.on_apex is not None and self.pause <= 0:
                    self.on_apex(self.leg)
        elif self.phase == "pause":
            if tau >= self.pause:
                if self.on_apex is not None:
                    self.on_apex(self.leg)
                self._goto("swing", t)
        elif self.phase == "swing":
            if self.T_swing > 0:
                s = min_jerk(tau / self.T_swing)
                self.ref[cols] = interp(self.u_swing, self.q_swing, s)
            if tau >= self.T_swing:
                self._plan_descent(sim)
                self.ref_swing_end = self.ref[cols].copy()
                self._goto("descend", t)
        elif self.phase == "descend":
            s = min_jerk(tau / self.T_down)
            self.z = self.zc + s * (self.tgt[2] - self.zc)
            q = self._q_at_z(self.z)
            # blend out the difference between the swing's and the re-planned descent's start
            self.ref[cols] = q + (1.0 - s) * (self.ref_swing_end - self.q_down[0])
            if sim.sensed(self.leg) > self.touch_force:
                self._touch(sim, t)
            elif tau >= self.T_down:
                self._goto("probe", t)
        elif self.phase == "load" and self.unload is not None:
            # the weight-distribution controller loads the foot (force feedback); the
            # reference follows the foot down as the ground compresses (no position preload),
            # until the foot carries load_fraction of its desired force
            self.z = max(
                float(self.z_grid[-1]), min(self.z, float(sim.measure().feet[self.leg, 2]))
            )
            self.ref[cols] = self._q_at_z(self.z)
            f = sim.sensed(self.leg)
            loads = sim.loads
            want = float(loads.desired[self.leg, 2]) if self.leg in loads.support else math.inf
            if f >= self.load_fraction * want or tau >= self.unload[1]:
                sim.event(f"leg {self.leg} loaded: {f:.0f} N")
                self._goto("settle", t)
        elif self.phase in ("probe", "load"):
            speed = 0.04 if self.phase == "probe" else 0.03
            self.z -= speed * sim.tick
            if self.z <= self.z_grid[-1]:
                self.z = float(self.z_grid[-1])
                if self.phase == "probe":
                    self.no_ground = True
                    return None
                self._goto("settle", t)
            q = self._q_at_z(self.z)
            if self.phase == "load" and self.q_splay is not None:
                w = min(1.0, (self.z_touch - self.z) / 0.02)
                q = (1.0 - w) * q + w * interp(-self.z_grid, self.q_splay, -self.z)
            self.ref[cols] = q
            f = sim.sensed(self.leg)
            if self.phase == "probe" and f > self.touch_force:
                self._touch(sim, t)
            elif self.phase == "load" and (f >= self.f_load or self.z <= self.z_touch - 0.06):
                sim.event(f"leg {self.leg} loaded: {f:.0f} N")
                self._goto("settle", t)
        elif self.phase == "settle" and tau >= self.settle:
            return None
        return self.ref

    def _touch(self, sim: Onboard, t: float) -> None:
        m = sim.measure()
        self.z_touch = self.z
        legs = [i for i in range(6) if i == self.leg or m.sensed[i] > self.touch_force]
        f = desired_loads(sim.weight, m.feet[legs, :2], m.com[:2], hip_levers(sim, m, legs))
        share = sim.weight / len(legs) if f is None else float(f[legs.index(self.leg)])
        self.f_load = self.load_fraction * max(share, 2.0 * self.touch_force)
        # press the loaded foot outward by the stance preload (friction holds it in place)
        self.q_splay = None
        radial = self.tgt[:2] - m.base.translation[:2]
        if self.splay > 0 and np.linalg.norm(radial) > 1e-6:
            off = np.r_[self.splay * radial / np.linalg.norm(radial), 0.0]
            pts = (
                np.column_stack(
                    [
                        np.full_like(self.z_grid, self.tgt[0]),
                        np.full_like(self.z_grid, self.tgt[1]),
                        self.z_grid,
                    ]
                )
                + off
            )
            q, _, ok = leg_ik(
                sim, self.leg, self.chassis_descent, pts, self.heading, self.ref[self.cols]
            )
            if ok.all():
                self.q_splay = q
        sim.event(
            f"leg {self.leg} touch-down at z = {m.feet[self.leg, 2]:.3f} m "
            f"(target {self.tgt[2]:.3f} m)"
        )
        self._goto("load", t)

    def finish(self, sim: Onboard) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        if getattr(self, "no_ground", False):
            return (
                Status.TRACKING_ERROR,
                f"leg {self.leg} found no ground within {self.search:.2f} m below the target "
                f"{np.round(self.tgt, 3).tolist()} m",
            )
        return None
