"""The execution monitor's thresholds and the onboard controllers' settings: :class:`Limits`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from athlete_opt.errors import InvalidInput

__all__ = ["Limits"]


@dataclass(frozen=True)
class Limits:
    """Thresholds of the execution monitor and of the onboard controllers.

    Attributes:
        tilt: chassis tilt [rad] beyond which the robot has tipped.
        fall_speed: chassis sink rate [m/s] (or tilt rate [rad/s]) that, with the centre of
            mass outside the support polygon, means the robot is falling over.
        slip: distance [m] a loaded wheel may slide during a command before it is ``SLIPPED``.
        torque_grace: time [s] a servo may stay saturated before the command is aborted. A
            servo already saturated when the command starts (a load the command did not
            cause, e.g. a recovery from an aborted step) aborts it only if it yields further,
            its tracking error growing by more than ``yield_tolerance`` [rad].
        tracking: joint error [rad] that, held for ``tracking_grace`` [s], aborts a command.
        tracking_grace: see ``tracking``.
        final_tracking: joint error [rad] allowed at the end of a command.
        foot: distance [m] from a step's target allowed for the foot at the end.
        touch_force: sensed normal force [N] that means "this foot is on the ground".
        splay: stance preload [m], used only without ``load_distribution``: loaded feet are
            commanded this far radially outward of where they stand (at reset and after every
            touch-down); friction holds them, so the ground pushes each foot inward by a few
            hundred newtons -- a crude stand-in for the internal forces of the torque-optimal
            distribution, which relieve the hip pitch joints. The weight-distribution
            controller sets those forces itself (and a position preload would fight it).
        settle: time [s] the robot holds still at the end of each command.
        reset_settle: time [s] of the settling phase of :meth:`Simulator.reset`.
        load_distribution: run the onboard weight-distribution controller
            (:class:`~athlete_opt.sim.controllers.LoadDistributor`): the legs carry the load as
            the best contact-force distribution (``stability.contact_forces`` on the measured
            stance, within ~5 % of its largest utilisation when settled) instead of as stiff
            springs would, through a joint-torque feedforward corrected by force feedback, and
            the controllers shift the weight off a foot before lifting it. Off: pure PD servos
            (the load settles to the compliant distribution, ~1.25-1.45x the best torque with a
            leg lifted, and the joints sag by ``tau / kp``).
        load_rate: how often [Hz] the desired distribution is recomputed (and whenever the set
            of feet on the ground changes).
        load_gain: fraction of the internal-force error the distribution controller corrects
            per control tick (first-order lag of time constant ``tick / load_gain``).
        load_filter: time constant [s] with which the commanded distribution follows the
            desired one (a smooth load transfer when feet join or leave the support).
        load_mu: friction coefficient [-] the desired distribution assumes (the planner's
            conservative 0.5 by default).
        unload_force: sensed force [N] below which a foot leaves the distribution
            controller's contact set and a foot being unloaded before a lift (weight shift)
            counts as unloaded; the desired distribution gives every supporting foot at least
            twice this.
        unload_time: longest wait [s] for that weight shift before the leg is lifted anyway.
        max_duration: cap [s] on the simulated time of one command (its planned duration,
            settle included) and of one ``hold``: a longer one raises ``InvalidInput`` before
            anything moves (:mod:`athlete_opt.sim.bounds`), so no call simulates more than
            this plus the monitor's 30 s time-out.

    Raises:
        InvalidInput: a threshold that is not a finite number of the right sign.
    """

    tilt: float = 0.35
    fall_speed: float = 0.05
    slip: float = 0.03
    torque_grace: float = 0.3
    yield_tolerance: float = 0.02
    tracking: float = 0.2
    tracking_grace: float = 0.5
    final_tracking: float = 0.05
    foot: float = 0.03
    touch_force: float = 300.0
    splay: float = 0.015
    settle: float = 0.5
    reset_settle: float = 1.0
    load_distribution: bool = True
    load_rate: float = 5.0
    load_gain: float = 0.05
    load_filter: float = 0.2
    load_mu: float = 0.5
    unload_force: float = 100.0
    unload_time: float = 2.0
    max_duration: float = 600.0

    def __post_init__(self) -> None:
        for name in (
            "tilt",
            "fall_speed",
            "slip",
            "torque_grace",
            "yield_tolerance",
            "tracking",
            "tracking_grace",
            "final_tracking",
            "foot",
            "touch_force",
            "splay",
            "settle",
            "reset_settle",
            "load_rate",
            "load_gain",
            "load_filter",
            "load_mu",
            "unload_force",
            "unload_time",
            "max_duration",
        ):
            v = getattr(self, name)
            ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
            if not ok or not math.isfinite(float(v)) or float(v) < 0.0:
                raise InvalidInput(f"Limits.{name} must be a finite number >= 0, got {v!r}")
        if not isinstance(self.load_distribution, (bool, np.bool_)):
            raise InvalidInput(
                f"Limits.load_distribution must be True or False, got {self.load_distribution!r}"
            )
        if self.load_rate <= 0.0 or not 0.0 < self.load_gain <= 1.0:
            raise InvalidInput(
                f"Limits.load_rate must be > 0 [Hz] and load_gain in (0, 1], got "
                f"{self.load_rate!r} and {self.load_gain!r}"
            )
        if self.unload_force >= self.touch_force:
            raise InvalidInput(
                f"Limits.unload_force ({self.unload_force} N) must be below touch_force "
                f"({self.touch_force} N): the contact set needs the hysteresis"
            )
