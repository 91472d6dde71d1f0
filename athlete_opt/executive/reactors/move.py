"""The move reactor: commands (rolls, steps, shifts, turns) that follow a piece of chassis plan.

Its goal (:class:`~athlete_opt.executive.reactors.handoff.FrameGoal`) is a prefix of the
chassis plan. It plans a move plan (:class:`athlete_opt.moves.MovePlanner`), posts its commands
on the leg and frame timelines and hands the plan to the C-space reactor; when that does not
run to the end (an aborted command, a slip, a rejected suggestion), it replans from the actual
state, ``max_retries`` times at most before failing its goal upward.
"""

from __future__ import annotations

import numpy as np

from athlete_opt import commands as cmd
from athlete_opt.executive.context import RunContext
from athlete_opt.executive.plandb import TokenStatus
from athlete_opt.executive.reactors import cspace
from athlete_opt.executive.reactors.handoff import CommandsGoal, FrameGoal, Outcome
from athlete_opt.executive.signals import OutOfBudget
from athlete_opt.geometry import Pose2
from athlete_opt.moves import MovePlan
from athlete_opt.stance import Stance
from athlete_opt.status import Status

__all__ = ["achieve", "plan_moves"]


def plan_moves(ctx: RunContext, goal: FrameGoal, stance: Stance, poses: list[Pose2]) -> MovePlan:
    """A move plan from ``stance`` along ``poses`` on the goal's terrain.

    Each plan may spend ``move_nodes`` search expansions, and all the plans of a run
    ``move_budget`` together (the last one gets what is left): counted, so the run stops at
    the same plan on any machine.

    Raises:
        OutOfBudget: the run's ``move_budget`` is spent.
    """
    from athlete_opt.moves import MovePlanner

    nodes = ctx.settings.move_nodes
    budget = ctx.settings.move_budget
    if budget is not None:
        left = budget - ctx.move_expansions
        if left <= 0:
            raise OutOfBudget(
                f"the run's move-planning budget is spent: {ctx.move_expansions} search "
                f"expansions over {ctx.move_plans} move plans (move_budget={budget}); raise "
                "move_budget, or move the robot by hand past the ground that costs them"
            )
        nodes = min(nodes, left)
    with ctx.timed("move"):
        mp = MovePlanner(ctx.robot, goal.terrain, margin=ctx.settings.margin)
        mplan = mp.plan(
            stance,
            poses,
            max_moves=10,
            timeout=ctx.settings.move_timeout,
            max_nodes=nodes,
            exclude=ctx.excluded_near(stance),
        )
    ctx.move_plans += 1
    ctx.move_expansions += int(mplan.nodes_expanded)
    return mplan


def achieve(ctx: RunContext, goal: FrameGoal) -> Outcome:
    """Bring the chassis along ``goal.poses``; :attr:`Cause.DONE` at their end.

    Raises:
        OutOfBudget: the run's move-planning budget is spent.
        the C-space reactor's signals (``Tipped``, ``Stuck``, ``GoalChanged``).
    """
    failures = 0
    stance, poses = goal.stance, list(goal.poses)
    while True:
        mplan = plan_moves(ctx, goal, stance, poses)
        if not mplan.commands:
            return Outcome.failed(
                mplan.failed_goal or "no move makes progress", where=np.array(poses[-1].xy)
            )
        ctx.progress(
            f"[move] {len(mplan.commands)} commands ({mplan.status.value}, "
            f"{mplan.solve_time:.2f} s)"
        )
        for c, why in zip(mplan.commands, mplan.rationale, strict=True):
            ctx.db.post(
                _leg_timeline(c),
                c.kind,
                {"describe": c.describe(), "why": why},
                owner="move",
                parent=goal.token,
                status=TokenStatus.PLANNED,
            )
        out = cspace.achieve(ctx, CommandsGoal(goal.token, mplan, goal.terrain))
        stance = ctx.stance(goal.terrain)
        if out.achieved:
            if mplan.status is Status.OK:
                return Outcome.done()
            # partial plan executed: continue from the new state towards the frame goal
            failures += 0 if _advanced(mplan) else 1
            last = mplan.failed_goal or "a partial plan made no progress"
        else:
            failures += 1
            ctx.replan("move", out.cause.value, out.reason)
            last = f"{out.cause.value}: {out.reason}"
        if failures > ctx.settings.max_retries:
            return Outcome.failed(
                f"moves failed {failures} times, the last: {last}", where=np.array(poses[-1].xy)
            )
        if ctx.arrived(poses[-1].xy):
            return Outcome.done()
        poses = _from_nearest(poses, stance.pose2)


def _leg_timeline(c: cmd.Command) -> str:
    if isinstance(c, cmd.Step):
        return f"leg{c.leg}"
    return "frame"


def _from_nearest(poses: list[Pose2], here: Pose2) -> list[Pose2]:
    """The remaining plan from the pose nearest ``here`` (which replaces it)."""
    d = [p.distance(here) for p in poses]
    k = int(np.argmin(d))
    rest = poses[k + 1 :]
    return [here, *rest] if rest else [here, poses[-1]]


def _advanced(mplan: MovePlan) -> bool:
    return bool(mplan.progress) and mplan.progress[-1] > 0.05
