"""Route corridors wherever a gap falls: ridges and gaps at an angle to the grid axes.

The robot's footprint is 5.5 m wide (radius 2.75 m) and the corridor margin 0.5 m, so a gap
of 6.0 m or more must be routed through, at every angle and offset to the route grid, and a
gap narrower than that must not be. Every figure checked here is computed from the terrain
itself (the rock samples' positions), independently of the planner.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

import athlete_opt as ao
from athlete_opt.route import RoutePlanner

ANGLES = [0.0, 15.0, 25.0, 45.0, 60.0, 80.0]
OFFSETS = [0.0, 1.7, -3.3, 0.85, 2.45, -1.2]


def ridge(angle: float, gap: float, offset: float, *, thick: float = 1.2, height: float = 0.9):
    """40 x 40 m at 0.1 m: a rock ridge through the origin, its normal at ``angle`` [deg] to x.

    One gap of width ``gap`` [m] centred ``offset`` [m] along the ridge. Returns the terrain
    and the ridge's unit normal.
    """
    t = ao.Terrain.flat(size=(40.0, 40.0), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    a = math.radians(angle)
    d = xx * math.cos(a) + yy * math.sin(a)
    s = -xx * math.sin(a) + yy * math.cos(a)
    rock = (np.abs(d) < 0.5 * thick) & (np.abs(s - offset) > 0.5 * gap)
    return t.with_elevation(np.where(rock, height, 0.0)), np.array([math.cos(a), math.sin(a)])


def rock_tree(t: ao.Terrain, level: float = 0.5) -> cKDTree:
    xx, yy = np.meshgrid(t.x, t.y)
    rock = np.asarray(t.elevation) > level
    return cKDTree(np.c_[xx[rock], yy[rock]])


def dense(xy: np.ndarray, ds: float = 0.05) -> np.ndarray:
    out = [xy[0]]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / ds)))
        out.extend(a + (b - a) * t for t in np.linspace(0.0, 1.0, n + 1)[1:])
    return np.array(out)


def edge_dijkstra(edges: np.ndarray, start: tuple, goal: tuple, closed: np.ndarray) -> float:
    """Optimum over the directed edge costs ``edges[r, c, k]`` (to neighbour k), from scratch.

    ``closed`` cells (other than the start and the goal) are left out.
    """
    rows, cols, _ = edges.shape
    closed = closed.copy()
    closed[start] = closed[goal] = False
    nbrs = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            for k, (dr, dc) in enumerate(nbrs):
                if not (0 <= r + dr < rows and 0 <= c + dc < cols):
                    continue
                if np.isfinite(edges[r, c, k]) and not (closed[r, c] or closed[r + dr, c + dc]):
                    src.append(r * cols + c)
                    dst.append((r + dr) * cols + c + dc)
                    w.append(edges[r, c, k])
    g = csr_matrix((w, (src, dst)), shape=(rows * cols, rows * cols))
    return float(dijkstra(g, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]])


def check_route(rp: RoutePlanner, plan, t: ao.Terrain) -> None:
    """OK, the footprint clear of every rock sample, and optimal under its own edge costs."""
    assert plan.status is ao.Status.OK, plan.message
    clearance = rock_tree(t).query(dense(plan.xy))[0].min()
    assert clearance >= rp.footprint_radius, clearance
    # the cells whose centre is closer to the map's edge than the footprint are closed
    centres = rp.cell_center(np.stack(np.indices(rp.shape), axis=-1))
    x0, x1, y0, y1 = t.bounds
    d = np.minimum.reduce(
        [centres[..., 0] - x0, x1 - centres[..., 0], centres[..., 1] - y0, y1 - centres[..., 1]]
    )
    opt = edge_dijkstra(rp.edge_costs(), plan.cells[0], plan.cells[-1], d < rp.edge_margin)
    assert plan.cost == pytest.approx(opt, rel=1e-9)
    assert plan.cost == pytest.approx(plan.cost_of(plan.cells), rel=1e-12)


@pytest.mark.parametrize("angle", ANGLES)
@pytest.mark.parametrize("gap", [6.1, 7.0, 9.0])
def test_a_gap_as_wide_as_the_robot_is_found_at_any_angle(angle, gap):
    """6.1 m is the robot's width and margin (6.0 m) plus a sample of digitization."""
    k = ANGLES.index(angle) + [6.1, 7.0, 9.0].index(gap)
    offset = OFFSETS[k % len(OFFSETS)]
    t, n = ridge(angle, gap, offset)
    rp = RoutePlanner(t, cell_size=None if k % 2 else 4.0)
    plan = rp.plan(-15.0 * n, 15.0 * n)
    check_route(rp, plan, t)
    # the route crosses the ridge's line inside the gap
    side = dense(plan.xy) @ n
    k0 = int(np.flatnonzero(np.diff(np.sign(side)) != 0)[0])
    p = dense(plan.xy)[k0]
    along = float(p @ np.array([-n[1], n[0]]))
    assert abs(along - offset) < 0.5 * gap


@pytest.mark.parametrize("angle", ANGLES)
def test_a_gap_narrower_than_the_robot_and_margin_is_not_routed_through(angle):
    for j, gap in enumerate((5.0, 5.5, 5.8)):
        offset = OFFSETS[(ANGLES.index(angle) + 2 * j) % len(OFFSETS)]
        t, n = ridge(angle, gap, offset)
        for cell in (None, 4.0):
            plan = RoutePlanner(t, cell_size=cell).plan(-15.0 * n, 15.0 * n)
            assert plan.status is ao.Status.NO_PATH, (gap, offset, cell)
            assert plan.blocked == "goal"


@pytest.mark.parametrize("angle", [30.0, 45.0])
def test_a_thin_wall_through_cells_is_never_slipped_through(angle):
    """A 0.3 m wall splits the cells it crosses into free parts on either side of it.

    A route that entered such a cell on one side and left it on the other would cross the
    wall; the cell's representative part is one side only. With no gap there is no route;
    along the wall, on one side, there is one and it keeps the footprint off the wall.
    """
    a = math.radians(angle)
    n = np.array([math.cos(a), math.sin(a)])
    u = np.array([-n[1], n[0]])
    for offset in (0.0, 1.3, 2.2):
        t = ao.Terrain.flat(size=(40.0, 40.0), resolution=0.1)
        xx, yy = np.meshgrid(t.x, t.y)
        wall = np.abs(xx * n[0] + yy * n[1] - offset) < 0.15
        t = t.with_elevation(np.where(wall, 2.0, 0.0))
        for cell in (None, 4.0):
            rp = RoutePlanner(t, cell_size=cell)
            across = rp.plan(offset * n - 12.0 * n, offset * n + 12.0 * n)
            assert across.status is ao.Status.NO_PATH, (offset, cell)
            along = rp.plan(offset * n - 6.0 * n - 12.0 * u, offset * n - 6.0 * n + 12.0 * u)
            check_route(rp, along, t)
            assert np.all(dense(along.xy) @ n < offset)  # on its own side all the way


def test_refine_finds_an_oblique_gap_the_satellite_missed():
    """The 2 m satellite map shows flat ground; the cameras show a 25 deg ridge and its gap."""
    truth, n = ridge(25.0, 6.5, -3.3)
    sat = ao.Terrain.flat(size=(40.0, 40.0), resolution=2.0)
    seen = RoutePlanner(sat, cell_size=4.0).refine(truth)
    check_route(seen, seen.plan(-15.0 * n, 15.0 * n), truth)
    closed = RoutePlanner(sat, cell_size=4.0).refine(ridge(25.0, 5.8, -3.3)[0])
    assert closed.plan(-15.0 * n, 15.0 * n).status is ao.Status.NO_PATH


def test_the_same_map_gives_the_same_route():
    t, n = ridge(60.0, 6.3, 1.7)
    a = RoutePlanner(t).plan(-15.0 * n, 15.0 * n)
    b = RoutePlanner(t).plan(-15.0 * n, 15.0 * n)
    assert a.cells == b.cells and a.cost == b.cost
    np.testing.assert_array_equal(a.xy, b.xy)
