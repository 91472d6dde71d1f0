"""Keep-out discs on swept route corridors: what they close, what they leave open, what blocks.

The executive puts a keep-out disc where a chassis goal failed. On fine terrain the route's
edges are the corridors the footprint sweeps; a disc closes the corridors whose centre line
passes through it and nothing else, so a ridge's gap as wide as the robot stays open past
failures beside it, and a route that only the discs block says which ones.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import athlete_opt as ao
from athlete_opt.route import RoutePlanner

START, GOAL = (-15.0, 0.0), (15.0, 0.0)


def ridge(gap_y: float, gap: float) -> ao.Terrain:
    """40 x 40 m at 0.1 m: a 0.9 m rock ridge 1.2 m thick across x = 0 with one gap."""
    t = ao.Terrain.flat(size=(40.0, 40.0), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    z = np.where((np.abs(xx) < 0.6) & (np.abs(yy - gap_y) > 0.5 * gap), 0.9, 0.0)
    return t.with_elevation(z)


@lru_cache(maxsize=8)
def planner(gap_y: float, gap: float) -> RoutePlanner:
    """The route planner on :func:`ridge` (shared by the tests: a planner is never mutated)."""
    return RoutePlanner(ridge(gap_y, gap))


def optimum(edges: np.ndarray, start: tuple, goal: tuple) -> float:
    """Shortest path over the directed edge costs ``edges[r, c, k]``, by scipy's Dijkstra."""
    rows, cols, _ = edges.shape
    steps = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    r, c, k = np.nonzero(np.isfinite(edges))
    dr = np.array([steps[i][0] for i in k], dtype=int)
    dc = np.array([steps[i][1] for i in k], dtype=int)
    ok = (r + dr >= 0) & (r + dr < rows) & (c + dc >= 0) & (c + dc < cols)
    src = r[ok] * cols + c[ok]
    dst = (r[ok] + dr[ok]) * cols + c[ok] + dc[ok]
    g = csr_matrix((edges[r[ok], c[ok], k[ok]], (src, dst)), shape=(rows * cols,) * 2)
    return float(dijkstra(g, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]])


def ridge_crossing(xy: np.ndarray) -> float:
    """y [m] where the polyline crosses x = 0."""
    k = int(np.flatnonzero(np.diff(np.sign(xy[:, 0])) != 0)[0])
    a, b = xy[k], xy[k + 1]
    return float(a[1] + (b[1] - a[1]) * (0.0 - a[0]) / (b[0] - a[0]))


def segment_distance(xy: np.ndarray, p: tuple[float, float]) -> float:
    """Distance [m] from the point ``p`` to the polyline ``xy``."""
    a, b = xy[:-1], xy[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", np.asarray(p) - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    return float(np.linalg.norm(a + u[:, None] * ab - np.asarray(p), axis=1).min())


def failures_beside(gap_y: float) -> list[tuple[float, float, float]]:
    """Keep-out discs where moves failed on the ridge beside the gap and elsewhere.

    The nearest ones sit on the rock 0.5 m from the gap's edges (the gap is 7.5 m wide): their
    0.5 m radius leaves 6.5 m between them, more than the footprint's 6 m (2.75 m radius +
    0.25 m margin on either side).
    """
    return [
        (0.0, gap_y + 4.25, 0.5),
        (0.0, gap_y - 4.25, 0.5),
        (0.5, gap_y + 9.0, 2.0),
        (-0.5, gap_y - 9.0, 2.0),
        (-8.0, 12.0, 2.0),
        (8.0, -12.0, 1.0),
    ]


@pytest.mark.parametrize("gap_y", [0.0, 2.5, -4.9, 6.1])  # on a cell centre, a boundary, off both
def test_a_robot_wide_gap_stays_open_after_failures_beside_it(gap_y):
    rp = planner(gap_y, 7.5)
    t = rp.terrain
    discs = failures_beside(gap_y)
    plan = rp.plan(START, GOAL, keep_out=discs)
    assert plan.status is ao.Status.OK, plan.message
    # through the gap, the footprint clear of every ridge rock (checked on the terrain)
    y = ridge_crossing(plan.xy)
    xx, yy = np.meshgrid(t.x, t.y)
    rock = np.asarray(t.elevation) > 0.5
    assert np.hypot(xx[rock], yy[rock] - y).min() >= rp.footprint_radius
    # the route's centre line enters no disc
    for x0, y0, r in discs:
        assert segment_distance(plan.xy, (x0, y0)) > r
    # optimal on its own (disc-closed) edge costs
    assert plan.cost == pytest.approx(
        optimum(plan.edge_costs, plan.cells[0], plan.cells[-1]), rel=1e-9
    )


@pytest.mark.parametrize("gap_y", [0.0, 2.5, -4.9])
def test_a_disc_in_the_gap_closes_it_and_is_named_as_the_blockage(gap_y):
    rp = planner(gap_y, 7.5)
    discs = [*failures_beside(gap_y), (0.0, gap_y, 0.5)]
    plan = rp.plan(START, GOAL, keep_out=discs)
    assert plan.status is ao.Status.NO_PATH and plan.blocked == "goal"
    # only the disc in the gap lies on the disc-free route: it, and no other, is named
    assert plan.blocking_discs == (len(discs) - 1,)
    assert "only the keep-out discs" in plan.message
    # which it is: without it the route exists again
    assert rp.plan(START, GOAL, keep_out=discs[:-1]).status is ao.Status.OK


def test_terrain_that_separates_the_points_names_no_disc():
    rp = planner(0.0, 5.0)  # a gap narrower than the robot (5.5 m)
    plan = rp.plan(START, GOAL, keep_out=[(0.0, 0.0, 0.5), (-8.0, 5.0, 2.0)])
    assert plan.status is ao.Status.NO_PATH and plan.blocked == "goal"
    assert plan.blocking_discs == ()
    assert "only the keep-out" not in plan.message


def test_a_disc_on_coarse_terrain_still_closes_its_whole_cell():
    # no swept corridors on a 1 m map: the cell rule (a disc closes the cell holding its centre)
    t = ao.Terrain.flat(size=(60.0, 40.0), resolution=1.0)
    rp = RoutePlanner(t, cell_size=4.0)
    disc = (0.3, 0.2, 0.1)
    plan = rp.plan((-20.0, 0.0), (20.0, 0.0), keep_out=[disc])
    assert plan.status is ao.Status.OK
    closed = rp.cell_of(disc[:2])
    assert closed not in plan.cells


def test_a_cell_whose_swept_corridors_are_blocked_but_others_unseen_is_not_closed():
    # the cameras saw a cell's west, north and south corridors blocked (0.9 m walls 3.4 m
    # either side of its centre line, joined by a cross wall 4 m west of its centre: the
    # footprint (6 m with its margin) fits at the centre but crosses no wall) but the map ends
    # at the cell's east side, so its east corridor is unknown. Before the east was seen the
    # cell stays passable by its own features (it holds no rock), reached by the cell rule.
    sat = ao.Terrain.flat(size=(64.0, 40.0), resolution=2.0)
    rp = RoutePlanner(sat, cell_size=4.0)
    cam = ao.Terrain.flat(size=(31.0, 40.0), resolution=0.1, center=(-16.5, 0.0))
    xx, yy = np.meshgrid(cam.x, cam.y)
    walls = (np.abs(np.abs(yy - 1.0) - 4.0) < 0.6) & (xx < -2.5)
    walls |= (np.abs(xx + 7.2) < 0.4) & (np.abs(yy - 1.0) < 3.5)
    seen = rp.refine(cam.with_elevation(np.where(walls, 0.9, 0.0)))
    cell = seen.cell_of((-4.0, 0.0))
    assert seen.swept_mask[cell]
    plan = seen.plan((20.0, 0.0), (-4.0, 0.0))
    assert plan.status is ao.Status.OK, plan.message
    assert plan.cells[-1] == cell
