"""What the simulator reports: the robot's state, a telemetry log and the result of a command."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.commands import Command
from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

__all__ = ["ExecutionResult", "RobotState", "Telemetry", "rpy_of"]


def rpy_of(rotation: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw ``(3,)`` [rad] of a rotation matrix (``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    return np.asarray(pin.rpy.matrixToRpy(np.asarray(rotation, dtype=float)), dtype=float)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class RobotState:
    """The robot at one instant, as the simulator knows it (ground truth unless said otherwise).

    Attributes:
        t: simulated time [s] since the last ``reset``.
        q: configuration ``(nq,)`` (free flyer ``x y z qx qy qz qw``, then the 42 joints).
        v: generalized velocity ``(nv,)`` (base twist in the base frame, then joint rates).
        base: chassis placement (``pinocchio.SE3``, world frame).
        base_rpy: chassis roll, pitch, yaw ``(3,)`` [rad].
        feet: ``(6, 3)`` foot frame positions [m] (``leg{i}_foot``: the wheel contact point when
            the fork points down), world frame.
        contacts: ``(6,)`` bool, the wheel carries more than ``ContactParams.contact_threshold``.
        contact_forces: ``(6, 3)`` true ground reaction on each wheel [N], world frame.
        sensed_forces: ``(6,)`` normal force the leg's force sensor reads [N] (true + drift).
        tau: joint torques ``(nv,)`` [N m] applied by the servos (0 on the base rows).
        com: whole-robot centre of mass ``(3,)`` [m].
        robot: the robot model (for :meth:`to_stance`).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    base: pin.SE3
    base_rpy: np.ndarray
    feet: np.ndarray
    contacts: np.ndarray
    contact_forces: np.ndarray
    sensed_forces: np.ndarray
    tau: np.ndarray
    com: np.ndarray
    robot: AthleteModel = field(repr=False)

    def __post_init__(self) -> None:
        for name in (
            "q",
            "v",
            "base_rpy",
            "feet",
            "contacts",
            "contact_forces",
            "sensed_forces",
            "tau",
            "com",
        ):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        object.__setattr__(self, "base", pin.SE3(self.base))

    @property
    def pose2(self) -> Pose2:
        """The chassis pose projected on the ground."""
        t = self.base.translation
        return Pose2(float(t[0]), float(t[1]), float(self.base_rpy[2]))

    @property
    def tilt(self) -> float:
        """Angle [rad] between the chassis z axis and world up."""
        return float(math.acos(np.clip(self.base.rotation[2, 2], -1.0, 1.0)))

    def to_stance(self) -> Stance:
        """The measured stance (feet by forward kinematics, contacts as sensed by the physics)."""
        return self.robot.stance_from_q(self.q, self.contacts)

    def __repr__(self) -> str:
        p = self.base.translation
        return (
            f"RobotState(t={self.t:.3f} s, base=({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m, "
            f"rpy={np.round(np.degrees(self.base_rpy), 2).tolist()} deg, "
            f"contacts={self.contacts.astype(int).tolist()})"
        )


@dataclass(frozen=True, eq=False)
class Telemetry:
    """A log of the robot at a fixed rate (``rate`` [Hz]); arrays have one row per sample.

    Attributes:
        t: sample times ``(n,)`` [s] (simulated, since the last reset).
        base_xyz: chassis position ``(n, 3)`` [m].
        base_rpy: chassis roll, pitch, yaw ``(n, 3)`` [rad].
        q: configurations ``(n, nq)``.
        tau: joint torques ``(n, nv)`` [N m].
        effort_limit: torque limits ``(nv,)`` [N m] (0 on the base rows), for plots.
        contact_forces: ground reactions ``(n, 6, 3)`` [N].
        contacts: ``(n, 6)`` bool.
        feet: foot positions ``(n, 6, 3)`` [m].
        com: centre of mass ``(n, 3)`` [m].
        rate: sampling rate [Hz].
    """

    t: np.ndarray
    base_xyz: np.ndarray
    base_rpy: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    effort_limit: np.ndarray
    contact_forces: np.ndarray
    contacts: np.ndarray
    feet: np.ndarray
    com: np.ndarray
    rate: float

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def torque_ratio(self) -> np.ndarray:
        """``|tau| / limit`` ``(n, nv - 6)`` [-] of the joints."""
        return np.abs(self.tau[:, 6:]) / self.effort_limit[6:]

    @classmethod
    def concat(cls, logs: Sequence[Telemetry]) -> Telemetry:
        """Join logs (e.g. of a sequence of commands) in time order.

        Samples not later than the previous log's last one are dropped (a command's first
        sample repeats the previous command's last).

        Raises:
            InvalidInput: no logs, or logs at different rates.
        """
        logs = [lg for lg in logs if lg is not None]
        if not logs:
            raise InvalidInput("Telemetry.concat needs at least one log")
        if len({lg.rate for lg in logs}) > 1:
            raise InvalidInput("Telemetry.concat: the logs have different rates")
        names = (
            "t",
            "base_xyz",
            "base_rpy",
            "q",
            "tau",
            "contact_forces",
            "contacts",
            "feet",
            "com",
        )
        # a command's first sample repeats the previous command's last one: keep it once
        keep, last = [], -math.inf
        for lg in logs:
            keep.append(lg.t > last + 1e-9)
            if len(lg):
                last = max(last, float(lg.t[-1]))
        return cls(
            **{
                n: np.concatenate([getattr(lg, n)[k] for lg, k in zip(logs, keep, strict=True)])
                for n in names
            },
            effort_limit=logs[0].effort_limit,
            rate=logs[0].rate,
        )


@dataclass(frozen=True, eq=False)
class ExecutionResult:
    """The outcome of a command (or of ``Simulator.hold``).

    Attributes:
        status: ``Status.OK``, or why not: ``TIPPED`` (the chassis tilted beyond the limit,
            touched the ground, or the centre of mass left the support polygon while the base
            fell), ``TORQUE_LIMIT`` (a servo stayed saturated longer than the grace period: the
            command was aborted), ``SLIPPED`` (a loaded wheel slid farther than the slip limit),
            ``TRACKING_ERROR`` (joints or a foot did not reach their references, a foot found
            no ground, or a wheel left the terrain map: the command was aborted),
            ``UNREACHABLE`` (the onboard IK found no reference, or a step or roll would end
            off the terrain map: nothing moved),
            ``REFUSED`` (force-sensor drift: nothing moved; send ``Recalibrate``), ``FAILED``
            (a random command failure: the command stopped part-way).
        state: the robot at the end.
        telemetry: the log during the command.
        duration: simulated time the command took [s].
        wall_time: wall-clock time of the simulation [s].
        message: what happened, in words with figures.
        command: the command executed (``None`` for ``hold``).
        drift: ``(3,)`` [m] end chassis position minus where the command meant it to be (world
            frame; for a ``JointMove``, relative to the start position).
        drift_yaw: end chassis yaw minus the intended one [rad].
        slip: ``(6,)`` distance [m] each wheel slid on the ground during the command.
        max_torque_ratio: largest ``|tau| / limit`` over the joints and the command [-].
        events: ``(t, text)`` of notable events (touch-downs, phase changes, faults).
        legs: the legs the status is about: for ``REFUSED`` the legs whose force sensors
            drifted (what to ``Recalibrate``); empty otherwise.
    """

    status: Status
    state: RobotState
    telemetry: Telemetry
    duration: float
    wall_time: float
    message: str
    command: Command | None
    drift: np.ndarray
    drift_yaw: float
    slip: np.ndarray
    max_torque_ratio: float
    events: tuple[tuple[float, str], ...] = ()
    legs: tuple[int, ...] = ()

    @property
    def success(self) -> bool:
        """True only for ``Status.OK``."""
        return self.status is Status.OK

    @property
    def solve_time(self) -> float:
        """Wall-clock time [s] (the same as :attr:`wall_time`)."""
        return self.wall_time

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.duration / self.wall_time if self.wall_time > 0 else math.inf

    def __repr__(self) -> str:
        what = self.command.describe() if self.command is not None else "HOLD"
        return (
            f"ExecutionResult({self.status.name}, {what}, duration={self.duration:.2f} s, "
            f"wall={self.wall_time:.2f} s, drift={np.round(self.drift, 3).tolist()} m, "
            f"message={self.message!r})"
        )
