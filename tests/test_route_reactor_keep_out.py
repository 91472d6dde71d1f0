"""The route reactor's keep-out discs: a route only the discs block is replanned without them."""

from __future__ import annotations

import numpy as np

import athlete_opt as ao
from athlete_opt.executive import AutoApprove, Executive
from athlete_opt.executive.reactors import route as route_reactor
from athlete_opt.executive.reactors.route import plan_route, plan_route_relaxed


def ridge(gap_y: float, gap: float) -> ao.Terrain:
    """40 x 40 m at 0.1 m: a 0.9 m rock ridge 1.2 m thick across x = 0 with one gap."""
    t = ao.Terrain.flat(size=(40.0, 40.0), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    z = np.where((np.abs(xx) < 0.6) & (np.abs(yy - gap_y) > 0.5 * gap), 0.9, 0.0)
    return t.with_elevation(z)


def test_discs_that_alone_block_the_route_are_relaxed_oldest_first(robot, tmp_path):
    t = ridge(2.5, 7.5)
    start, goal = np.array([-15.0, 0.0]), np.array([15.0, 0.0])
    sim = ao.sim.Simulator(robot, t, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(*start, 0.0), t))
    ex = Executive(
        robot, sim, operator=AutoApprove(), log_path=tmp_path / "plan.json", plan_trajectories=False
    )
    ctx = ex.context
    ctx.begin(t)
    # (the footprint's centre crosses the ridge within 0.75 m of the gap's middle, y = 2.5:
    # the newer disc covers that band whole, the older one leaves a way round it)
    elsewhere, gap_old, gap_new = (-8.0, -12.0, 2.0), (0.0, 2.5, 0.5), (0.3, 2.4, 0.9)
    ctx.blocked = [elsewhere, gap_old, gap_new]
    strict = plan_route(ctx, start, goal)
    assert strict.status is ao.Status.NO_PATH and strict.blocking_discs
    plan, dropped = plan_route_relaxed(ctx, start, goal)
    # the two discs in the gap go, the older first; the one elsewhere stays and the route
    # keeps out of it; the context's discs are unchanged
    assert plan.status is ao.Status.OK
    assert dropped == [gap_old, gap_new]
    assert ctx.blocked == [elsewhere, gap_old, gap_new]
    d = np.hypot(plan.xy[:, 0] - elsewhere[0], plan.xy[:, 1] - elsewhere[1])
    assert d.min() > elsewhere[2]
    # a narrower gap: the terrain blocks the route, no disc is relaxed
    t2 = ridge(2.5, 5.0)
    ctx.begin(t2)
    ctx.blocked = [gap_old]
    plan2, dropped2 = plan_route_relaxed(ctx, start, goal)
    assert plan2.status is ao.Status.NO_PATH and dropped2 == []


def test_the_cameras_discs_leave_swept_cells_to_their_corridors(robot, tmp_path):
    # the satellite misses the ridge, the cameras see it and its 7.5 m gap: where the refined
    # route map sweeps corridors on the camera map no disc is added (they would only close
    # corridors the robot fits through), and the route still crosses through the gap
    truth = ridge(2.5, 7.5)
    start, goal = np.array([-15.0, 0.0]), np.array([15.0, 0.0])
    sim = ao.sim.Simulator(robot, truth, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(*start, 0.0), truth))
    ex = Executive(
        robot, sim, operator=AutoApprove(), log_path=tmp_path / "plan.json", plan_trajectories=False
    )
    ctx = ex.context
    ctx.begin(truth.coarsen(20), cell_size=4.0)
    ctx.local = truth.crop((0.0, 0.0), 12.0)
    ctx.route_map = ctx.route_planner().refine(ctx.local)
    discs = route_reactor._observed_keep_out(ctx, start)
    swept = ctx.route_map.swept_mask
    assert swept.any()
    assert all(not swept[ctx.route_map.cell_of((x, y))] for x, y, _ in discs)
    ctx.blocked = list(discs)
    plan = plan_route(ctx, start, goal)
    assert plan.status is ao.Status.OK, plan.message
    k = int(np.flatnonzero(np.diff(np.sign(plan.xy[:, 0])) != 0)[0])
    a, b = plan.xy[k], plan.xy[k + 1]
    y = a[1] + (b[1] - a[1]) * (0.0 - a[0]) / (b[0] - a[0])
    assert abs(y - 2.5) < 3.75 - ctx.route_map.footprint_radius
