"""What a run of the executive reports: its replanning events and its result."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from athlete_opt import commands as cmd
from athlete_opt.executive.link import LinkResult
from athlete_opt.executive.plandb import PlanDatabase
from athlete_opt.status import Status

__all__ = ["ExecutiveResult", "Replan"]


@dataclass
class Replan:
    """One replanning event.

    Attributes:
        level: the reactor that replanned (``route``, ``chassis``, ``move``, ``cspace``).
        cause: ``goal_failed``, ``state_changed``, ``operator``, ``command_failed``,
            ``refused``, ``map_changed``, ``goal_relaxed``, ``start_infeasible``, ``resumed``,
            ``dry_run_failed``, ``invalid_command``, ``unsettled`` (at the goal, feet not settled).
        detail: what happened, in words.
        t: mission time [s] when it happened.
    """

    level: str
    cause: str
    detail: str
    t: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {"level": self.level, "cause": self.cause, "detail": self.detail, "t": self.t}


@dataclass
class ExecutiveResult:
    """Outcome of :meth:`Executive.run <athlete_opt.executive.Executive.run>`.

    Attributes:
        status: ``OK`` when the robot reached the goal; else why not (``NO_PATH``,
            ``TIPPED``, ``TIMEOUT`` …).
        commands: the commands executed, in order.
        replans: every replanning event, in order.
        log_path: the plan database's JSON Lines log (None if not logged).
        planning_time: wall time [s] per level (route, chassis, move, cspace).
        simulated_time: simulated seconds of execution.
        min_margin: smallest support margin [m] over the executed plan's stances.
        max_torque_ratio: largest |tau|/limit seen in execution telemetry.
        message: why it stopped.
        db: the plan database.
        results: the robot link's result of every executed command.
        resumed: the run continued a logged run (``resume=True`` on a log with an open goal).
        dry_runs: suggestions dry-run before review, and how many of them failed
            (``{"suggestions": n, "failed": m, "commands_failed": k}``); zeros without
            ``dry_run``.
        budget: the run's counted budgets and what it spent of them
            (:meth:`~athlete_opt.executive.context.RunContext.budget`: ``move_plans``,
            ``move_expansions`` of ``move_budget`` (None: unbounded), ``move_nodes`` a plan,
            ``chassis_goals`` of ``max_cycles``).
    """

    status: Status
    commands: list[cmd.Command]
    replans: list[Replan]
    log_path: Path | None
    planning_time: dict[str, float]
    simulated_time: float
    min_margin: float
    max_torque_ratio: float
    message: str
    db: PlanDatabase = field(repr=False)
    results: list[LinkResult] = field(default_factory=list, repr=False)
    resumed: bool = False
    dry_runs: dict[str, int] = field(default_factory=dict)
    budget: dict[str, int | None] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the goal was reached."""
        return self.status is Status.OK

    def counts(self) -> dict[str, int]:
        """Executed commands by kind."""
        out: dict[str, int] = {}
        for c in self.commands:
            out[c.kind] = out.get(c.kind, 0) + 1
        return out

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary (what ``athlete-opt demo`` writes to summary.json)."""
        causes: dict[str, int] = {}
        for r in self.replans:
            causes[f"{r.level}:{r.cause}"] = causes.get(f"{r.level}:{r.cause}", 0) + 1
        out = {
            "success": self.success,
            "status": self.status.value,
            "message": self.message,
            "commands_by_kind": self.counts(),
            "n_commands": len(self.commands),
            "replans": len(self.replans),
            "replan_causes": causes,
            "simulated_time_s": round(self.simulated_time, 3),
            "planning_time_s": {k: round(v, 4) for k, v in self.planning_time.items()},
            "min_margin_m": round(self.min_margin, 4) if math.isfinite(self.min_margin) else None,
            "max_torque_ratio": round(self.max_torque_ratio, 4),
            "log_path": str(self.log_path) if self.log_path else None,
        }
        if self.budget:
            out["budget"] = dict(self.budget)
        if self.resumed:
            out["resumed"] = True
        if self.dry_runs:
            out["dry_runs"] = dict(self.dry_runs)
        return out
