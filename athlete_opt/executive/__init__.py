"""Executive: the plan database, the planners' reactors, the operator and the closed loop.

:class:`Executive` (``executive.py``) sets a run up, runs it and reports it; the
:class:`~athlete_opt.executive.context.RunContext` (``context.py``) is what the reactors share;
``reactors/`` holds one module per reactor (route, chassis, move, C-space) and the goals and
outcomes they hand each other; ``signals.py`` the control flow that crosses levels;
``link.py`` the :class:`RobotLink` Protocol the executive drives the robot through;
``plandb.py`` the plan database and its audit log.
"""

from __future__ import annotations

from athlete_opt.executive.context import RunContext
from athlete_opt.executive.executive import Executive, ExecutiveResult, Replan
from athlete_opt.executive.link import RobotLink
from athlete_opt.executive.operator import (
    Action,
    AutoApprove,
    CallbackOperator,
    ConsoleOperator,
    Decision,
    Operator,
    ScriptedOperator,
    Suggestion,
)
from athlete_opt.executive.plandb import (
    TIMELINES,
    PlanDatabase,
    PlanLogError,
    PlanLogExists,
    Token,
    TokenStatus,
    TornLogWarning,
    replay,
)
from athlete_opt.executive.settings import Settings
from athlete_opt.executive.terrain_memory import TerrainMemory, nan_median_filter

__all__ = sorted(
    [
        "Action",
        "AutoApprove",
        "CallbackOperator",
        "ConsoleOperator",
        "Decision",
        "Executive",
        "ExecutiveResult",
        "Operator",
        "PlanDatabase",
        "PlanLogError",
        "PlanLogExists",
        "Replan",
        "RobotLink",
        "RunContext",
        "ScriptedOperator",
        "Settings",
        "Suggestion",
        "TIMELINES",
        "TerrainMemory",
        "Token",
        "TokenStatus",
        "TornLogWarning",
        "nan_median_filter",
        "replay",
    ]
)
