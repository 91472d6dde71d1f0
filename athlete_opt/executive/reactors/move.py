"""The move reactor: commands (rolls, steps, shifts, turns) that follow a piece of chassis plan.

Its goal (:class:`~athlete_opt.executive.reactors.handoff.FrameGoal`) is a prefix of the
chassis plan. It plans a move plan (:class:`athlete_opt.moves.MovePlanner`), posts its commands
on the leg and frame timelines and hands the plan to the C-space reactor; when that does not
run to the end (an aborted command, a slip, a rejected suggestion), it replans from the actual
state, ``max_retries`` times at most before failing its goal upward. At the run's goal the
chassis reactor asks it to settle the feet where the chassis stands (:func:`settle`).
"""

from __future__ import annotations

import numpy as np

from athlete_opt import commands as cmd
from athlete_opt.executive.arrival import SETTLE_TOLERANCE, settle_poses
from athlete_opt.executive.context import RunContext
from athlete_opt.executive.plandb import TokenStatus
from athlete_opt.executive.reactors import cspace
from athlete_opt.executive.reactors.handoff import CommandsGoal, FrameGoal, Outcome
from athlete_opt.executive.signals import OutOfBudget
from athlete_opt.geometry import Pose2
from athlete_opt.moves import MovePlan
from athlete_opt.moves.path import ChassisPath
from athlete_opt.stance import Stance
from athlete_opt.status import Status

__all__ = ["BACK_OFF", "achieve", "back_off", "back_off_poses", "plan_moves", "settle"]

BACK_OFF = 1.0
"""Distance [m] the robot rolls back when no move makes progress from where it stands."""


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
            settle_tolerance=SETTLE_TOLERANCE,  # the tolerance the arrival test checks
        )
    ctx.move_plans += 1
    ctx.move_expansions += int(mplan.nodes_expanded)
    return mplan


def achieve(ctx: RunContext, goal: FrameGoal) -> Outcome:
    """Bring the chassis along ``goal.poses``; :attr:`Cause.DONE` at their end.

    When no move makes progress from where the robot stands, it backs off first
    (:func:`back_off`) and fails the goal.

    Raises:
        OutOfBudget: the run's move-planning budget is spent.
        the C-space reactor's signals (``Tipped``, ``Stuck``, ``GoalChanged``).
    """
    failures = 0
    stance, poses = goal.stance, list(goal.poses)
    path = ChassisPath(poses)
    ctx.travel = np.asarray(path.direction_at(path.length), dtype=float)
    while True:
        mplan = plan_moves(ctx, goal, stance, poses)
        if not mplan.commands:
            why = mplan.failed_goal or "no move makes progress"
            backed = back_off(ctx, goal, stance, poses)
            if backed:
                why = f"{why}; {backed}"
            return Outcome.failed(why, where=np.array(poses[-1].xy))
        out = _execute(ctx, goal, mplan)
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


def settle(ctx: RunContext, goal: FrameGoal) -> Outcome:
    """Settle the feet where the chassis stands; :attr:`Cause.DONE` when the plan ends OK.

    ``goal.poses`` is ignored but for its token: each plan follows the short path that ends
    at the chassis' own pose along the direction of travel (:func:`settle_poses` with
    :attr:`RunContext.travel`), so no roll makes progress and the planner's moves are the
    ones that bring the feet left behind to their places in the final hexagon (steps, and the
    shifts they need), until its settle test holds. Executed like any plan (review, C-space,
    monitoring); replanned from the actual state ``max_retries`` times at most, on the counted
    move budget.

    Raises:
        OutOfBudget: the run's move-planning budget is spent.
        the C-space reactor's signals (``Tipped``, ``Stuck``, ``GoalChanged``).
    """
    failures, last = 0, ""
    stance = goal.stance
    while failures <= ctx.settings.max_retries:
        m = ctx.margin(stance)
        if m < 0.0:
            return Outcome.failed(
                f"no settling plan: the stance is not statically stable (margin {m:.3f} m)"
            )
        mplan = plan_moves(ctx, goal, stance, settle_poses(stance.pose2, ctx.travel))
        if not mplan.commands:
            if mplan.status is Status.OK:
                return Outcome.done("settled already")
            return Outcome.failed(
                f"no settling plan: {mplan.status.value}: {mplan.failed_goal or 'no move'}"
            )
        out = _execute(ctx, goal, mplan)
        stance = ctx.stance(goal.terrain)
        if out.achieved and mplan.status is Status.OK:
            return Outcome.done()
        failures += 1
        if out.achieved:
            last = f"a partial settling plan: {mplan.failed_goal}"
        else:
            ctx.replan("move", out.cause.value, f"settling: {out.reason}")
            last = f"{out.cause.value}: {out.reason}"
    return Outcome.failed(f"settling failed {failures} times, the last: {last}")


def _execute(ctx: RunContext, goal: FrameGoal, mplan: MovePlan) -> Outcome:
    """Post ``mplan``'s commands on the leg and frame timelines; the C-space reactor's outcome."""
    ctx.progress(
        f"[move] {len(mplan.commands)} commands ({mplan.status.value}, {mplan.solve_time:.2f} s)"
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
    return cspace.achieve(ctx, CommandsGoal(goal.token, mplan, goal.terrain))


def back_off_poses(stance: Stance, poses: list[Pose2], distance: float = BACK_OFF) -> list[Pose2]:
    """A straight line [world, m] of ``distance`` from ``stance`` away from the plan's end.

    The chassis keeps its heading (the wheels steer); poses every 0.25 m.
    """
    here = stance.pose2
    d = np.asarray(poses[-1].xy, dtype=float) - np.asarray(here.xy, dtype=float)
    n = float(np.linalg.norm(d))
    u = d / n if n > 1e-6 else np.array([np.cos(here.yaw), np.sin(here.yaw)])
    k = max(2, int(np.ceil(distance / 0.25)) + 1)
    return [
        Pose2(float(here.x - t * u[0]), float(here.y - t * u[1]), here.yaw)
        for t in np.linspace(0.0, distance, k)
    ]


def back_off(ctx: RunContext, goal: FrameGoal, stance: Stance, poses: list[Pose2]) -> str:
    """Roll back :data:`BACK_OFF` when no move makes progress here; what was done ('' if not).

    Stuck where it stands, the robot would face the chassis planner's next plan from the same
    stance (the same leg that cannot be lifted, the same roll that just aborted), and the
    route reactor has nothing to reroute around at the robot's own position. A move plan back
    along the straight line away from the plan's end, executed like any other, gives the
    levels above another start. Once per place: not again within twice ``BACK_OFF`` of a
    place it backed off from (so it never backs off from where a back-off took it).
    """
    here = np.asarray(stance.pose2.xy, dtype=float)
    if any(float(np.linalg.norm(here - p)) < 2.0 * BACK_OFF for p in ctx.backed_off):
        return ""
    ctx.backed_off.append(here)
    back = back_off_poses(stance, poses)
    mplan = plan_moves(ctx, goal, stance, back)
    if not mplan.commands or not _advanced(mplan):
        return ""
    ctx.replan("move", "goal_failed", f"stuck at ({here[0]:.2f}, {here[1]:.2f}) m: back off")
    out = cspace.achieve(ctx, CommandsGoal(goal.token, mplan, goal.terrain))
    now = ctx.stance(goal.terrain).pose2.xy
    moved = float(np.linalg.norm(np.asarray(now) - here))
    state = "" if out.achieved else f" ({out.cause.value}: {out.reason})"
    return f"backed off {moved:.2f} m{state}"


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
