"""Control-flow signals of the executive: what ends a run or restarts a level from above.

A reactor that cannot reach its goal says so in its return value (an
:class:`~athlete_opt.executive.reactors.handoff.Outcome`); the signals below are for what no
level below the route can answer and therefore crosses levels: the robot tipped, it cannot
move any more, the run's budget is spent, the operator changed the goal, or the route reactor
found a clearly cheaper route. They are not errors (nothing is wrong with the caller's input),
so they are not :class:`~athlete_opt.errors.AthleteOptError`; :meth:`Executive.run
<athlete_opt.executive.Executive.run>` turns each into the run's status.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GoalChanged", "OutOfBudget", "Reroute", "RunSignal", "Stuck", "Tipped"]


class RunSignal(Exception):
    """Base of the executive's control-flow signals."""


class Tipped(RunSignal):
    """The robot tipped over executing a command: the run ends (``Status.TIPPED``)."""


class Stuck(RunSignal):
    """The robot cannot execute anything any more (recalibration keeps failing)."""


class OutOfBudget(RunSignal):
    """The run spent a counted budget (``Status.TIMEOUT``).

    Its chassis goals (``max_cycles``) or its move planners' search expansions
    (``move_budget``).
    """


class Reroute(RunSignal):
    """The refined route map has a clearly cheaper route than the one being followed."""


class GoalChanged(RunSignal):
    """The operator changed the route goal (raised in a review, caught by the route reactor).

    Attributes:
        goal: the new goal ``(2,)`` [m], world frame.
        waypoints: new waypoints ``[(x, y), ...]`` [m], or None to keep the run's.
    """

    def __init__(self, goal: np.ndarray, waypoints: list[tuple[float, float]] | None = None):
        super().__init__("goal changed")
        self.goal = np.asarray(goal, dtype=float)
        self.waypoints = None if waypoints is None else [tuple(map(float, w)) for w in waypoints]
