"""Executing commands: the checks before anything moves, and the onboard controller of each.

A command is checked (:mod:`athlete_opt.sim.bounds`, the map, the fault state) and handed to
its controller (:mod:`athlete_opt.sim.controllers`), which :mod:`athlete_opt.sim.monitor`'s
loop runs.
"""

from __future__ import annotations

import math

import numpy as np

from athlete_opt.commands import Command, JointMove, Recalibrate, Roll, Rotate, ShiftChassis, Step
from athlete_opt.errors import InvalidInput
from athlete_opt.sim.bounds import (
    check_command,
    check_duration,
    describe_bounds,
    is_number,
    off_map,
    roll_duration,
)
from athlete_opt.sim.controllers import (
    Controller,
    HoldController,
    JointMoveController,
    RollController,
    SequenceController,
    ShiftController,
    StepController,
)
from athlete_opt.sim.state import ExecutionResult
from athlete_opt.status import Status

__all__ = ["CommandExecution"]


class CommandExecution:
    """:meth:`~athlete_opt.sim.simulator.Simulator.execute` and ``hold`` (a base of the simulator).

    Refuses what the robot would, picks the controller of a command and runs it through the
    monitored loop (:meth:`_run`).
    """

    def hold(self, duration: float) -> ExecutionResult:
        """Servo to the current joint references for ``duration`` [s] of simulated time.

        Raises:
            InvalidInput: ``duration`` is not a finite number >= 0, is longer than
                ``limits.max_duration``, or no reset yet.
        """
        self._need_reset()
        if not is_number(duration) or not math.isfinite(duration) or duration < 0:
            raise InvalidInput(f"hold duration must be a finite number >= 0 [s], got {duration!r}")
        check_duration(f"hold({duration:g})", float(duration), self.limits.max_duration)
        if self._tipped:
            return self._immediate(
                Status.TIPPED, None, f"the robot has tipped over ({self._tip_reason}); reset()"
            )
        return self._run(HoldController(float(duration)), None)

    def execute(self, command: Command) -> ExecutionResult:
        """Execute one command of the dictionary with the onboard controllers and the physics.

        * ``JointMove``: tracked as given (legs not listed hold), then a settle period.
        * ``Step``: lift the foot straight up by ``lift_height`` above the higher of start and
          target, move it over, put it down with touch-down detection, load it.
        * ``ShiftChassis``: the loaded legs' IK along a minimum-jerk chassis path, feet fixed.
        * ``Rotate``: up to 5 deg a chassis twist with the feet fixed; beyond, the wheels steer
          tangent to their circles about the chassis centre and roll (feet cannot stay fixed for
          big yaws).
        * ``Roll``: steer, roll with active compliance, lift/put down legs per the schedule.
        * ``Recalibrate``: lift each listed leg 10 cm in turn, re-zero its force sensor at the
          top (0.5 s pause), put it down; clears the refusal fault of those legs. A leg that
          starts in the air searches for the ground up to 0.6 m below (the way to put down a
          foot an aborted command left up).

        Before anything moves the command is checked (:mod:`athlete_opt.sim.bounds`): joint
        targets beyond the URDF limits, absurd lengths or yaws, and a planned duration beyond
        ``limits.max_duration`` raise ``InvalidInput``; a step or roll that would end off the
        terrain map returns ``OFF_MAP`` without moving. A wheel that leaves the map while the
        command runs aborts it (``OFF_MAP``, after the settle period).

        Returns:
            The :class:`ExecutionResult`; a refused command (sensor drift), one the onboard IK
            cannot follow or one that would end off the map returns at once without moving.

        Raises:
            InvalidInput: not a command, a command refused by the checks above, or no reset
                yet.
        """
        self._need_reset()
        if not isinstance(command, Command):
            raise InvalidInput(f"execute needs a Command, got {type(command).__name__}")
        if self._tipped:
            return self._immediate(
                Status.TIPPED, command, f"the robot has tipped over ({self._tip_reason}); reset()"
            )
        if not isinstance(command, Recalibrate) and self.faults.refusing:
            legs = self.faults.drifted_legs
            return self._immediate(
                Status.REFUSED,
                command,
                f"motors refuse {command.describe()}: force sensor(s) of leg(s) "
                f"{', '.join(map(str, legs))} drifted by "
                f"{', '.join(f'{self.faults.bias[i]:.0f}' for i in legs)} N (> "
                f"{self.faults.refuse_threshold:.0f} N); send Recalibrate",
                legs=legs,
            )
        check_command(self.robot, command, self.limits.max_duration)
        refused = self._refuse_off_map(command)
        if refused is not None:
            return self._immediate(Status.OFF_MAP, command, refused)
        ctrl = self._controller(command)
        fail_at = None
        if self.faults.failure_probability > 0.0 and not isinstance(command, Recalibrate):
            if self._rng_fail.random() < self.faults.failure_probability:
                fail_at = float(self._rng_fail.uniform(0.1, 0.9))
        res = self._run(ctrl, command, fail_at=fail_at)
        if not isinstance(command, Recalibrate) and res.duration > 0.0:
            self.faults._after_command(self._rng_faults, self._drift_signs)
        return res

    def _refuse_off_map(self, c: Command) -> str | None:
        """Why a step or roll would end off the map (then it does not start), or None."""
        m = self.measure()
        if isinstance(c, Step):
            pts = np.asarray(c.target[:2], dtype=float)[None]
        elif isinstance(c, Roll):
            r = m.feet[:, :2] - m.base.translation[:2]
            cz, sz = math.cos(c.dyaw), math.sin(c.dyaw)
            r = r @ np.array([[cz, sz], [-sz, cz]])
            pts = (
                m.base.translation[:2]
                + c.distance * np.array([math.cos(c.heading), math.sin(c.heading)])
                + r
            )
        else:
            if isinstance(c, Rotate):
                r = float(np.max(np.linalg.norm(m.feet[:, :2] - m.base.translation[:2], axis=1)))
                t = roll_duration(0.0, c.dyaw, r, RollController.max_speed)
                check_duration(c.describe(), t, self.limits.max_duration)
            return None
        if isinstance(c, Roll):
            r = float(np.max(np.linalg.norm(m.feet[:, :2] - m.base.translation[:2], axis=1)))
            t = roll_duration(c.distance, c.dyaw, r, RollController.max_speed)
            check_duration(c.describe(), t, self.limits.max_duration)
        lost = off_map(self.terrain, pts)
        if not lost.size:
            return None
        i = int(lost[0])
        where = np.round(pts[i], 2).tolist()
        what = "its target" if isinstance(c, Step) else f"wheel {i}"
        return (
            f"{c.describe()} would take {what} to {where} m, off the terrain map "
            f"({describe_bounds(self.terrain)}): nothing moved"
        )

    def _controller(self, c: Command) -> Controller:
        lim = self.limits
        if isinstance(c, JointMove):
            return JointMoveController(c, lim.settle, self._unload, lim.touch_force)
        if isinstance(c, Step):
            return StepController(
                c.leg,
                c.target,
                c.lift_height,
                lim.settle,
                lim.touch_force,
                splay=self._splay,
                unload=self._unload,
            )
        if isinstance(c, ShiftChassis):
            return ShiftController(c.delta, 0.0, lim.settle, lim.touch_force)
        if isinstance(c, Rotate):
            if abs(c.dyaw) <= math.radians(5.0):
                return ShiftController(np.zeros(3), c.dyaw, lim.settle, lim.touch_force)
            return RollController(0.0, 0.0, c.dyaw, lim.settle, lim.touch_force)
        if isinstance(c, Roll):
            return RollController(
                c.distance,
                c.heading,
                c.dyaw,
                lim.settle,
                lim.touch_force,
                compliance=c.active_compliance,
                schedule=c.schedule,
                initially_lifted=c.initially_lifted,
                unload=self._unload,
            )
        if isinstance(c, Recalibrate):
            # each leg is lifted 10 cm and put back; a leg in the air (left there by an aborted
            # command) searches for the ground up to 0.6 m below where it was
            air = {leg: self.sensed(leg) < lim.unload_force for leg in c.legs}
            parts: list[Controller] = [
                StepController(
                    leg,
                    None,
                    0.1,
                    0.3,
                    lim.touch_force,
                    search_depth=0.6 if air[leg] else 0.12,
                    pause=0.5,
                    on_apex=self._recalibrate_leg,
                    splay=self._splay,
                    unload=self._unload,
                )
                for leg in c.legs
            ]
            seq = SequenceController(parts)
            return seq
        raise InvalidInput(f"the simulator cannot execute {type(c).__name__} commands")

    @property
    def _splay(self) -> float:
        """The stance preload [m] (only without the weight-distribution controller)."""
        return 0.0 if self.limits.load_distribution else self.limits.splay

    @property
    def _unload(self) -> tuple[float, float] | None:
        """(force [N], longest wait [s]) of the weight shift before a lift, or None (off)."""
        lim = self.limits
        return (lim.unload_force, lim.unload_time) if lim.load_distribution else None

    def _recalibrate_leg(self, leg: int) -> None:
        self.faults._recalibrated((leg,))
        self.event(f"leg {leg} force sensor re-zeroed")
