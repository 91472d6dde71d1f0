"""The chassis reactor: chassis poses to a goal on the route, within the cameras' view.

Its goal (:class:`~athlete_opt.executive.reactors.handoff.ChassisGoal`) is a point on the
route. Each cycle it observes (the run context fuses the camera terrain), plans the chassis
poses (:class:`athlete_opt.chassis.ChassisPlanner`) and posts a frame goal (the first
``move_horizon`` metres of the plan) to the move reactor. A frame goal that fails is avoided
(the chassis planner's terrain there is masked unknown; the move planner still gets the
cameras' terrain) and replanned, ``max_retries`` times at most. At the run's goal (a ``final``
goal) the chassis being there is not enough: the feet must be settled and the stance
supported (:mod:`athlete_opt.executive.arrival`); if they are not, it posts a settling frame
goal to the move reactor (:func:`athlete_opt.executive.reactors.move.settle`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.errors import InvalidInput, OffMap, SolveError
from athlete_opt.executive.context import RunContext
from athlete_opt.executive.plandb import TokenStatus
from athlete_opt.executive.reactors import move
from athlete_opt.executive.reactors.handoff import Cause, ChassisGoal, FrameGoal, Outcome
from athlete_opt.geometry import Pose2, wrap_angle
from athlete_opt.stance import Stance
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.chassis import ChassisPlan, ChassisPlanner

__all__ = ["achieve", "plan_chassis"]


def achieve(ctx: RunContext, goal: ChassisGoal) -> Outcome:
    """Reach ``goal.xy`` (within one lattice step, or ``waypoint_tolerance`` if not final).

    Raises:
        the lower reactors' signals (``Tipped``, ``Stuck``, ``GoalChanged``).
    """
    target = np.asarray(goal.xy, dtype=float)
    failures = 0
    avoid: list[np.ndarray] = []
    tol: float | None = None  # None: the chassis planner's default (one lattice step)
    while True:
        seen = _within_world(ctx.observe(), ctx.satellite)
        # the chassis planner steers clear of where the moves failed (unknown discs there);
        # the move planner gets the ground as the cameras saw it: a disc is a preference of
        # the chassis level, not terrain (base camp seed 3: a disc masked the known ground
        # just ahead of leg 0's wheel, and every roll was "blocked by unknown terrain")
        local = _with_obstacles(seen, avoid) if avoid else seen
        here = ctx.stance(seen)
        if ctx.arrived(target, tol):
            return _arrive(ctx, goal, here, seen) if goal.final else Outcome.done()
        cplan, poses = plan_chassis(ctx, local, here.pose2, target, tol)
        if not cplan.status.success and tol is None and not goal.final:
            tol = ctx.settings.waypoint_tolerance
            ctx.replan(
                "chassis",
                "goal_relaxed",
                f"no plan to ({target[0]:.1f}, {target[1]:.1f}): {cplan.message}; accepting "
                f"any pose within {tol:.1f} m of it",
            )
            if ctx.arrived(target, tol):
                return Outcome.done()
            cplan, poses = plan_chassis(ctx, local, here.pose2, target, tol)
        if not cplan.status.success:
            return Outcome.failed(
                f"chassis planner: {cplan.status.value}: {getattr(cplan, 'message', '')}",
                where=target,
            )
        ctx.db.set_status(goal.token, TokenStatus.PLANNED, f"{len(poses)} poses")
        prefix = _prefix(poses, ctx.settings.move_horizon)
        ftok = ctx.db.post(
            "frame",
            "at",
            {"pose": list(prefix[-1].as_array().round(3))},
            owner="chassis",
            parent=goal.token,
        )
        out = move.achieve(ctx, FrameGoal(ftok.id, here, prefix, seen))
        if out.achieved:
            ctx.db.set_status(ftok.id, TokenStatus.ACHIEVED, "frame goal reached")
            failures = 0
            continue
        ctx.db.set_status(ftok.id, TokenStatus.DISALLOWED, out.reason)
        failures += 1
        if failures > ctx.settings.max_retries:
            return Outcome.failed(
                f"move planner failed {failures} times: {out.reason}", where=out.where
            )
        if out.where is not None:
            avoid.append(np.asarray(out.where, dtype=float))
        ctx.replan("chassis", "goal_failed", out.reason)


def _arrive(ctx: RunContext, goal: ChassisGoal, here: Stance, seen: Terrain) -> Outcome:
    """The chassis at the run's goal: done when the feet are settled and the stance supported.

    Otherwise the move reactor plans and executes a settling plan where the chassis stands
    (a frame goal ``settle``), and the arrival is checked again on the measured stance; a
    stance still not settled (or below the margin) fails the goal with
    :attr:`Cause.UNSETTLED`, naming the legs and how far off they are.
    """
    check = ctx.arrival(goal.xy, seen)
    if check.ok:
        return Outcome.done(check.describe())
    why = check.describe()
    note = ""
    if check.near and not check.settled:
        ctx.replan("chassis", Cause.UNSETTLED.value, f"at the goal, but {why}: settle the feet")
        ftok = ctx.db.post(
            "frame",
            "settle",
            {"pose": list(here.pose2.as_array().round(3))},
            owner="chassis",
            parent=goal.token,
        )
        out = move.settle(ctx, FrameGoal(ftok.id, here, [here.pose2], seen))
        status = TokenStatus.ACHIEVED if out.achieved else TokenStatus.FAILED
        ctx.db.set_status(ftok.id, status, out.reason or "settled")
        check = ctx.arrival(goal.xy, seen)
        if check.ok:
            return Outcome.done(check.describe())
        why = check.describe()
        note = "" if out.achieved else f" (settling: {out.reason})"
    return Outcome.failed(
        f"the chassis reached the goal, but {why}{note}", where=goal.xy, cause=Cause.UNSETTLED
    )


def plan_chassis(
    ctx: RunContext, local: Terrain, start: Pose2, target: np.ndarray, tolerance: float | None
) -> tuple[ChassisPlan, list[Pose2]]:
    """A chassis plan to ``target`` and the poses to follow (the plan's, or see below).

    The chassis planner's model freezes the feet in the nominal hexagon; the robot may stand
    where that hexagon puts a foot on a rock (after a step), so the model rejects its very
    start. Then the plan starts from one of the three nearest poses the model accepts (rings of
    a lattice step out to 1 m, three yaws), and the poses to follow are the actual start and
    that plan's: the move planner gets from the real stance onto it. A plan that needs no more
    foot elevation events than the straight line to its end is replaced by that line
    (operators prefer the simple motion).
    """
    from athlete_opt.chassis import ChassisPlanner

    with ctx.timed("chassis"):
        cp = ChassisPlanner(ctx.robot, local)
        goal = Pose2(float(target[0]), float(target[1]), start.yaw)
        kw = {"tolerance": tolerance, "yaw_tolerance": math.pi}
        if ctx.settings.chassis_time_limit is not None:
            kw["time_limit"] = ctx.settings.chassis_time_limit
        plan = cp.plan(start, goal, **kw)
        lead_in: list[Pose2] = []
        if not plan.status.success and not _feasible(cp, start):
            candidates = [p for p in _nearby_poses(start, cp.step, cp.yaw_step) if _feasible(cp, p)]
            for p in candidates[:3]:  # the nearest three: a goal none reaches is the goal's fault
                alt = cp.plan(p, goal, **kw)
                if alt.status.success:
                    ctx.replan(
                        "chassis",
                        "start_infeasible",
                        f"{plan.message}; planning from ({p.x:.2f}, {p.y:.2f}) m, "
                        f"{math.degrees(p.yaw):.0f} deg instead",
                    )
                    plan, lead_in = alt, [start]
                    break
        if plan.status.success and not lead_in and len(plan.poses) > 2:
            plan = _straight_if_no_worse(cp, plan, start)
    return plan, [*lead_in, *plan.poses]


def _straight_if_no_worse(cp: ChassisPlanner, plan: ChassisPlan, start: Pose2) -> ChassisPlan:
    """The straight line to the plan's end (a translation, then a turn) if it is no worse."""
    end = plan.poses[-1]
    n = max(2, int(math.ceil(start.distance(end) / 0.25)) + 1)
    line = [
        Pose2(float(x), float(y), start.yaw)
        for x, y in zip(np.linspace(start.x, end.x, n), np.linspace(start.y, end.y, n), strict=True)
    ]
    if abs(wrap_angle(end.yaw - start.yaw)) > 1e-6:
        line.append(Pose2(end.x, end.y, end.yaw))
    try:
        ev = cp.evaluate(line)
    except (InvalidInput, SolveError):  # a line the chassis model cannot evaluate
        return plan
    if ev.status.success and ev.n_events <= plan.n_events:
        return ev
    return plan


def _prefix(poses: list[Pose2], length: float) -> list[Pose2]:
    """The chassis-plan poses within ``length`` metres of travel from the start."""
    out = [poses[0]]
    total = 0.0
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        total += a.distance(b) + 2.5 * abs(wrap_angle(b.yaw - a.yaw))
        out.append(b)
        if total >= length:
            break
    return out


def _feasible(cp: ChassisPlanner, pose: Pose2) -> bool:
    """Whether the chassis planner's model accepts ``pose`` (False off its map)."""
    try:
        return bool(cp.check_pose(pose)["feasible"])
    except (OffMap, SolveError):
        return False


def _nearby_poses(start: Pose2, step: float, yaw_step: float, reach: float = 1.0) -> list[Pose2]:
    """Poses around ``start``, nearest first.

    Rings of ``step`` out to ``reach`` [m], 8 directions a ring, yaws ``start.yaw`` and
    ``start.yaw +- yaw_step``.
    """
    out = []
    n_rings = max(1, int(math.floor(reach / step + 1e-9)))
    for k in range(1, n_rings + 1):
        r = k * step
        for j in range(8):
            a = start.yaw + j * math.pi / 4.0
            for dyaw in (0.0, yaw_step, -yaw_step):
                out.append(
                    Pose2(start.x + r * math.cos(a), start.y + r * math.sin(a), start.yaw + dyaw)
                )
    return out


def _within_world(local: Terrain, world: Terrain | None) -> Terrain:
    """``local`` clipped to the satellite map's bounds (if any).

    A camera window at the edge of the world reaches past it; unclipped, the ground beyond
    reads as unknown (penalised, not forbidden), and the chassis planner may put a wheel off
    the world. Clipped, it is off the map.
    """
    if world is None:
        return local
    h = 0.5 * world.resolution  # the satellite's cells reach half a cell past their centres
    wx0, wx1, wy0, wy1 = world.bounds
    edges = (wx0 - h, wx1 + h, wy0 - h, wy1 + h)
    x0, x1, y0, y1 = local.bounds
    if x0 >= edges[0] and x1 <= edges[1] and y0 >= edges[2] and y1 <= edges[3]:
        return local
    try:
        return local.clip(edges)
    except (InvalidInput, OffMap):  # nothing of the window inside the world: keep it
        return local


def _with_obstacles(t: Terrain, spots: list[np.ndarray], radius: float = 1.0) -> Terrain:
    """A copy of ``t`` with unknown (NaN) discs where the move planner failed."""
    xx, yy = np.meshgrid(t.x, t.y)
    mask = np.zeros(t.shape, bool)
    for s in spots:
        mask |= (xx - s[0]) ** 2 + (yy - s[1]) ** 2 <= radius * radius
    return t.with_unknown(mask)
