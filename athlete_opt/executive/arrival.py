"""What "at the goal" means to the executive: the chassis there, every foot settled, supported.

A run reports ``Status.OK`` only when the robot stands at its goal the way the move planner
ends a plan (:func:`athlete_opt.moves.search.settled`): the chassis within ``goal_tolerance``
of the goal, every foot down and none more than the planner's settle tolerance behind its
place in the nominal hexagon of the final chassis pose (along the direction of travel; the
planner's own definition, called here, not copied), and the stance statically stable with
the executive's support margin. The chassis can be there while a foot is not: a partial move
plan executed to the frame's end leaves a leg stretched behind, e.g. below a ledge the others
have climbed. The chassis reactor then asks the move reactor for a settling plan at the goal
(``move.settle``) and checks again (:func:`check_arrival`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from athlete_opt.geometry import Pose2
from athlete_opt.moves.generate import end_lag
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.search import settled
from athlete_opt.moves.settings import MoveBudget
from athlete_opt.robot import AthleteModel
from athlete_opt.stability import support_margin
from athlete_opt.stance import Stance
from athlete_opt.terrain import Terrain

__all__ = [
    "SETTLE_BACK",
    "SETTLE_TOLERANCE",
    "Arrival",
    "check_arrival",
    "settle_poses",
]

SETTLE_TOLERANCE: float = MoveBudget.settle_tolerance
"""How far [m] a foot may lag behind its place at the end of a plan: the move planner's
default (:class:`~athlete_opt.moves.settings.MoveBudget`), which the executive's move plans use."""

SETTLE_BACK = 0.1
"""Length [m] of the short straight chassis path ending at the final pose that carries the
direction of travel into the settle test and the settling plan (:func:`settle_poses`)."""


def settle_poses(pose: Pose2, direction: Sequence[float] | np.ndarray | None) -> list[Pose2]:
    """The chassis path [world, m] that ends at ``pose`` heading along ``direction``.

    Two poses, :data:`SETTLE_BACK` apart along the unit xy ``direction`` of travel (the
    chassis keeps its yaw); ``pose`` alone when there is no direction (then "behind" is
    against the chassis heading, as for a one-pose :class:`~athlete_opt.moves.path.ChassisPath`).
    """
    if direction is None:
        return [pose]
    u = np.asarray(direction, dtype=float)[:2]
    n = float(np.linalg.norm(u))
    if not np.isfinite(n) or n < 1e-9:
        return [pose]
    u = u / n
    back = Pose2(pose.x - SETTLE_BACK * float(u[0]), pose.y - SETTLE_BACK * float(u[1]), pose.yaw)
    return [back, pose]


@dataclass(frozen=True)
class Arrival:
    """The robot against its goal (see the module docstring).

    Attributes:
        distance: chassis (xy) to the goal [m].
        tolerance: ``goal_tolerance`` [m].
        contacts: ``(6,)`` feet down.
        lags: ``(6,)`` how far [m] each foot is behind its place in the nominal hexagon of the
            chassis pose, along ``direction``
            (:func:`~athlete_opt.moves.generate.end_lag`).
        drops: ``(6,)`` how far [m] each foot stands below the ground at its place (NaN
            where the terrain there is unknown or none was given).
        settle_tolerance: the largest lag [m] a settled foot may have.
        settled: the move planner's verdict (:func:`~athlete_opt.moves.search.settled`).
        margin: support margin [m] of the stance.
        required_margin: the executive's ``margin`` [m].
        direction: ``(2,)`` unit direction of travel (world xy) "behind" is measured along.
    """

    distance: float
    tolerance: float
    contacts: np.ndarray
    lags: np.ndarray
    drops: np.ndarray
    settle_tolerance: float
    settled: bool
    margin: float
    required_margin: float
    direction: np.ndarray

    @property
    def near(self) -> bool:
        """The chassis within ``tolerance`` of the goal."""
        return self.distance <= self.tolerance

    @property
    def stable(self) -> bool:
        """The stance keeps the required support margin."""
        return self.margin >= self.required_margin - 1e-9

    @property
    def ok(self) -> bool:
        """Near, settled and stable: what ``Status.OK`` promises."""
        return self.near and self.settled and self.stable

    @property
    def unsettled_legs(self) -> list[int]:
        """The legs in the air or lagging past the settle tolerance."""
        return [
            i
            for i in range(len(self.lags))
            if not self.contacts[i] or self.lags[i] > self.settle_tolerance
        ]

    def describe(self) -> str:
        """In words, with figures: why the robot is not (or is) at its goal."""
        parts = []
        if not self.near:
            parts.append(
                f"the chassis is {self.distance:.2f} m from the goal (tolerance "
                f"{self.tolerance:.2f} m)"
            )
        legs = []
        for i in self.unsettled_legs:
            if not self.contacts[i]:
                legs.append(f"leg {i} in the air")
                continue
            drop = float(self.drops[i])
            below = f", {drop:.2f} m below it" if np.isfinite(drop) and drop > 0.05 else ""
            legs.append(f"leg {i} {self.lags[i]:.2f} m behind its place{below}")
        if legs:
            parts.append(
                "feet not settled (at most "
                f"{self.settle_tolerance:.2f} m behind their places in the hexagon of the final "
                "chassis pose): " + "; ".join(legs)
            )
        if not self.stable:
            parts.append(
                f"support margin {self.margin:.3f} m below the required "
                f"{self.required_margin:.3f} m"
            )
        if not parts:
            return (
                f"at the goal ({self.distance:.2f} m), six feet settled, support margin "
                f"{self.margin:.2f} m"
            )
        return "; ".join(parts)


def check_arrival(
    robot: AthleteModel,
    stance: Stance,
    goal_xy: Sequence[float] | np.ndarray,
    tolerance: float,
    margin: float,
    direction: Sequence[float] | np.ndarray | None = None,
    terrain: Terrain | None = None,
    settle_tolerance: float = SETTLE_TOLERANCE,
) -> Arrival:
    """How ``stance`` stands against the goal ``goal_xy`` (world [m]).

    Args:
        robot: the robot model.
        stance: the measured stance.
        goal_xy: the goal ``(x, y)`` [m].
        tolerance: distance [m] of the chassis to the goal that counts as there.
        margin: support margin [m] the stance must keep.
        direction: unit xy direction of travel (None: the chassis heading).
        terrain: the ground, to report how far below its place a foot stands (optional).
        settle_tolerance: the move planner's settle tolerance [m].
    """
    pose = stance.pose2
    path = ChassisPath(settle_poses(pose, direction))
    lags = np.asarray(end_lag(robot, stance, path), dtype=float)
    drops = np.full(len(lags), np.nan)
    if terrain is not None:
        places = robot.nominal_foot_xy(pose)
        ground = np.asarray(terrain.height_at(places, outside="nan"), dtype=float)
        drops = ground - stance.feet[:, 2]
    distance = float(np.linalg.norm(np.asarray(pose.xy, dtype=float) - np.asarray(goal_xy)))
    return Arrival(
        distance=distance,
        tolerance=float(tolerance),
        contacts=np.asarray(stance.contacts, dtype=bool).copy(),
        lags=lags,
        drops=drops,
        settle_tolerance=float(settle_tolerance),
        settled=settled(robot, stance, path, settle_tolerance),
        margin=float(support_margin(stance)),
        required_margin=float(margin),
        direction=np.asarray(path.direction_at(path.length), dtype=float),
    )
