"""The onboard computer as the controllers see it: measurements in, joint references out.

The onboard controllers (:mod:`athlete_opt.sim.controllers`) talk to the robot only through
:class:`Onboard`, a small ``typing.Protocol`` the :class:`~athlete_opt.sim.simulator.Simulator`
implements: the measured state (:class:`Measurement`: chassis pose and feet by forward
kinematics of the encoders, force sensors with their drift), the servos' limits and measured
torques, the local map's ground normals, the current references and the control tick, an event
log, and the weight-distribution controller's state (:class:`Loads`). They never read the
simulator's ground truth (true contact forces, fault state) nor its private integration state.
This module sits below both the simulator and the controllers, so neither imports the other's
internals and there is no import circle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.sim.servos import Servos

__all__ = ["Loads", "Measurement", "Onboard"]


@dataclass(frozen=True, eq=False)
class Measurement:
    """What the onboard controller knows at a tick (exact kinematics, drifting force sensors).

    Attributes:
        base: chassis placement.
        rpy: chassis roll, pitch, yaw [rad].
        feet: foot frame positions ``(6, 3)`` [m].
        headings: world yaw of each wheel's rolling direction ``(6,)`` [rad].
        axles: wheel axle directions ``(6, 3)``.
        sensed: force-sensor normal force per leg ``(6,)`` [N] (true + bias).
        com: centre of mass ``(3,)`` [m].
        base_velocity: chassis linear velocity, world frame ``(3,)`` [m/s].
        base_rate: chassis angular velocity, world frame ``(3,)`` [rad/s].
    """

    base: pin.SE3
    rpy: np.ndarray
    feet: np.ndarray
    headings: np.ndarray
    axles: np.ndarray
    sensed: np.ndarray
    com: np.ndarray
    base_velocity: np.ndarray
    base_rate: np.ndarray


class Loads(Protocol):
    """The weight-distribution controller's state the motion controllers use.

    Attributes:
        unload: legs a controller is shifting the weight off (it adds and clears them).
        contact: ``(6,)`` the contact set (force sensors, with hysteresis).
        desired: ``(6, 3)`` desired contact forces [N].
        support: the feet of ``desired`` (empty: no valid distribution).
    """

    unload: set[int]
    contact: np.ndarray
    desired: np.ndarray
    support: tuple[int, ...]

    def lift(self, leg: int) -> None:
        """The weight shift off marked ``leg`` is over: its foot is going up."""

    def release(self, leg: int) -> None:
        """Clear the mark of ``leg``, which is up (it leaves the contact set)."""


class Onboard(Protocol):
    """The onboard computer: what a controller may read and do.

    Attributes:
        robot: the robot model (kinematics, limits, closed-form leg IK).
        tick: control period [s].
        servos: the servos (their limits and gains: ``leg_slices``, ``vlim``, ``limit``,
            ``wheel``).
        weight: the robot's weight [N].
        wheel_radius: the nominal wheel radius [m] (what the controller believes).
        steering_error: ``(6,)`` [rad] the steering encoders' miscalibration (the reality
            gap: a controller that steers a wheel to ``h`` turns it to ``h + error``).
        roll_shape: the stance shape consecutive rolls keep (None: none yet).
        loads: the weight-distribution controller's state.
        load_distribution: whether the weight-distribution controller runs.
    """

    robot: AthleteModel
    tick: float
    servos: Servos
    weight: float
    wheel_radius: float
    steering_error: np.ndarray
    roll_shape: np.ndarray | None
    loads: Loads

    @property
    def load_distribution(self) -> bool:
        """Whether the weight-distribution controller runs."""
        ...

    @property
    def q(self) -> np.ndarray:
        """Measured configuration ``(nq,)`` (encoders; the chassis pose from odometry)."""
        ...

    @property
    def q_ref(self) -> np.ndarray:
        """Current joint references ``(42,)`` [rad], in the order of ``v[6:]``."""
        ...

    def measure(self) -> Measurement:
        """The measured state now (cached within a control tick)."""
        ...

    def sensed(self, leg: int) -> float:
        """Force-sensor reading of ``leg`` [N]."""
        ...

    def sensed_forces(self) -> np.ndarray:
        """Force-sensor readings ``(6,)`` [N]."""
        ...

    def tau_measured(self) -> np.ndarray:
        """Joint torques ``(42,)`` [N m] the servos report (motor currents), ``v[6:]`` order."""
        ...

    def ground_normals(self) -> np.ndarray:
        """Terrain normals ``(6, 3)`` under the wheels (the local map)."""
        ...

    def event(self, text: str) -> None:
        """Log a notable event at the current time."""
        ...
