"""Executive: the plan database, the planners' reactors, the operator and the closed loop."""

from __future__ import annotations

from athlete_opt.executive.executive import Executive, ExecutiveResult, Replan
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
from athlete_opt.executive.plandb import TIMELINES, PlanDatabase, Token, TokenStatus, replay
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
        "Replan",
        "ScriptedOperator",
        "Suggestion",
        "TIMELINES",
        "TerrainMemory",
        "Token",
        "TokenStatus",
        "nan_median_filter",
        "replay",
    ]
)
