"""The four reactors of the executive, top to bottom: route, chassis, move, C-space.

Each module has one entry point, ``achieve(ctx, goal) -> Outcome``, takes the goal posted by
the reactor just above it and posts goals only to the reactor just below it (the only reactor
module it imports); the C-space reactor talks to the robot through the run context.
"""

from __future__ import annotations

from athlete_opt.executive.reactors import chassis, cspace, move, route
from athlete_opt.executive.reactors.handoff import (
    Cause,
    ChassisGoal,
    CommandsGoal,
    FrameGoal,
    Outcome,
    RouteGoal,
)

__all__ = sorted(
    [
        "Cause",
        "ChassisGoal",
        "CommandsGoal",
        "FrameGoal",
        "Outcome",
        "RouteGoal",
        "chassis",
        "cspace",
        "move",
        "route",
    ]
)
