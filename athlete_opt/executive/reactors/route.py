"""The route reactor: a route on the coarse map, chassis goals along it, reroutes.

Its goal (:class:`~athlete_opt.executive.reactors.handoff.RouteGoal`) is the run's goal. It
plans a route (:class:`athlete_opt.route.RoutePlanner`, on the satellite map refined by the
cameras), posts chassis goals ``horizon`` metres ahead along it to the chassis reactor, and
reroutes when a chassis goal fails (keeping out of the place where it failed), when the
refined map makes the rest of the route clearly dearer than a new one (``map_changed``), or
when the operator changes the goal. The run's goal is reached only through a ``final`` chassis
goal, which the chassis reactor achieves when the feet are settled and the stance supported
there too; a failure of that kind (:attr:`Cause.UNSETTLED`) is not rerouted around.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.executive.context import RunContext
from athlete_opt.executive.plandb import TokenStatus
from athlete_opt.executive.reactors import chassis
from athlete_opt.executive.reactors.handoff import Cause, ChassisGoal, Outcome, RouteGoal
from athlete_opt.executive.signals import GoalChanged, OutOfBudget, Reroute
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.route import RoutePlan

__all__ = ["achieve", "horizon_point", "plan_route", "plan_route_relaxed"]


def achieve(ctx: RunContext, goal: RouteGoal) -> Outcome:
    """Bring the robot to ``goal.xy``; :attr:`Cause.DONE` when it is there.

    Every failure keeps the route out of the place where it happened, so the reroutes end (the
    grid is finite); ``max_retries`` bounds the failures within 1.5 route cells of one place,
    and ``max_cycles`` the chassis goals of the whole run.

    Raises:
        OutOfBudget: ``max_cycles`` chassis goals were spent.
        the lower reactors' signals (``Tipped``, ``Stuck``).
    """
    target = np.asarray(goal.xy, dtype=float)
    failed_at: list[np.ndarray] = []
    while True:
        if ctx.arrived(target):
            return _final(ctx, goal.token, target)
        rplan, relaxed = plan_route_relaxed(ctx, ctx.stance().pose2.xy, target)
        if relaxed:
            ctx.replan(
                "route",
                "keep_out_relaxed",
                "only keep-out discs blocked the route; relaxed (oldest first) "
                + ", ".join(f"({x:.1f}, {y:.1f}) r {r:.2f} m" for x, y, r in relaxed),
            )
        if not rplan.status.success:
            return Outcome.failed(
                f"route planner: {rplan.status.value}: {getattr(rplan, 'message', '')}"
            )
        rtok = ctx.db.post(
            "route",
            "route",
            {"xy": np.round(rplan.xy, 3).tolist(), "cost": float(rplan.cost)},
            owner="route",
            parent=goal.token,
            status=TokenStatus.PLANNED,
        )
        ctx.progress(f"[route] {len(rplan.xy)} waypoints, cost {rplan.cost:.1f}")
        try:
            out = _follow(ctx, rtok.id, rplan, target)
        except Reroute as exc:
            ctx.db.set_status(rtok.id, TokenStatus.FAILED, f"superseded: {exc}")
            ctx.replan("route", "map_changed", str(exc))
            continue
        except GoalChanged as exc:
            ctx.db.set_status(rtok.id, TokenStatus.FAILED, "the operator changed the goal")
            target = exc.goal
            edit = {"goal": target.tolist()}
            if exc.waypoints is not None:
                ctx.waypoints, ctx.wp_done = list(exc.waypoints), 0
                edit["waypoints"] = [list(w) for w in ctx.waypoints]
            ctx.db.update_params(goal.token, edit, "operator changed goal")
            ctx.replan("route", "operator", f"new goal ({target[0]:.1f}, {target[1]:.1f})")
            continue
        if out.achieved:
            ctx.db.set_status(rtok.id, TokenStatus.ACHIEVED, "goal reached")
            return out
        ctx.db.set_status(rtok.id, TokenStatus.FAILED, out.reason)
        if out.cause is Cause.UNSETTLED:  # at the goal: no route does better
            return out
        stop = _keep_out(ctx, out, target, failed_at)
        if stop is not None:
            return stop


def _keep_out(
    ctx: RunContext, out: Outcome, goal: np.ndarray, failed_at: list[np.ndarray]
) -> Outcome | None:
    """Keep the next route out of where ``out`` failed; the run's failure if it cannot."""
    here = ctx.stance().pose2  # where the robot is now
    where = out.where if out.where is not None else here.xy
    cell = ctx.route_cell()
    dist = float(np.linalg.norm(np.asarray(where) - here.xy))
    if dist < 0.75 * cell and out.toward is not None:
        # stuck where it stands: what blocks it lies ahead on the route; keep out of the
        # route cell just ahead
        ahead = float(np.linalg.norm(np.asarray(out.toward) - here.xy))
        if ahead >= 0.75 * cell:
            where, dist = np.asarray(out.toward, dtype=float), ahead
    if dist < 0.75 * cell:
        return Outcome.failed(
            f"{out.reason} (at the robot's own position: nothing to reroute around)"
        )
    if np.linalg.norm(np.asarray(where) - goal) < 0.75 * cell:
        return Outcome.failed(
            f"{out.reason} (at the goal itself: no route can avoid it; move the goal)"
        )
    where = np.asarray(where, dtype=float)
    near = sum(float(np.linalg.norm(w - where)) < 1.5 * cell for w in failed_at)
    if near >= ctx.settings.max_retries:
        return out
    failed_at.append(where)
    # keep out of the failed goal (never over the robot's own cell) and of what the cameras
    # showed impassable: the satellite map got it wrong
    radius = min(2.0, max(0.25, dist - cell))
    fresh = [(float(where[0]), float(where[1]), radius), *_observed_keep_out(ctx, here.xy)]
    ctx.blocked.extend(d for d in dict.fromkeys(fresh) if d not in ctx.blocked)
    ctx.replan(
        "route", "goal_failed", f"reroute around ({where[0]:.1f}, {where[1]:.1f}): {out.reason}"
    )
    return None


def plan_route(
    ctx: RunContext,
    start: np.ndarray,
    goal: np.ndarray,
    keep_out: list[tuple[float, float, float]] | None = None,
) -> RoutePlan:
    """A route from ``start`` to ``goal`` on the refined map, around the keep-out discs.

    ``keep_out``: the discs (default :attr:`RunContext.blocked`).

    When the refined map has none, the route is planned again with the cells the satellite
    map alone closes by their relief open (:meth:`~athlete_opt.route.RoutePlanner.optimistic`,
    priced as the hardest steps): the robot goes to look at them before it gives up, and the
    cameras' refinement then decides them.
    """
    rp = ctx.route_planner()
    kw = {
        "waypoints": tuple(ctx.waypoints[ctx.wp_done :]),
        "keep_out": ctx.blocked if keep_out is None else keep_out,
        "leave_start": True,  # the robot stands in its cell, whatever the map says of it
    }
    with ctx.timed("route"):
        plan = rp.plan(tuple(start), tuple(goal), **kw)
        if plan.status is not Status.NO_PATH:
            return plan
        hopeful = rp.optimistic()
        if hopeful is rp:
            return plan
        alt = hopeful.plan(tuple(start), tuple(goal), **kw)
    return alt if alt.status.success else plan


def plan_route_relaxed(
    ctx: RunContext, start: np.ndarray, goal: np.ndarray
) -> tuple[RoutePlan, list[tuple[float, float, float]]]:
    """:func:`plan_route`, relaxing the keep-out discs when they alone block the route.

    When the route is ``NO_PATH`` and the planner names keep-out discs that block it
    (:attr:`~athlete_opt.route.RoutePlan.blocking_discs`: discs holding the robot or the goal,
    or crossed by the cheapest route without any disc), the oldest of them is left out and
    the route planned again, until a route exists or no disc blocks. The oldest first: it was
    put there on the oldest map, and the failures near one place stay bounded by
    ``max_retries`` (:func:`achieve` counts them), so a relaxed place is tried again at most
    that often. :attr:`RunContext.blocked` is not changed.

    Returns:
        The plan and the discs left out, in the order they were.
    """
    discs = list(ctx.blocked)
    dropped: list[tuple[float, float, float]] = []
    plan = plan_route(ctx, start, goal, discs)
    while not plan.status.success and plan.blocking_discs:
        dropped.append(discs.pop(min(plan.blocking_discs)))
        plan = plan_route(ctx, start, goal, discs)
    return plan, dropped if plan.status.success else []


def _follow(ctx: RunContext, rtok: int, rplan: RoutePlan, goal: np.ndarray) -> Outcome:
    """Post chassis goals along the route until the robot is at ``goal`` or one fails.

    Raises:
        Reroute: the refined map has a clearly cheaper route.
        OutOfBudget: ``max_cycles`` chassis goals were spent.
    """
    xy, cells = np.asarray(rplan.xy, dtype=float), list(rplan.cells)
    while True:
        here = ctx.stance().pose2
        if ctx.arrived(goal):  # on the way to a route point: the final check settles it
            return _final(ctx, rtok, goal)
        # a waypoint within a route cell of the robot is visited: reroutes skip it
        while (
            ctx.wp_done < len(ctx.waypoints)
            and float(np.linalg.norm(here.xy - np.asarray(ctx.waypoints[ctx.wp_done])))
            <= ctx.route_cell()
        ):
            ctx.wp_done += 1
        _check_route(ctx, cells, here.xy, goal)
        ctx.cycles += 1
        if ctx.cycles > ctx.max_cycles:
            raise OutOfBudget(f"stopped after {ctx.max_cycles} planning cycles")
        target = horizon_point(xy, here.xy, goal, ctx.settings.horizon)
        ctok = ctx.db.post(
            "chassis", "at", {"xy": np.round(target, 3).tolist()}, owner="route", parent=rtok
        )
        final = bool(np.linalg.norm(target - goal) < 1e-9)
        out = chassis.achieve(ctx, ChassisGoal(ctok.id, target, final))
        if out.achieved:
            ctx.db.set_status(ctok.id, TokenStatus.ACHIEVED, "chassis goal reached")
            if final:  # the chassis reactor checked the arrival: settled and supported
                return out
            continue
        if out.cause is Cause.UNSETTLED:
            ctx.db.set_status(ctok.id, TokenStatus.FAILED, out.reason)
            return out
        # the chassis reactor has already retried: fail the route upward
        ctx.db.set_status(ctok.id, TokenStatus.DISALLOWED, out.reason)
        now = ctx.stance().pose2.xy
        return Outcome.failed(
            f"chassis goal ({target[0]:.1f}, {target[1]:.1f}) failed: {out.reason}",
            where=out.where if out.where is not None else target,
            toward=horizon_point(xy, now, goal, 1.25 * ctx.route_cell()),
        )


def _final(ctx: RunContext, parent: int, goal: np.ndarray) -> Outcome:
    """The chassis already near ``goal``: the final chassis goal there (settled, supported)."""
    ctok = ctx.db.post(
        "chassis", "at", {"xy": np.round(goal, 3).tolist()}, owner="route", parent=parent
    )
    out = chassis.achieve(ctx, ChassisGoal(ctok.id, goal, True))
    if out.achieved:
        ctx.db.set_status(ctok.id, TokenStatus.ACHIEVED, "chassis goal reached")
    else:
        ctx.db.set_status(ctok.id, TokenStatus.FAILED, out.reason)
    return out


def _check_route(
    ctx: RunContext, cells: list[tuple[int, int]], here: np.ndarray, goal: np.ndarray
) -> None:
    """Raise :class:`Reroute` if the refined map makes the rest of the route too dear.

    The rest of the current route (from the robot's cell, joined to the nearest route cell
    next to it) is priced on the refined map, keep-out discs included; a new route wins if it
    costs less than ``(1 - reroute_gain)`` times that (hysteresis: no flip-flopping between
    near-equal routes).
    """
    rmap = ctx.route_map
    if rmap is None or not rmap.observed_mask.any() or not cells:
        return
    new, _ = plan_route_relaxed(ctx, here, goal)
    if not new.status.success or list(new.cells) == list(cells):
        return
    me = rmap.cell_of(here)
    ring = [max(abs(r - me[0]), abs(c - me[1])) for r, c in cells]
    k = len(ring) - 1 - int(np.argmin(ring[::-1]))  # the furthest along of the nearest
    if ring[k] > 1:
        old = math.inf  # the robot is off its route: the route no longer describes it
    else:
        rest = list(cells[k:]) if ring[k] == 0 else [me, *cells[k:]]
        old = new.cost_of(rest) if len(rest) > 1 else 0.0
    if new.cost < (1.0 - ctx.settings.reroute_gain) * old:
        raise Reroute(
            f"the cameras changed the route map: the rest of the route costs {old:.0f} s, a "
            f"new route {new.cost:.0f} s"
        )


def _observed_keep_out(ctx: RunContext, here: np.ndarray) -> list[tuple[float, float, float]]:
    """Route cells the cameras saw impassable, as keep-out discs (not the robot's own).

    The observed terrain is classified the way the route planner classifies the satellite map
    (:class:`~athlete_opt.route.RoutePlanner` on the camera map, route-sized cells, on the
    camera map's own grid); each impassable cell becomes a disc of half a cell around its
    centre. The refined route map already excludes those cells; the discs, on a grid offset
    from the route's, widen them by up to half a cell, so that a route replanned after a
    failure keeps the robot's footprint (a route cell wide) off the obstacle. Not in route
    cells whose edges the route map sweeps (:attr:`~athlete_opt.route.RoutePlanner.swept_mask`):
    the swept corridors keep the footprint and its margin off every obstacle already.
    """
    from athlete_opt.route import CellClass, RoutePlanner

    if ctx.local is None:
        return []
    cell = ctx.route_cell()
    try:
        rp = RoutePlanner(ctx.local, cell_size=cell, edge_margin=0.0)
    except InvalidInput:
        return []
    rows, cols = np.nonzero(rp.cell_class == CellClass.IMPASSABLE)
    if rows.size == 0:
        return []
    centres = rp.cell_center(np.column_stack([rows, cols]))
    r = 0.5 * rp.cell_size
    far = np.linalg.norm(centres - np.asarray(here)[None, :], axis=1) > rp.cell_size + r
    # where the route map prices its edges by the footprint's swept corridor (on this camera
    # map), the corridors already keep the footprint off what the cameras saw: a disc there
    # would only close a corridor the robot fits through
    route = ctx.route_planner()
    swept = route.swept_mask
    keep = []
    for x, y in centres[far]:
        if route.terrain.contains((x, y)) and swept[route.cell_of((x, y))]:
            continue
        keep.append((float(x), float(y), r))
    return keep


def horizon_point(xy: np.ndarray, here: np.ndarray, goal: np.ndarray, horizon: float) -> np.ndarray:
    """The route point ``horizon`` metres ahead of ``here`` (straight line), or the goal.

    ``here`` is first projected onto the route polyline ``xy`` ``(n, 2)``; the search runs
    forward from there, so route points the robot has already passed are never targets again.
    """
    if np.linalg.norm(goal - here) <= horizon:
        return goal
    pts = np.vstack([np.asarray(xy, dtype=float).reshape(-1, 2), goal])
    start, k0 = pts[0], 0
    best = math.inf
    for k in range(len(pts) - 1):
        a, b = pts[k], pts[k + 1]
        ab = b - a
        u = float(np.clip((here - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
        d = float(np.linalg.norm(a + u * ab - here))
        if d < best - 1e-9:
            best, start, k0 = d, a + u * ab, k
    rest = np.vstack([start, pts[k0 + 1 :]])
    for k in range(1, len(rest)):
        if np.linalg.norm(rest[k] - here) > horizon:
            a, b = rest[k - 1], rest[k]
            lo, hi = 0.0, 1.0
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if np.linalg.norm(a + mid * (b - a) - here) > horizon:
                    hi = mid
                else:
                    lo = mid
            return a + lo * (b - a)
    return goal
