"""Rolling on the wheels with active compliance, lifting and putting down legs on the way."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.geometry import rot_z, wrap_angle
from athlete_opt.sim.controllers.common import (
    SPEED_FRACTION,
    desired_loads,
    hip_levers,
    leg_ik,
    min_jerk,
    sag_offset,
)
from athlete_opt.sim.controllers.controller import Controller
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Measurement, Onboard

__all__ = ["RollController"]


@dataclass
class _Profile:
    """Trapezoidal speed profile of a path parameter ``s`` in [0, 1]."""

    sdot: float
    sddot: float

    def __post_init__(self) -> None:
        t_acc = self.sdot / self.sddot
        if self.sddot * t_acc * t_acc >= 1.0:  # triangle
            t_acc = math.sqrt(1.0 / self.sddot)
            self.sdot = self.sddot * t_acc
        self.t_acc = t_acc
        self.T = 2.0 * t_acc + (1.0 - self.sddot * t_acc * t_acc) / self.sdot

    def at(self, t: float) -> tuple[float, float]:
        """``(s, ds/dt)`` at time ``t`` [s]."""
        a, v, ta, T = self.sddot, self.sdot, self.t_acc, self.T
        if t <= 0.0:
            return 0.0, 0.0
        if t < ta:
            return 0.5 * a * t * t, a * t
        if t < T - ta:
            return 0.5 * a * ta * ta + v * (t - ta), v
        if t < T:
            r = T - t
            return 1.0 - 0.5 * a * r * r, a * r
        return 1.0, 0.0


class _Stops:
    """Trapezoidal speed profiles of ``s`` from stop to stop: ``0 = s_0 < s_1 < ... < 1``.

    The roll comes to rest (zero speed, limited deceleration) at every stop, so pausing it
    there for a leg that goes up or down does not jerk the robot.
    """

    def __init__(self, stops: list[float], sdot: float, sddot: float) -> None:
        self.knots = [0.0, *sorted({s for s in stops if 1e-6 < s < 1.0 - 1e-6}), 1.0]
        self.parts = []
        self.t0 = [0.0]
        for a, b in zip(self.knots[:-1], self.knots[1:], strict=True):
            prof = _Profile(sdot / (b - a), sddot / (b - a))
            self.parts.append(prof)
            self.t0.append(self.t0[-1] + prof.T)
        self.T = self.t0[-1]

    def at(self, t: float) -> tuple[float, float]:
        """``(s, ds/dt)`` at time ``t`` [s]."""
        if t >= self.T:
            return 1.0, 0.0
        k = max(0, int(np.searchsorted(self.t0, t, side="right")) - 1)
        a, b = self.knots[k], self.knots[k + 1]
        u, udot = self.parts[k].at(t - self.t0[k])
        return a + (b - a) * u, (b - a) * udot


class RollController(Controller):
    """Roll (and/or turn) on the wheels with active compliance.

    The chassis twist is ``distance * (cos h, sin h)`` plus ``dyaw`` spread over a path parameter
    ``s`` in [0, 1] with a trapezoidal profile (foot speeds at most ``max_speed``). Each wheel is
    steered along its own velocity ``d u + dyaw z x r_i`` (tangent to the circle for a rotation in
    place) by the wrist IK, and spun at ``|v_i| / r_w`` (the *nominal* radius) by its servo.
    Phases: *steer* the wheels in place (feet fixed), *roll*, *settle* (wheels locked again).

    The leg IK runs at ``1 / (ik_every * tick)`` (10 Hz) from the measured chassis x, y and yaw
    (predicted one update ahead), so the legs never fight the wheels for the chassis position.
    With ``active_compliance`` the IK uses a *level* chassis at ``h_nom`` above the mean measured
    height of the stance feet (the chassis stays level and at its height whatever the terrain;
    the height follows through a critically damped filter of natural frequency ``z_omega``
    rad/s, so it rises smoothly when a foot touches down on a ledge); each loaded
    foot is horizontally compliant -- its target is where its wheel actually rolls, pulled back
    by ``pull`` (30 % per update) toward its place ``p_i`` in the hexagon -- and the *wheel*
    tracks that place: it is steered and spun for the velocity
    ``v_i = v_ff,i + k_track (p_i - x_i)`` (the error less ``track_deadband``, at most
    ``max_track_error`` m, the steering change at most ``max_track_steer`` rad, faded in with
    speed, and no tracking for a wheel lagging its reference by ``max_track_lag`` rad: blocked
    or skidding; only the
    stance's deformation is tracked, not its rigid drift, which is the chassis' own), so wheels
    rolling at slightly different speeds (radius errors, slopes, bumps) neither deform the
    stance nor, roll after roll, build internal forces
    between the legs (measured on the base-camp terrain: without the wheel term the feet drift
    ~3 cm per 4 m roll and the largest torque ratio creeps from 0.30 to 0.86 in six rolls; with
    it the ratio stays at 0.30-0.31). Consecutive rolls keep the shape the first one started
    with (``Simulator.roll_shape``; any other command clears it), so the deadband does not let
    the stance creep roll after roll. Its height
    target is its measured height plus an admittance offset ``dz_i`` that balances the loads::

        d(dz_i)/dt = k_a (F_i - F_des_i),  F_des = argmin |F|^2 s.t. sum F = m g,
                                                   sum F (p_i - com)_xy = 0

    (``F_i`` the sensed normal force; a wheel that lost the ground over a dip is pushed down until
    it carries its share). With the weight-distribution controller (``unload`` given) that
    controller sets the loads of the feet on the ground and the admittance only pushes a stance
    foot that lost the ground down (``F_des = 1.5 touch_force``) and lets a foot being unloaded
    up (``F_des = 0``). Without compliance the legs are rigid in the chassis frame.

    Scheduled legs are lifted by their event's ``height`` (default 0.3 m; minimum-jerk over
    max(1.5 s, height / 0.25 m/s)) and put down at 8 cm/s until the force sensor detects the
    ground; the roll waits while a leg goes straight up or down, as the paper's lifts do, and,
    with the weight-distribution controller, while the weight is shifted off a leg before it is
    lifted. The speed profile comes to rest at every scheduled event (a trapezoid from stop to
    stop, :class:`_Stops`), so the roll never stops dead for a leg, and while it is at rest the
    legs hold the chassis where it stopped instead of following its measured position.
    """

    max_speed = 0.25
    z_omega = 1.5
    max_accel = 0.1
    ik_every = 10
    k_admit = 2.0e-5
    pull = 0.3
    k_track = 0.5
    max_track_steer = 0.2
    max_track_error = 0.05
    track_deadband = 0.005
    max_track_lag = 0.05
    lift_height = 0.3

    def __init__(
        self,
        distance: float,
        heading: float,
        dyaw: float,
        settle: float,
        touch_force: float,
        compliance: bool = True,
        schedule: tuple = (),
        initially_lifted: tuple[int, ...] = (),
        unload: tuple[float, float] | None = None,
    ) -> None:
        super().__init__()
        self.unload = unload
        self.d = float(distance)
        self.h = float(heading)
        self.dyaw = float(dyaw)
        self.settle = settle
        self.touch_force = touch_force
        self.compliance = bool(compliance)
        self.schedule = list(schedule)
        self.lifted0 = set(initially_lifted)
        self.expected_delta = np.array([self.d * math.cos(self.h), self.d * math.sin(self.h), 0.0])
        self.expected_dyaw = self.dyaw
        self.u = np.array([math.cos(self.h), math.sin(self.h), 0.0])

    # foot velocity per unit s, world frame, for a foot at horizontal offset r from the centre
    def _foot_rate(self, r: np.ndarray) -> np.ndarray:
        return self.d * self.u + self.dyaw * np.column_stack([-r[:, 1], r[:, 0], np.zeros(len(r))])

    def start(self, sim: Onboard) -> str | None:
        """Plan from the measured state (see :meth:`Controller.start`)."""
        m = sim.measure()
        self.c0 = m.base.translation.copy()
        yaw0 = float(m.rpy[2])
        self.rel = (m.feet - self.c0) @ rot_z(yaw0)  # foot offsets in the level chassis frame
        # consecutive rolls keep the shape the first one started with (no slow creep of the
        # stance, a few mm per roll within the tracking deadband, over many rolls)
        shape = sim.roll_shape
        if (
            shape is not None
            and not self.lifted0
            and np.max(np.linalg.norm(shape[:, :2] - self.rel[:, :2], axis=1)) < 0.1
        ):
            self.rel[:, :2] = shape[:, :2]
        sim.roll_shape = None if self.lifted0 else self.rel.copy()
        self.lifted = set(self.lifted0)
        self.contact = [i for i in range(6) if i not in self.lifted]
        zc = m.feet[self.contact, 2] if self.contact else m.feet[:, 2]
        self.h_nom = float(self.c0[2] - np.mean(zc))
        self.z_cmd = float(self.c0[2])
        self.z_rate = 0.0
        self.rel3 = np.array([m.base.actInv(p) for p in m.feet])
        rates = self._foot_rate(m.feet[:, :2] - self.c0[:2])
        length = float(max(np.max(np.linalg.norm(rates, axis=1)), abs(self.d), 1e-9))
        stops = [e.at / self.d for e in self.schedule] if abs(self.d) > 1e-9 else []
        self.profile = _Stops(stops, self.max_speed / length, self.max_accel / length)
        self.ref = sim.q_ref.copy()
        # steering targets
        self.heading = np.array(m.headings, dtype=float)
        for i in range(6):
            if np.linalg.norm(rates[i, :2]) > 1e-6:
                self.heading[i] = math.atan2(rates[i, 1], rates[i, 0])
        self.err = sim.steering_error
        self.offset = np.zeros((6, 6))
        self.q_from = np.zeros((6, 6))
        self.q_to = np.zeros((6, 6))
        for i in range(6):
            cols = sim.servos.leg_slices[i]
            near = self.ref[cols]
            q_now, _, ok0 = leg_ik(sim, i, m.base, m.feet[i], m.headings[i], near)
            q_st, miss, ok = leg_ik(sim, i, m.base, m.feet[i], self.heading[i] + self.err[i], near)
            if not ok[0]:
                return f"leg {i} cannot steer its wheel to {math.degrees(self.heading[i]):.1f} deg"
            self.offset[i] = sag_offset(self.ref[cols], q_now[0]) if ok0[0] else np.zeros(6)
            self.q_from[i] = self.ref[cols]
            # the steering moves the wrist only: keep the loaded shoulder/knee references
            self.q_to[i] = q_st[0] + self.offset[i]
            self.q_to[i, :3] = self.ref[cols][:3]
        wrist = np.concatenate([(self.q_to[i] - self.q_from[i])[3:] for i in range(6)])
        vl = np.concatenate([sim.servos.vlim[sim.servos.leg_slices[i]][3:] for i in range(6)])
        big = np.max(np.abs(wrist) / (SPEED_FRACTION * vl))
        self.T_steer = 0.0 if np.max(np.abs(wrist)) < 1e-3 else max(0.5, 1.875 * big)
        self.theta = self.ref[sim.servos.wheel].copy()
        self.spin = np.zeros(6)
        self.spin_track = np.zeros(6)
        self.dz = np.zeros(6)
        self.z_lost = np.full(6, np.inf)  # lowest height of a stance foot off the ground
        self.events = list(self.schedule)
        self.lift_h: dict[int, float] = {}
        self.unloading: dict[int, float] = {}  # legs being unloaded before a lift: start time
        self.hold: tuple[np.ndarray, float] | None = None  # chassis xy, yaw held at rest
        self.paused = 0.0  # time [s] the roll waited for legs going straight up or down
        # lifted legs: (mode, t0, z relative to the chassis at t0); modes hold / up / down
        self.lift_state: dict[int, tuple[str, float, float]] = {
            i: ("hold", 0.0, float(m.feet[i, 2] - self.c0[2])) for i in self.lifted
        }
        self.ik_prev = self.ref.copy()
        self.ik_next = self.ref.copy()
        self.k_tick = 0
        waits = sum(
            max(1.5, (e.height or self.lift_height) / 0.25) if e.action == "lift" else 4.0
            for e in self.schedule
        )
        if self.unload is not None:
            waits += self.unload[1] * sum(e.action == "lift" for e in self.schedule)
        self.nominal_duration = self.T_steer + self.profile.T + self.settle + 1.0 + waits
        return None

    # -- the compliance / steering IK -------------------------------------------------------
    def _ik_update(self, sim: Onboard, t_roll: float, sdot: float) -> None:
        m = sim.measure()
        ahead = self.ik_every * sim.tick
        if sdot > 0.0 or self.hold is None:
            yaw = float(m.rpy[2]) + self.dyaw * sdot * ahead
            xy = m.base.translation[:2] + self.d * sdot * ahead * self.u[:2]
            # at rest (waiting for a leg, or done) the chassis is held where it stopped
            self.hold = None if sdot > 0.0 else (xy.copy(), yaw)
        else:
            xy, yaw = self.hold
        contact = [i for i in range(6) if i not in self.lifted]
        if self.compliance:
            zf = m.feet[contact, 2] if contact else m.feet[:, 2]
            z_goal = float(np.mean(zf)) + self.h_nom
            # the chassis height follows the feet through a critically damped second-order
            # filter (natural frequency z_omega), so a foot touching down on a ledge or lifted
            # off a lower ground does not jerk the chassis up: the height's rate and
            # acceleration stay continuous and small (a first-order filter would start moving
            # at full rate at once)
            w = self.z_omega
            acc = w * w * (z_goal - self.z_cmd) - 2.0 * w * self.z_rate
            self.z_rate += acc * ahead
            self.z_cmd += self.z_rate * ahead
            z = self.z_cmd
            chassis = pin.SE3(rot_z(yaw), np.array([xy[0], xy[1], z]))
            self._admittance(sim, m, contact, ahead)
        else:
            chassis = pin.SE3(m.base)
        rz = rot_z(yaw)
        rates = self._foot_rate(m.feet[:, :2] - m.base.translation[:2])
        ref = self.ref.copy()
        track = self._track(m, chassis, rz, rates, sdot, ahead) if self.compliance else None
        if track is None:
            track = np.zeros((6, 3))  # wheel-tracking velocity [m/s], world frame
        # the per-leg targets on floats (six legs: numpy's per-call cost would dominate)
        ct = chassis.translation.tolist()
        (r00, r01, _), (r10, r11, _), _ = rz.tolist()
        rl, tl, fl = rates.tolist(), track.tolist(), m.feet.tolist()
        rel, dz, lifted, pull = self.rel.tolist(), self.dz.tolist(), self.lifted, self.pull
        for i in range(6):
            ri, ti = rl[i], tl[i]
            if self.compliance:
                rx, ry = rel[i][0], rel[i][1]
                tgt = [ct[0] + (r00 * rx + r01 * ry), ct[1] + (r10 * rx + r11 * ry), ct[2]]
            if math.sqrt(ri[0] * ri[0] + ri[1] * ri[1]) * sdot > 1e-4 and i not in lifted:
                fx, fy = ri[0] * sdot, ri[1] * sdot
                a_ff = math.atan2(fy, fx)
                dev = wrap_angle(math.atan2(fy + ti[1], fx + ti[0]) - a_ff)
                # steering corrections fade in with speed (a slow wheel would turn far)
                cap = self.max_track_steer * min(1.0, math.sqrt(fx * fx + fy * fy) / self.max_speed)
                self.heading[i] = a_ff + min(max(dev, -cap), cap)
            if self.compliance:
                if i in lifted:
                    tgt[2] = self._lifted_z(sim, m, i, t_roll, ct[2])
                else:
                    # horizontally compliant: follow the wheel where it actually rolls, pulled
                    # softly back to its place in the hexagon (no fight between the legs
                    # when wheels roll at slightly different speeds, on slopes or over bumps)
                    fi = fl[i]
                    rolled_x = fi[0] + (ri[0] * sdot + ti[0]) * ahead
                    rolled_y = fi[1] + (ri[1] * sdot + ti[1]) * ahead
                    z = fi[2]
                    if self.unload is not None and not sim.loads.contact[i]:
                        # a stance foot off the ground (a bounce after its touch-down, a dip)
                        # keeps the lowest height it was measured at: re-anchored to its
                        # measured height each update, a rising foot chased itself up
                        z = min(z, float(self.z_lost[i]))
                        self.z_lost[i] = z
                    else:
                        self.z_lost[i] = np.inf
                    tgt = [
                        rolled_x + pull * (tgt[0] - rolled_x),
                        rolled_y + pull * (tgt[1] - rolled_y),
                        z + dz[i],
                    ]
            else:
                tgt = chassis.act(self.rel3[i])
                if i in lifted:
                    tgt[2] = self._lifted_z(sim, m, i, t_roll, chassis.translation[2])
            cols = sim.servos.leg_slices[i]
            q, _, ok = leg_ik(
                sim,
                i,
                chassis,
                tgt,
                self.heading[i] + self.err[i],
                self.ik_next[cols],
                max_jump=0.5,
            )
            if ok[0]:
                ref[sim.servos.leg_slices[i]] = q[0] + (
                    self.offset[i] if i not in self.lifted else 0
                )
            else:
                sim.event(f"leg {i}: compliance target out of reach, holding")
        self.ik_prev = self.ref.copy()
        self.ik_next = ref
        # wheel spin per unit ds/dt: omega_i = -v_i . (a_i x d_i) / r_w, with d_i the direction
        # from the axle to the ground contact in the wheel plane and v_i the foot velocity along
        # the ground (the rim point at r d moves at omega r a x d relative to the axle; rolling
        # without slip cancels v_i). The ground normal is the robot's local-map estimate.
        spin, spin_track = [], []
        radius = sim.wheel_radius
        axles, normals = m.axles.tolist(), sim.ground_normals().tolist()
        for i, ((ax, ay, az), (nx, ny, nz)) in enumerate(zip(axles, normals, strict=True)):
            na = nx * ax + ny * ay + nz * az
            dx, dy, dz = -(nx - na * ax), -(ny - na * ay), -(nz - na * az)
            dnorm = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-9)
            dx, dy, dz = dx / dnorm, dy / dnorm, dz / dnorm
            cx, cy, cz = ay * dz - az * dy, az * dx - ax * dz, ax * dy - ay * dx  # a x d
            rx, ry = rl[i][0], rl[i][1]  # the foot's velocity along the ground
            rz_ = -(nx * rx + ny * ry) / nz
            spin.append(-(rx * cx + ry * cy + rz_ * cz) / radius)
            tx, ty = tl[i][0], tl[i][1]
            tz = -(nx * tx + ny * ty) / nz
            spin_track.append(-(tx * cx + ty * cy + tz * cz) / radius)
        self.spin = np.array(spin)
        self.spin_track = np.array(spin_track)

    def _track(
        self,
        m: Measurement,
        chassis: pin.SE3,
        rz: np.ndarray,
        rates: np.ndarray,
        sdot: float,
        ahead: float,
    ) -> np.ndarray | None:
        """Wheel-tracking velocities ``(6, 3)`` [m/s] (None: fewer than three wheels rolling).

        ``k_track`` times the *deformation* of the rolling stance: the place errors less their
        rigid-body part (a translation and a turn about the centroid, the chassis' own drift:
        the wheels must not push the chassis, only keep the hexagon), less ``track_deadband``,
        at most ``max_track_error``.
        """
        rolling = [
            i
            for i, (x, y, _) in enumerate(rates.tolist())
            if i not in self.lifted and math.sqrt(x * x + y * y) * sdot > 1e-4
        ]
        if len(rolling) < 3:
            return None
        idx = np.array(rolling)
        place = chassis.translation[:2] + (rz[:2, :2] @ self.rel[idx, :2].T).T
        err = place - (m.feet[idx, :2] + rates[idx, :2] * sdot * ahead)
        r = place - place.mean(axis=0)
        err = err - err.mean(axis=0)
        w = float(np.sum(r[:, 0] * err[:, 1] - r[:, 1] * err[:, 0]) / max(np.sum(r * r), 1e-9))
        err = err - w * np.column_stack([-r[:, 1], r[:, 0]])
        norm = np.maximum(np.linalg.norm(err, axis=1, keepdims=True), 1e-9)
        err *= np.clip(norm - self.track_deadband, 0.0, self.max_track_error) / norm
        track = np.zeros((6, 3))
        track[idx, :2] = self.k_track * err
        return track

    def _admittance(self, sim: Onboard, m: Measurement, contact: list[int], dt: float) -> None:
        if self.unload is not None:
            # the weight-distribution controller sets the loads of the feet on the ground; a
            # stance foot that lost the ground (a dip) is pushed down until it touches again
            lost = [i for i in contact if not sim.loads.contact[i] and i not in self.unloading]
            f = m.sensed[lost]
            push = self.k_admit * (f - 1.5 * self.touch_force) * dt
            self.dz[lost] = np.clip(self.dz[lost] + push, -0.1, 0.1)
            # a foot being unloaded before a lift rises with its remaining load (a leg the
            # servos hold stiffly sheds its load faster so)
            up = [i for i in contact if i in self.unloading]
            rise = self.k_admit * np.maximum(m.sensed[up], 0.0) * dt
            self.dz[up] = np.clip(self.dz[up] + rise, -0.1, 0.1)
            return
        f_des = desired_loads(
            sim.weight, m.feet[contact, :2], m.com[:2], hip_levers(sim, m, contact)
        )
        if f_des is None:
            return
        f_des = np.maximum(f_des, 100.0)
        f = m.sensed[contact]
        self.dz[contact] = np.clip(self.dz[contact] + self.k_admit * (f - f_des) * dt, -0.1, 0.1)

    def _lifted_z(self, sim: Onboard, m: Measurement, i: int, t: float, zc: float) -> float:
        """World height target of lifted leg ``i`` for a chassis at height ``zc``."""
        mode, t0, zr = self.lift_state[i]
        if mode == "hold":
            return zc + zr
        if mode == "up":
            h = self.lift_h.get(i, self.lift_height)
            rise = max(1.5, h / 0.25)
            if t - t0 >= rise:
                self.lift_state[i] = ("hold", t, zr + h)
                if i in sim.loads.unload:
                    sim.loads.release(i)
            return zc + zr + h * min_jerk((t - t0) / rise)
        z = zc + zr - 0.08 * (t - t0)
        if m.sensed[i] > self.touch_force:
            sim.event(f"leg {i} touch-down while rolling at z = {m.feet[i, 2]:.3f} m")
            self.lifted.discard(i)
            del self.lift_state[i]
            # press 5 mm to load it (without the weight-distribution controller, which loads it)
            self.dz[i] = -0.005 if self.unload is None else 0.0
            self.rel3[i] = m.base.actInv(m.feet[i])
        elif t - t0 > (0.6 + self.lift_h.get(i, self.lift_height)) / 0.08:
            self.no_ground = i
        return z

    def _events(self, sim: Onboard, s: float, t: float) -> None:
        while self.events and self.events[0].at <= s * self.d + 1e-9:
            e = self.events.pop(0)
            m = sim.measure()
            zr = float(m.feet[e.leg, 2] - m.base.translation[2])
            if e.action == "lift":
                if getattr(e, "height", None) is not None:
                    self.lift_h[e.leg] = float(e.height)
                sim.event(f"lift leg {e.leg} at {e.at:.2f} m")
                if self.unload is not None and m.sensed[e.leg] > self.unload[0]:
                    # shift the weight off the foot first (the leg stays a stance leg)
                    sim.loads.unload.add(e.leg)
                    self.unloading[e.leg] = t
                else:
                    self.lifted.add(e.leg)
                    self.lift_state[e.leg] = ("up", t, zr)
            else:
                self.lift_state[e.leg] = ("down", t, zr)
                sim.event(f"put down leg {e.leg} at {e.at:.2f} m")

    def _unloaded(self, sim: Onboard, t: float) -> None:
        """Lift the legs whose weight shift is over (sensed force low, or waited long enough)."""
        m = sim.measure()
        for i, t0 in list(self.unloading.items()):
            if m.sensed[i] < self.unload[0] or t - t0 >= self.unload[1]:
                del self.unloading[i]
                sim.event(f"leg {i} unloaded to {m.sensed[i]:.0f} N in {t - t0:.2f} s")
                sim.loads.lift(i)
                self.lifted.add(i)
                # the lift starts where the unloading admittance left the foot's reference
                zr = float(m.feet[i, 2] + max(self.dz[i], 0.0) - m.base.translation[2])
                self.lift_state[i] = ("up", t, zr)
                self.dz[i] = 0.0

    def update(self, sim: Onboard, t: float) -> np.ndarray | None:
        """The joint references for time ``t`` (see :meth:`Controller.update`)."""
        if getattr(self, "no_ground", None) is not None:
            return None
        if t < self.T_steer:
            s = min_jerk(t / self.T_steer)
            blend = (1 - s) * self.q_from + s * self.q_to  # (6, 6): each leg's six joints
            self.ref[sim.servos.leg_slices.ravel()] = blend.ravel()
            self.ik_next = self.ref.copy()
            return self.ref
        # the roll waits while a leg is unloaded, goes straight up or down (the paper's lifts)
        clock = t - self.T_steer  # lifts and put-downs are timed on the unpaused clock
        if self.unloading:
            self._unloaded(sim, clock)
        moving = bool(self.unloading) or any(
            v[0] in ("up", "down") for v in self.lift_state.values()
        )
        if moving and self.k_tick > 0:
            self.paused += sim.tick
        tr = t - self.T_steer - self.paused
        if tr > self.profile.T + self.settle + 1e-9 and not self._pending():
            return None
        s, sdot = self.profile.at(tr)
        if moving:
            sdot = 0.0
        self._events(sim, s, clock)
        if self.k_tick % self.ik_every == 0:
            self._ik_update(sim, clock, sdot)
        w = (self.k_tick % self.ik_every + 1) / self.ik_every
        self.ref = (1.0 - w) * self.ik_prev + w * self.ik_next
        self.k_tick += 1
        if sdot > 0.0:
            # every wheel spins at its ground speed, lifted ones too: a wheel leaves the ground
            # and touches down again rolling, without skidding
            # anti-windup: a wheel that does not follow (blocked, skidding) gets no tracking
            # (on floats: six wheels)
            wheels = (sim.q[7:][sim.servos.wheel]).tolist()
            tick, lag_max = sim.tick, self.max_track_lag
            theta = self.theta.tolist()
            for i, (th, qw, sp, st) in enumerate(
                zip(theta, wheels, self.spin.tolist(), self.spin_track.tolist(), strict=True)
            ):
                lag = th - qw
                follow = abs(lag) < lag_max or lag * st < 0.0
                theta[i] = th + tick * (sdot * sp + (st if follow else 0.0))
            self.theta = np.array(theta)
        self.ref[sim.servos.wheel] = self.theta
        return self.ref

    def _pending(self) -> bool:
        return bool(self.unloading) or any(v[0] == "down" for v in self.lift_state.values())

    def finish(self, sim: Onboard) -> tuple[Status, str] | None:
        """Final check (see :meth:`Controller.finish`)."""
        leg = getattr(self, "no_ground", None)
        if leg is not None:
            return (Status.TRACKING_ERROR, f"leg {leg} found no ground within 0.6 m while rolling")
        return None
