"""The execution monitor: the loop that runs a controller, its abort checks and the result.

Every tick the loop checks for tipping (chassis tilt beyond ``limits.tilt``, the chassis
touching the ground, or the centre of mass outside the support polygon of the loaded wheels
while the chassis falls), servo saturation longer than ``limits.torque_grace``, tracking
errors, a wheel leaving the map and random command failures; a command then settles and
returns an :class:`~athlete_opt.sim.state.ExecutionResult` with its telemetry.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin

from athlete_opt.commands import Command, Roll, Rotate, Step
from athlete_opt.geometry import signed_distance
from athlete_opt.sim.bounds import check_duration, describe_bounds, off_map
from athlete_opt.sim.controllers import Controller, RollController, support_polygon
from athlete_opt.sim.state import ExecutionResult, Telemetry
from athlete_opt.status import Status

__all__ = ["ExecutionMonitor"]


class ExecutionMonitor:
    """The monitored loop of :class:`~athlete_opt.sim.simulator.Simulator` (a base of it).

    Runs a controller tick by tick with the simulator's integration (:meth:`_advance`), checks
    every tick what aborts a command, samples the telemetry and builds the result.
    """

    def _left_map(self) -> str | None:
        """Why the robot has left the terrain map (a wheel over no ground), or None."""
        xmin, xmax, ymin, ymax = self._bounds
        if self.contacts.inside(xmin, xmax, ymin, ymax):  # the wheels' lowest rim points
            return None
        where = self.contacts.point[:, :2]
        lost = off_map(self.terrain, where)
        i = int(lost[0])
        return (
            f"wheel {i} left the terrain map at {np.round(where[i], 2).tolist()} m "
            f"({describe_bounds(self.terrain)}; no ground beyond): command aborted"
        )

    def _immediate(
        self,
        status: Status,
        command: Command | None,
        message: str,
        legs: tuple[int, ...] = (),
    ) -> ExecutionResult:
        st = self.state()
        self._ratio = np.abs(st.tau[6:]) / self.servos.limit
        return ExecutionResult(
            status=status,
            state=st,
            telemetry=self._telemetry([self._sample()]),
            duration=0.0,
            wall_time=0.0,
            message=message,
            command=command,
            drift=np.zeros(3),
            drift_yaw=0.0,
            slip=np.zeros(6),
            max_torque_ratio=float(np.max(np.abs(st.tau[6:]) / self.servos.limit)),
            events=(),
            legs=tuple(legs),
        )

    # ------------------------------------------------------------------ the loop
    def _sample(self) -> tuple:
        m = self.measure()
        tau = np.zeros(self._model.nv)
        tau[6:] = self._tau_applied
        return (
            self._t,
            m.base.translation.copy(),
            m.rpy.copy(),
            self._q.copy(),
            tau,
            self.contacts.forces,
            self.contacts.normal_forces > self.contact_params.contact_threshold,
            m.feet.copy(),
            m.com.copy(),
        )

    def _telemetry(self, rows: list[tuple]) -> Telemetry:
        cols = list(zip(*rows, strict=True))
        return Telemetry(
            t=np.array(cols[0]),
            base_xyz=np.array(cols[1]),
            base_rpy=np.array(cols[2]),
            q=np.array(cols[3]),
            tau=np.array(cols[4]),
            effort_limit=self.robot.effort_limit,
            contact_forces=np.array(cols[5]),
            contacts=np.array(cols[6]),
            feet=np.array(cols[7]),
            com=np.array(cols[8]),
            rate=self.telemetry_rate,
        )

    def _tipping(self, full: bool) -> str | None:
        """Why the robot has tipped, or None.

        The tilt is checked at every call; with ``full`` also the chassis-ground clearance and
        the centre of mass against the support polygon (the falling timer then advances by
        ``_tip_every`` ticks).
        """
        lim = self.limits
        q = self._q
        x, y, z, qx, qy, qz, qw = q[:7].tolist()
        cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
        tilt = math.acos(min(1.0, max(-1.0, cos_tilt)))
        if tilt > lim.tilt:
            return f"chassis tilted {math.degrees(tilt):.1f} deg (> {math.degrees(lim.tilt):.0f})"
        if not full:
            return None
        # the chassis rotation's last row (world z of the chassis axes); the rim points lie on
        # a circle of radius r at height h in the chassis frame: none is lower than ``low``
        r20, r21, r22 = 2.0 * (qx * qz - qy * qw), 2.0 * (qy * qz + qx * qw), cos_tilt
        r, h = self._chassis_r, self._chassis_pts[0, 2]
        low = z + r22 * h - r * math.hypot(r20, r21)
        ground = self.ground
        if low < ground.max_height and low < ground.max_height_near(x, y, r - h):  # the points
            rot = pin.Quaternion(q[3:7]).matrix()
            pts = self._chassis_pts @ rot.T + q[:3]
            gap = pts[:, 2] - self.ground.height(pts[:, 0], pts[:, 1])
            if gap.min() < 0.0:
                return f"the chassis hit the ground ({-gap.min():.3f} m deep)"
        thr = self.contact_params.contact_threshold
        if not self.contacts.any_loaded(thr):
            return None
        v0, v1, v2, w0, w1, w2 = self._v[:6].tolist()
        sink = r20 * v0 + r21 * v1 + r22 * v2
        r00, r01, r02 = (
            1.0 - 2.0 * (qy * qy + qz * qz),
            2.0 * (qx * qy - qz * qw),
            2.0 * (qx * qz + qy * qw),
        )
        r10, r11, r12 = (
            2.0 * (qx * qy + qz * qw),
            1.0 - 2.0 * (qx * qx + qz * qz),
            2.0 * (qy * qz - qx * qw),
        )
        rate = math.hypot(r00 * w0 + r01 * w1 + r02 * w2, r10 * w0 + r11 * w1 + r12 * w2)
        falling = sink < -lim.fall_speed or rate > lim.fall_speed
        if not falling:  # the support margin matters only while the chassis falls
            self._falling = 0.0
            return None
        fn = self.contacts.fn
        loaded = [i for i in range(6) if fn[i] > thr]
        com = pin.centerOfMass(self._model, self._kdata, q)[:2]
        pts2 = np.array([self.contacts.point[i][:2] for i in loaded])
        poly = support_polygon(pts2)
        if len(poly) >= 3:
            margin = signed_distance(poly, com)
        elif len(poly) == 2:  # a line of support: distance to the segment
            a, b = poly
            t = float(np.clip(np.dot(com - a, b - a) / max(np.dot(b - a, b - a), 1e-12), 0, 1))
            margin = -float(np.linalg.norm(com - (a + t * (b - a))))
        else:
            margin = -float(np.linalg.norm(poly[0] - com))
        if margin < -0.02 and falling:
            self._falling += self._tip_every * self.tick
            if self._falling >= 0.1 - 1e-9:
                return (
                    f"the centre of mass is {-margin:.2f} m outside the support polygon of "
                    f"legs {loaded} and the chassis is falling (tilt {math.degrees(tilt):.1f} deg)"
                )
        else:
            self._falling = 0.0
        return None

    def _run(
        self,
        ctrl: Controller,
        command: Command | None,
        fail_at: float | None = None,
    ) -> ExecutionResult:
        wall0 = time.perf_counter()
        lim = self.limits
        t_start = self._t
        self._events = []
        self._slide[:] = 0.0
        self._falling = 0.0
        self._meas = None
        self.loads.unload.clear()
        m0 = self.measure()
        base0, yaw0 = m0.base.translation.copy(), float(m0.rpy[2])
        rows = [self._sample()]
        shape = self.roll_shape
        err = ctrl.start(self)
        if err is not None:
            return self._immediate(Status.UNREACHABLE, command, err)
        if ctrl.nominal_duration > lim.max_duration:  # refused: undo what start() planned
            self.roll_shape = shape
            self.loads.unload.clear()
            self._events = []
            what = command.describe() if command is not None else "hold"
            check_duration(what, ctrl.nominal_duration, lim.max_duration)
        status, message = Status.OK, ""
        ratio = np.zeros(self._model.nv - 6)  # per joint, max |tau| / limit over the command
        self._ratio = ratio
        inv_limit = 1.0 / self.servos.limit
        track_time = 0.0
        k = 0
        legs = self.servos.leg_slices.ravel()
        t_fail = None if fail_at is None else fail_at * ctrl.nominal_duration
        time_out = ctrl.nominal_duration + 30.0
        ref_step = self.servos.vlim * self.tick
        neg_step = -ref_step
        aborted = False
        cmd_ref = self._qref
        # servos saturated before the command: they abort it only if they yield further
        pre_sat = self._sat_time > 0.0
        err0 = np.abs(self._qref - self._q[7:])
        while True:
            tc = self._t - t_start
            if t_fail is not None and tc >= t_fail:
                status = Status.FAILED
                message = (
                    f"random command failure after {tc:.2f} s "
                    f"({100 * fail_at:.0f} % of the nominal {ctrl.nominal_duration:.1f} s)"
                )
                self.event("command failure: motors stopped")
                aborted = True
                break
            ref = ctrl.update(self, tc + self.tick)
            if ref is None:
                break
            qa = self._qref
            qb = ref - qa
            np.minimum(qb, ref_step, out=qb)
            np.maximum(qb, neg_step, out=qb)
            qb += qa
            np.minimum(qb, self._ref_hi, out=qb)
            np.maximum(qb, self._ref_lo, out=qb)
            self._update_feedforward()
            self._advance(qa, qb)
            self._qref = qb
            cmd_ref = ref
            k += 1
            if k % self._tele_every == 0:
                rows.append(self._sample())
            np.maximum(ratio, np.abs(self._tau_applied) * inv_limit, out=ratio)
            full = k % self._tip_every == 0
            why = self._tipping(full)
            if why is None and full:
                lost = self._left_map()
                if lost is not None:
                    status, message = Status.OFF_MAP, lost
                    self.event(lost)
                    aborted = True
                    break
            if why is not None:
                status, message = Status.TIPPED, why
                self._tipped = True
                self._tip_reason = f"{why}, at t = {self._t:.2f} s"
                self.event("tipped: " + why)
                break
            over = self._sat_time > lim.torque_grace
            if over.any() and pre_sat.any():
                worse = np.abs(self._qref - self._q[7:]) > err0 + lim.yield_tolerance
                over &= ~pre_sat | worse
            if over.any():
                j = int(np.argmax(np.where(over, self._sat_time, -1.0)))
                name = self._model.names[j + 2]
                status = Status.TORQUE_LIMIT
                message = (
                    f"{name} saturated at {self.servos.limit[j]:.0f} N m for more than "
                    f"{lim.torque_grace:.2f} s (tracking error "
                    f"{self._qref[j] - self._q[7 + j]:+.3f} rad): command aborted"
                )
                self.event(message)
                aborted = True
                break
            err_now = np.abs(cmd_ref[legs] - self._q[7:][legs])
            track_time = track_time + self.tick if err_now.max() > lim.tracking else 0.0
            if track_time > lim.tracking_grace:
                j = int(legs[np.argmax(err_now)])
                status = Status.TRACKING_ERROR
                message = (
                    f"{self._model.names[j + 2]} lags its reference by {err_now.max():.3f} rad "
                    f"for {lim.tracking_grace:.1f} s: command aborted"
                )
                aborted = True
                break
            if tc > time_out:
                status = Status.TRACKING_ERROR
                message = f"the command did not finish within {time_out:.1f} s"
                aborted = True
                break
        if aborted:
            # stop: saturated or lagging joints take their measured angle, others hold
            q_meas = self._q[7:]
            off = np.abs(self._qref - q_meas) > 0.05
            self._qref = np.where(off, q_meas, self._qref)
            np.clip(self._qref, self._ref_lo, self._ref_hi, out=self._qref)
            for _ in range(int(round(lim.settle / self.tick))):
                self._advance(self._qref, self._qref)
                k += 1
                if k % self._tele_every == 0:
                    rows.append(self._sample())
                why = self._tipping(k % self._tip_every == 0)
                if why is not None and status is not Status.TIPPED:
                    status, message = Status.TIPPED, why + f" (after: {message})"
                    self._tipped = True
                    self._tip_reason = f"{why}, at t = {self._t:.2f} s"
                    break
        elif status is Status.OK:
            bad = ctrl.finish(self)
            if bad is not None:
                status, message = bad
        if rows[-1][0] != self._t:
            rows.append(self._sample())
        self.loads.unload.clear()
        m = self.measure()
        slip = self._slide.copy()
        if status is Status.OK:
            err_end = np.abs(cmd_ref[legs] - self._q[7:][legs])
            if err_end.max() > lim.final_tracking:
                j = int(legs[np.argmax(err_end)])
                status = Status.TRACKING_ERROR
                message = (
                    f"{self._model.names[j + 2]} ended {err_end.max():.3f} rad from its "
                    f"reference (> {lim.final_tracking:.2f} rad)"
                )
        if status is Status.OK and isinstance(command, Step):
            miss = float(np.linalg.norm(m.feet[command.leg] - command.target))
            if miss > lim.foot:
                status = Status.TRACKING_ERROR
                message = (
                    f"foot {command.leg} ended {miss:.3f} m from its target "
                    f"{np.round(command.target, 3).tolist()} (> {lim.foot:.2f} m)"
                )
        if status is Status.OK and not ctrl.expect_slip and slip.max() > lim.slip:
            i = int(np.argmax(slip))
            status = Status.SLIPPED
            message = (
                f"wheel {i} slid {slip[i]:.3f} m (> {lim.slip:.2f} m) on ground with friction "
                f"{self.contacts.mu[i]:.2f}"
            )
        delta = m.base.translation - base0
        drift = delta - ctrl.expected_delta
        if isinstance(ctrl, RollController):
            drift[2] = 0.0 if ctrl.compliance else drift[2]
        drift_yaw = float(
            math.remainder(float(m.rpy[2]) - yaw0 - ctrl.expected_dyaw, 2.0 * math.pi)
        )
        if status is Status.OK:
            message = "done"
            if isinstance(command, (Roll, Rotate)):
                message = (
                    f"done; drift {np.round(drift[:2], 3).tolist()} m, "
                    f"{math.degrees(drift_yaw):+.2f} deg"
                )
        return ExecutionResult(
            status=status,
            state=self.state(),
            telemetry=self._telemetry(rows),
            duration=self._t - t_start,
            wall_time=time.perf_counter() - wall0,
            message=message,
            command=command,
            drift=drift,
            drift_yaw=drift_yaw,
            slip=slip,
            max_torque_ratio=float(ratio.max()),
            events=tuple(self._events),
        )
