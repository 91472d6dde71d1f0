"""The hand-offs between the reactors: the goal each level gets, the outcome it returns.

Each reactor has one entry point, ``achieve(ctx, goal) -> Outcome``: the route reactor gets a
:class:`RouteGoal` from the operator, posts :class:`ChassisGoal` s to the chassis reactor, which
posts :class:`FrameGoal` s to the move reactor, which posts :class:`CommandsGoal` s to the
C-space reactor (which talks to the robot through the run context). Every goal names its token
in the plan database; the outcome says whether it was achieved and, if not, why and where.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from athlete_opt.geometry import Pose2
    from athlete_opt.moves import MovePlan
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = ["Cause", "ChassisGoal", "CommandsGoal", "FrameGoal", "Outcome", "RouteGoal"]


class Cause(StrEnum):
    """Why a goal was not achieved (``DONE`` when it was)."""

    DONE = "done"
    GOAL_FAILED = "goal_failed"  # the level (or the one below) found no way
    OPERATOR = "operator"  # the operator rejected the suggestion
    REFUSED = "refused"  # the motors refused and recalibration did not help
    STATE_CHANGED = "state_changed"  # the robot is not where the plan needs it
    COMMAND_FAILED = "command_failed"  # a command aborted
    DRY_RUN_FAILED = "dry_run_failed"  # the suggestion failed in the dry-run physics
    INVALID_COMMAND = "invalid_command"  # the robot refused a command before moving
    UNSETTLED = "unsettled"  # the chassis at the goal, the feet not settled (or unsupported)


@dataclass(frozen=True)
class Outcome:
    """What a reactor reports to the one above.

    Attributes:
        cause: :attr:`Cause.DONE` when the goal was achieved, else why not.
        reason: in words, with figures.
        where: ``(2,)`` [m] world point where it failed (the route keeps out of it), or None.
        toward: ``(2,)`` [m] the route point just ahead of the robot when it got stuck, or
            None.
    """

    cause: Cause = Cause.DONE
    reason: str = ""
    where: np.ndarray | None = None
    toward: np.ndarray | None = None

    @property
    def achieved(self) -> bool:
        """True when the goal was achieved."""
        return self.cause is Cause.DONE

    @classmethod
    def done(cls, reason: str = "") -> Outcome:
        """The goal was achieved."""
        return cls(Cause.DONE, reason)

    @classmethod
    def failed(
        cls,
        reason: str,
        where: np.ndarray | None = None,
        toward: np.ndarray | None = None,
        cause: Cause = Cause.GOAL_FAILED,
    ) -> Outcome:
        """The goal was not achieved."""
        w = None if where is None else np.asarray(where, dtype=float)
        t = None if toward is None else np.asarray(toward, dtype=float)
        return cls(Cause(cause), reason, w, t)


@dataclass(frozen=True)
class RouteGoal:
    """Reach ``xy`` (the run's goal, world [m]); token ``token`` on the route timeline."""

    token: int
    xy: np.ndarray


@dataclass(frozen=True)
class ChassisGoal:
    """Bring the chassis to ``xy`` (world [m]); ``final``: it is the run's goal itself.

    An intermediate goal (not ``final``) is a point on a coarse route: anywhere within the
    waypoint tolerance will do when the point itself cannot be reached.
    """

    token: int
    xy: np.ndarray
    final: bool = True


@dataclass(frozen=True)
class FrameGoal:
    """Follow the chassis ``poses`` from ``stance`` on the ``terrain`` the cameras saw."""

    token: int
    stance: Stance
    poses: list[Pose2]
    terrain: Terrain


@dataclass(frozen=True)
class CommandsGoal:
    """Have the operator review and the robot execute the move plan ``plan``."""

    token: int
    plan: MovePlan
    terrain: Terrain
