"""Route corridors on the cameras' map: gaps as the closed loop sees them, not the truth.

The route map of the closed loop is the satellite map refined by one camera window after the
other (:meth:`RoutePlanner.refine` with the terrain memory's local map: noisy, partly unseen,
the ground behind rocks filled with the nearest known height). Two cells next to each other
are often covered by different windows, so the edge between them is priced by the cell rule
while each of them is swept. These tests build such maps two ways: replayed from a base camp
closed loop (``tests/data/basecamp_seed7_route_maps.npz``, written by
``tests/data/make_route_ridge_fixtures.py``) and from a small route-only loop that ray-casts
the cameras over a true ridge (:func:`athlete_opt.sim.sensing.observe_terrain`, the real
terrain memory), moves 3 m along each route and plans again. Every check is made against the
true terrain's rocks, computed from the scene's geometry.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.executive.terrain_memory import TerrainMemory
from athlete_opt.route import RoutePlanner
from athlete_opt.sim.sensing import Cameras, observe_terrain

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent / "data"))

from make_route_ridge_fixtures import load_compact  # noqa: E402
from test_route_oblique import dense, edge_dijkstra, ridge, rock_tree  # noqa: E402

FIXTURE = Path(__file__).resolve().parent / "data" / "basecamp_seed7_route_maps.npz"


def test_the_base_camp_gap_stays_open_on_the_cameras_map():
    """Seed 7's route map at x = 52 m: the 7 m gap is the way across (the truth says so).

    Captured on the session-9 free-space corridors, where the gap's mouth cell (its centre 1.6
    m from a rock: the footprint does not fit there) was closed to every edge the cell rule
    prices, and the route planner answered NO_PATH; the landed cell classes cross here.
    """
    maps, heres, req, seed = load_compact(FIXTURE)
    scene = scenarios.base_camp(seed=seed)
    rp = RoutePlanner(scene.satellite)
    for t, h in zip(maps, heres, strict=True):
        rp = rp.refine(t, keep=[tuple(h)])
    plan = rp.plan(req["start"], req["goal"], leave_start=True)
    assert plan.status is ao.Status.OK, plan.message
    rx, gy = scene.info["ridge_x"], scene.info["ridge_gap_y"]
    pts = dense(plan.xy)
    crossing = np.flatnonzero(np.diff(np.sign(pts[:, 0] - rx)) != 0)
    assert crossing.size == 1
    # the ridge's rocks (scenarios.base_camp: |x - rx| < 0.6 m, |y - gap| > 3.5 m): the route
    # crosses inside the gap and keeps the footprint off them
    assert abs(pts[crossing[0], 1] - gy) < 3.5 - rp.footprint_radius + 0.5
    near = pts[np.abs(pts[:, 0] - rx) < 4.0]
    ys = np.linspace(-60.0, 60.0, 2401)
    rock_y = ys[np.abs(ys - gy) > 3.5]
    rocks = np.array([(x, y) for x in (rx - 0.55, rx, rx + 0.55) for y in rock_y])
    d = np.hypot(*(near[:, None, :] - rocks[None, :, :]).transpose(2, 0, 1)).min()
    assert d >= rp.footprint_radius, d
    # optimal under its own edge costs (the cells within the edge margin of the map closed)
    centres = rp.cell_center(np.stack(np.indices(rp.shape), axis=-1))
    x0, x1, y0, y1 = scene.satellite.bounds
    edge = np.minimum.reduce(
        [centres[..., 0] - x0, x1 - centres[..., 0], centres[..., 1] - y0, y1 - centres[..., 1]]
    )
    opt = edge_dijkstra(rp.edge_costs(), plan.cells[0], plan.cells[-1], edge < rp.edge_margin)
    assert plan.cost == pytest.approx(opt, rel=1e-9)


def camera_loop(angle: float, gap: float, offset: float, steps: int = 30, seed: int = 0):
    """The route-only closed loop over a ridge: the places visited and the last plan's status.

    The robot starts 15 m before the ridge's line (its normal at ``angle`` [deg]) and aims 15
    m past it; each step the cameras (chassis 1.3 m above the ground, no legs in view) look,
    the terrain memory fuses it, the route map is refined and replanned, and the robot moves
    3 m along the route.
    """
    truth, n = ridge(angle, gap, offset)
    rp = RoutePlanner(ao.Terrain.flat(size=(40.0, 40.0), resolution=2.0), cell_size=4.0)
    memory = TerrainMemory()
    cams = Cameras()
    rng = np.random.default_rng(seed)
    pos, goal = -15.0 * n, 15.0 * n
    visited = [pos]
    status = None
    for _ in range(steps):
        base = pin.SE3(np.eye(3), np.array([pos[0], pos[1], truth.height_at(pos) + 1.3]))
        seen = observe_terrain(truth, cams, base, np.zeros((0, 4)), rng, (0.005, 0.0005))
        rp = rp.refine(memory.update(seen, base.translation), keep=[tuple(pos)])
        plan = rp.plan(tuple(pos), tuple(goal), leave_start=True)
        status = plan.status
        if not status.success:
            break
        pts = dense(plan.xy)
        run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        pos = pts[min(int(np.searchsorted(run, 3.0)), len(pts) - 1)]
        visited.append(pos)
        if np.hypot(*(pos - goal)) < 1.0:
            break
    return truth, n, np.array(visited), status, rp


@pytest.mark.parametrize(("angle", "gap", "offset"), [(25.0, 6.3, -3.3), (45.0, 7.0, 1.7)])
def test_a_gap_the_robot_fits_is_crossed_on_the_cameras_map(angle, gap, offset):
    """6.3 m at 25 deg was never found by the landed cell classes, even on the truth."""
    truth, n, visited, status, rp = camera_loop(angle, gap, offset)
    assert status is ao.Status.OK
    assert np.hypot(*(visited[-1] - 15.0 * n)) < 1.0  # at the goal, past the ridge
    # every place the robot stood keeps the footprint off the true rocks
    assert rock_tree(truth).query(dense(visited))[0].min() >= rp.footprint_radius
    side = visited @ n
    k = int(np.flatnonzero(np.diff(np.sign(side)) != 0)[0])
    along = float(visited[k] @ np.array([-n[1], n[0]]))
    assert abs(along - offset) < 0.5 * gap


@pytest.mark.parametrize(("angle", "gap", "offset"), [(45.0, 5.5, 0.0), (25.0, 5.8, 1.7)])
def test_a_gap_narrower_than_the_robot_is_never_crossed_on_the_cameras_map(angle, gap, offset):
    """The ridge spans the map: the loop ends NO_PATH (or out of steps) on the start's side."""
    truth, n, visited, status, rp = camera_loop(angle, gap, offset)
    assert np.all(dense(visited) @ n < 0.0)
    assert status is not ao.Status.OK or len(visited) == 31
    assert math.isfinite(rp.footprint_radius)


def test_two_cells_swept_apart_meet_only_where_their_free_parts_touch():
    """The cell rule between two swept cells: both free parts reach the shared side, and meet.

    Cell (0, 0)'s free part reaches its east side at y in [0, 1] m; cell (0, 1)'s reaches its
    west side at y in [a, b]: the edge between them is open when the two overlap (within the
    tolerance), closed when a wall lies between them along the side.
    """
    from athlete_opt.route.corridors import Corridors
    from athlete_opt.search import K_OF

    east, west = K_OF[(0, 1)], K_OF[(0, -1)]
    for (a, b), tol, shut in (
        ((0.5, 3.0), 0.0, False),
        ((1.4, 3.0), 0.5, False),
        ((2.0, 3.0), 0.5, True),
    ):
        corr = Corridors.empty((1, 2))
        corr.exits[:] = 1
        corr.spans[0, 0, east] = (0.0, 1.0)
        corr.spans[0, 1, west] = (a, b)
        closed = corr.cell_rule_closed(tol)
        assert closed[0, 0, east] == shut and closed[0, 1, west] == shut
        corr.exits[0, 1, west] = 0  # the neighbour's free part does not reach the side
        closed = corr.cell_rule_closed(tol)
        assert closed[0, 0, east] and closed[0, 1, west]
