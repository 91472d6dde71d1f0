"""Result types of the C-space layer: joint trajectories of steps, shifts and rolls.

Every trajectory carries full-robot samples: ``t`` ``(N,)`` [s], ``q`` ``(N, nq)`` (Pinocchio
order, free flyer first) and ``v`` ``(N, nv)``, consistent with the simulator's cubic Hermite
interpolation between samples. :meth:`JointTrajectory.as_command` turns it into the
:class:`~athlete_opt.commands.JointMove` the simulator executes (the moved legs' six joints
each, leg by leg; wheel angles are not part of a ``JointMove`` and are kept in
``wheel_angles``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from athlete_opt.commands import JointMove
from athlete_opt.errors import NoSolutionFound
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

__all__ = ["JointTrajectory", "RollTrajectory", "ShiftTrajectory", "StepTrajectory"]


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols))


@dataclass(kw_only=True)
class JointTrajectory:
    """A full-robot joint trajectory (base class of the step, shift and roll results).

    Attributes:
        status: ``Status.OK`` or why not.
        t: ``(N,)`` sample times [s], from 0.
        q: ``(N, nq)`` full configurations.
        v: ``(N, nv)`` full velocities (base twist in the base frame first).
        legs: the legs whose joints the trajectory moves (the ``JointMove`` columns).
        wheel_angles: ``(N, 6)`` wheel joint angles [rad].
        solve_time: total planning time [s] (wall clock).
        cpu_time: the process CPU time of the planning [s] (less sensitive to a shared
            machine than ``solve_time``).
        message: what happened (figures and units).
        label: text for the ``JointMove``.
        robot: the robot (needed by :meth:`as_command`).
    """

    status: Status
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: _empty(0))
    v: np.ndarray = field(default_factory=lambda: _empty(0))
    legs: tuple[int, ...] = ()
    wheel_angles: np.ndarray = field(default_factory=lambda: _empty(6))
    solve_time: float = 0.0
    cpu_time: float = 0.0
    message: str = ""
    label: str = ""
    robot: Any = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        """True if :attr:`status` is OK."""
        return self.status.success

    @property
    def duration(self) -> float:
        """Duration [s] (0 for a failed plan)."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def n_points(self) -> int:
        """Number of samples N."""
        return int(len(self.t))

    def leg_q(self, leg: int) -> np.ndarray:
        """Joint angles ``(N, 6)`` [rad] of ``leg`` along the trajectory."""
        return self.q[:, self.robot.q_indices(leg)]

    def as_command(self) -> JointMove:
        """The :class:`~athlete_opt.commands.JointMove` of the moved legs.

        Raises:
            NoSolutionFound: the trajectory failed (its status and message say why).
        """
        if not self.success or len(self.t) < 2:
            raise NoSolutionFound(
                f"no trajectory to execute: status {self.status.value}: {self.message}"
            )
        robot: AthleteModel = self.robot
        qi = np.concatenate([robot.q_indices(i) for i in self.legs])
        vi = np.concatenate([robot.v_indices(i) for i in self.legs])
        return JointMove(
            legs=tuple(self.legs),
            t=self.t - self.t[0],
            q=self.q[:, qi],
            v=self.v[:, vi],
            label=self.label,
        )


@dataclass(kw_only=True)
class StepTrajectory(JointTrajectory):
    """A step of one leg: lift-off, swing and touch-down (the output of ``plan_step``).

    Attributes:
        leg: the swing leg.
        target: ``(3,)`` foot target [m].
        a: ``(N, nv)`` accelerations: ``a[k]`` is the (constant) acceleration on
            ``[t_k, t_{k+1})`` (the last row repeats the last interval's).
        foot: ``(N, 3)`` swing-foot positions [m].
        seed_time: OMPL seeding time [s] (all attempts).
        smooth_time: NLP build and solve time [s] (all attempts).
        verify_time: dense verification time [s] (all attempts).
        seed_cpu_time / smooth_cpu_time / verify_cpu_time: the same phases in process CPU
            time [s].
        min_clearance: smallest distance [m] between the swing leg's links (and its wheel,
            away from lift-off and touch-down) and the terrain, on the dense check.
        max_torque_ratio: largest ``|tau_j| / tau_max_j`` of the swing leg along the
            trajectory (Pinocchio RNEA, both ends of every interval).
        stance_torque_ratio: largest torque ratio of the five stance legs (contact-force QP of
            ``athlete_opt.stability``), NaN if that check was skipped.
        seed_path: ``(M, 6)`` the seed joint path of the final attempt [rad].
        dense_t / clearance / torque_ratio: the dense check's times [s], clearance [m] and
            torque ratios, for plots. The clearance is exact below
            ``trajectory.step.CLEARANCE_EXACT_BELOW`` (0.1 m); a sample whose links are all
            provably farther holds that value (a lower bound).
        attempts: seeds tried.
        log: why each failed attempt was rejected.
        planner / solver: the backends used.
        iterations: NLP iterations of the final solve.
        start: the start stance.
    """

    leg: int = -1
    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    a: np.ndarray = field(default_factory=lambda: _empty(0))
    foot: np.ndarray = field(default_factory=lambda: _empty(3))
    seed_time: float = 0.0
    smooth_time: float = 0.0
    verify_time: float = 0.0
    seed_cpu_time: float = 0.0
    smooth_cpu_time: float = 0.0
    verify_cpu_time: float = 0.0
    min_clearance: float = float("nan")
    max_torque_ratio: float = float("nan")
    stance_torque_ratio: float = float("nan")
    seed_path: np.ndarray = field(default_factory=lambda: _empty(6))
    dense_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    clearance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torque_ratio: np.ndarray = field(default_factory=lambda: np.zeros(0))
    attempts: int = 0
    log: list[str] = field(default_factory=list)
    planner: str = ""
    solver: str = ""
    iterations: int = 0
    start: Stance | None = field(default=None, repr=False)

    @property
    def final_stance(self) -> Stance:
        """The stance after the step: the foot on the target, in contact.

        Raises:
            NoSolutionFound: the step failed.
        """
        from athlete_opt.stance import Stance

        if not self.success or self.start is None:
            raise NoSolutionFound(f"step failed ({self.status.value}): {self.message}")
        s = self.start
        feet = s.feet.copy()
        feet[self.leg] = self.foot[-1]
        contacts = s.contacts.copy()
        contacts[self.leg] = True
        q = self.q[-1]
        return Stance(s.chassis, feet, contacts, q, s.robot.com(q), s.normals, s.robot)


@dataclass(kw_only=True)
class ShiftTrajectory(JointTrajectory):
    """A chassis shift with every foot fixed (the output of ``plan_shift``).

    Attributes:
        chassis: ``(N, 7)`` chassis placements (x, y, z, qx, qy, qz, qw).
        max_joint_speed_ratio: largest ``|v_j| / v_max_j`` [-].
        max_torque_ratio: largest joint torque ratio of the contact-force QP along the shift
            (NaN if not checked).
        foot_error: largest distance [m] between a foot (forward kinematics) and its fixed
            position.
        start / end: the stances at both ends.
    """

    chassis: np.ndarray = field(default_factory=lambda: _empty(7))
    max_joint_speed_ratio: float = float("nan")
    max_torque_ratio: float = float("nan")
    foot_error: float = float("nan")
    start: Stance | None = field(default=None, repr=False)
    end: Stance | None = field(default=None, repr=False)


@dataclass(kw_only=True)
class RollTrajectory(JointTrajectory):
    """A roll: wheels turning, legs following the terrain, scheduled lifts (``plan_roll``).

    Attributes:
        chassis: ``(N, 7)`` chassis placements.
        feet: ``(N, 6, 3)`` foot positions [m].
        contacts: ``(N, 6)`` bool, feet in contact.
        distance: ``(N,)`` distance rolled along the path [m].
        phase: ``(N,)`` str: ``"steer"``, ``"roll"``, ``"lift"`` or ``"put_down"``.
        max_joint_speed_ratio: largest ``|v_j| / v_max_j`` [-] (wheels included).
        max_torque_ratio: largest joint torque ratio of the contact-force QP (NaN if not
            checked).
        min_clearance: smallest clearance [m] of the legs to the terrain on the dense check.
        start / end: the stances at both ends.
    """

    chassis: np.ndarray = field(default_factory=lambda: _empty(7))
    feet: np.ndarray = field(default_factory=lambda: np.zeros((0, 6, 3)))
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, 6), bool))
    distance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    phase: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype="<U8"))
    max_joint_speed_ratio: float = float("nan")
    max_torque_ratio: float = float("nan")
    min_clearance: float = float("nan")
    start: Stance | None = field(default=None, repr=False)
    end: Stance | None = field(default=None, repr=False)
