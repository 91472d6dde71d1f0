"""Route planner: cell costs from the terrain, A* optimality against an independent Dijkstra."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, OffMap, UnknownName
from athlete_opt.route import CellClass, RouteCostModel, RoutePlanner

SQ2 = math.sqrt(2.0)


# ------------------------------------------------------------------------------ scenarios
def satellite(n: int = 80, res: float = 5.0, seed: int = 0) -> ao.Terrain:
    """Satellite-like map: smooth hills, rough patches (stepping) and rubble (impassable)."""
    rng = np.random.default_rng(seed)

    def field(sigma: float) -> np.ndarray:
        f = gaussian_filter(rng.normal(size=(n, n)), sigma, mode="wrap")
        return (f - f.mean()) / f.std()

    z = 6.0 * field(n / 8) + 0.5 * field(n / 27)
    rough = field(n / 20)
    noise = rng.normal(size=(n, n))
    z += np.where(rough > 0.8, 0.12, 0.0) * noise
    z += np.where(rough > 1.6, 0.6, 0.0) * noise
    return ao.Terrain.from_array(z, res, name="satellite")


def hill_map(height: float = 20.0, sigma: float = 50.0) -> ao.Terrain:
    """A 400 x 300 m map at 5 m with one smooth, rollable hill at (200, 150)."""
    x = np.arange(81) * 5.0
    y = np.arange(61) * 5.0
    xx, yy = np.meshgrid(x, y)
    z = height * np.exp(-((xx - 200.0) ** 2 + (yy - 150.0) ** 2) / (2 * sigma**2))
    return ao.Terrain.from_array(z, 5.0, name="hill")


def ring_map() -> ao.Terrain:
    """1 m terrain (200 x 200 m) with a closed 2 m high circular wall around (150, 100)."""
    x = np.arange(201) * 1.0
    xx, yy = np.meshgrid(x, x)
    r = np.hypot(xx - 150.0, yy - 100.0)
    z = np.where(np.abs(r - 25.0) < 1.0, 2.0, 0.0)
    return ao.Terrain.from_array(z, 1.0, name="ring")


@pytest.fixture(scope="module")
def sat() -> ao.Terrain:
    return satellite()


@pytest.fixture(scope="module")
def rp(sat) -> RoutePlanner:
    return RoutePlanner(sat)


# ------------------------------------------------------------------------------ independent checks
def scipy_dijkstra(cost: np.ndarray, cell: float, start: tuple, goal: tuple) -> float:
    """Optimum of the edge rule d * (c_a + c_b) / 2 on the 8-connected grid, built from scratch."""
    rows, cols = cost.shape
    idx = np.arange(rows * cols).reshape(rows, cols)
    src, dst, w = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = idx[r0:r1, c0:c1]
        b = idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        d = cell * (SQ2 if dr and dc else 1.0)
        wt = d * (cost[r0:r1, c0:c1] + cost[r0 + dr : r1 + dr, c0 + dc : c1 + dc]) / 2.0
        ok = np.isfinite(wt)
        src += [a[ok], b[ok]]
        dst += [b[ok], a[ok]]
        w += [wt[ok], wt[ok]]
    g = csr_matrix(
        (np.concatenate(w), (np.concatenate(src), np.concatenate(dst))),
        shape=(rows * cols, rows * cols),
    )
    dist = dijkstra(g, indices=idx[start])
    return float(dist[idx[goal]])


def edge_sum(cost: np.ndarray, cell: float, cells: list) -> float:
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:], strict=True):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1, "cells must be 8-neighbours"
        d = cell * math.hypot(r1 - r0, c1 - c0)
        total += d * (cost[r0, c0] + cost[r1, c1]) / 2.0
    return total


def rollable(rp: RoutePlanner, xy) -> tuple[float, float]:
    """The centre of the rollable cell nearest to ``xy`` (scenario points must be passable)."""
    rows, cols = np.nonzero(rp.cell_class == CellClass.ROLL)
    centres = rp.cell_center(np.stack([rows, cols], axis=1))
    k = int(np.argmin(np.hypot(*(centres - np.asarray(xy)).T)))
    return (float(centres[k, 0]), float(centres[k, 1]))


def line_cells(rp: RoutePlanner, a, b, n: int = 400) -> set:
    return {rp.cell_of(p) for p in np.linspace(a, b, n)}


# ------------------------------------------------------------------------------ grid geometry
def test_default_cell_size_is_robot_sized_or_the_coarse_resolution():
    fine = ao.Terrain.flat(size=(40, 40), resolution=0.05)
    assert RoutePlanner(fine).cell_size == pytest.approx(5.0)
    assert RoutePlanner(fine).factor == 100
    coarse = ao.Terrain.flat(size=(400, 400), resolution=10.0)
    assert RoutePlanner(coarse).cell_size == pytest.approx(10.0)
    assert RoutePlanner(fine, cell_size=2.0).cell_size == pytest.approx(2.0)
    with pytest.raises(InvalidInput, match="finer than the terrain resolution"):
        RoutePlanner(coarse, cell_size=5.0)
    with pytest.raises(InvalidInput):
        RoutePlanner(fine, cell_size=-1.0)
    with pytest.raises(InvalidInput):
        RoutePlanner(fine, cell_size="big")
    with pytest.raises(InvalidInput):
        RoutePlanner(np.zeros((10, 10)))
    with pytest.raises(InvalidInput, match="leaves a 1 x 1"):
        RoutePlanner(ao.Terrain.flat(size=(4, 4), resolution=1.0), cell_size=5.0)


def test_cell_of_and_cell_center_round_trip(rp, sat):
    assert rp.cost_grid.shape == sat.shape  # 5 m data used cell for cell
    for rc in [(0, 0), (3, 7), (79, 79), (40, 12)]:
        xy = rp.cell_center(rc)
        assert rp.cell_of(xy) == rc
        assert xy[0] == pytest.approx(sat.x[rc[1]])  # cols = x
        assert xy[1] == pytest.approx(sat.y[rc[0]])  # rows = y
    fine = RoutePlanner(ao.Terrain.flat(size=(40, 40), resolution=0.05))
    assert fine.cell_of((-20.0, -20.0)) == (0, 0)
    # route cell 0 spans terrain cells 0..99: x in [-20.025, -15.025) m
    assert fine.cell_of((-15.03, -20.0)) == (0, 0)
    assert fine.cell_of((-15.02, -20.0)) == (0, 1)
    with pytest.raises(OffMap, match="off the map"):
        rp.cell_of((-10.0, 5.0))
    with pytest.raises(InvalidInput):
        rp.cell_of((1.0, 2.0, 3.0))


# ------------------------------------------------------------------------------ cell costs
def test_thresholds_come_from_the_robot(robot):
    flat = ao.Terrain.flat(size=(40, 40), resolution=0.5)
    with_robot = RoutePlanner(flat, robot=robot).thresholds
    default = RoutePlanner(flat).thresholds
    assert with_robot.source == "robot" and default.source == "default"
    # half the wheel radius, and the 6/5 x (hip height - ankle-to-ground) climb of reach_limits
    assert with_robot.roll_height == pytest.approx(0.5 * robot.leg.wheel_radius)
    climb = 1.2 * (robot.NOMINAL_HIP_HEIGHT - robot.leg.ankle_to_ground)
    assert with_robot.step_height == pytest.approx(climb)
    assert 0.8 <= climb <= 1.0
    for name in ("roll_height", "step_height", "roll_speed", "mass", "max_slope"):
        assert getattr(default, name) == pytest.approx(getattr(with_robot, name), rel=1e-6), name
    v = robot.velocity_limit[robot.wheel_v_index(0)] * robot.leg.wheel_radius
    assert with_robot.roll_speed == pytest.approx(v)
    assert with_robot.max_slope == pytest.approx(math.radians(35.0))


def test_flat_ground_rolls_at_the_rolling_speed():
    rp = RoutePlanner(ao.Terrain.flat(size=(100, 100), resolution=0.5))
    assert np.all(rp.cell_class == CellClass.ROLL)
    assert np.allclose(rp.cost_grid, 1.0 / rp.thresholds.roll_speed)
    assert np.allclose(rp.cost_grid_for("distance"), 1.0)
    e = rp.thresholds.mass * 9.81 * 0.15 / 1000.0
    assert np.allclose(rp.cost_grid_for("energy"), e)


@pytest.mark.parametrize(
    ("height", "expected"),
    [(0.10, CellClass.ROLL), (0.5, CellClass.STEP), (1.2, CellClass.IMPASSABLE)],
)
def test_ledge_cells_are_classed_by_the_rise(height, expected):
    t = ao.Terrain.ledge(height=height, distance=2.5, size=(40, 20), resolution=0.1)
    rp = RoutePlanner(t, cell_size=5.0)
    edge_col = rp.cell_of((2.55, 0.0))[1]
    assert np.all(rp.cell_class[:, edge_col] == expected)
    assert np.allclose(rp.features["relief"][:, edge_col], height, rtol=0.05)
    away = [c for c in range(rp.shape[1]) if abs(c - edge_col) > 1]
    assert np.all(rp.cell_class[:, away] == CellClass.ROLL)
    step_cost = rp.cost_grid[0, edge_col] * rp.thresholds.roll_speed
    if expected is CellClass.STEP:  # an order of magnitude dearer than rolling
        assert 10.0 <= step_cost <= 20.0
    if expected is CellClass.IMPASSABLE:
        assert math.isinf(rp.cost_grid[0, edge_col])


def test_a_rise_at_the_climb_limit_is_impassable_by_the_step_margin():
    # a ledge 2 cm below the climb limit: the chassis planner could take it only with its
    # reach exhausted (one foot up: 5/6 of the rise against ReachLimits.rise), so the route
    # keeps out of it unless the margin is turned off
    rp = RoutePlanner(ao.Terrain.flat(size=(40, 20), resolution=0.1), cell_size=5.0)
    h = rp.thresholds.step_height - 0.02
    t = ao.Terrain.ledge(height=h, distance=2.5, size=(40, 20), resolution=0.1)
    edge = RoutePlanner(t, cell_size=5.0).cell_of((2.55, 0.0))[1]
    assert np.all(RoutePlanner(t, cell_size=5.0).cell_class[:, edge] == CellClass.IMPASSABLE)
    bare = RoutePlanner(t, cell_size=5.0, cost_model=RouteCostModel(step_margin=0.0))
    assert np.all(bare.cell_class[:, edge] == CellClass.STEP)
    # one foot on the rise and five below: it stands 5/6 of the rise above the mean foot
    # height, under 2 cm from the chassis planner's reach limit
    from athlete_opt.chassis import reach_limits

    assert 0.0 <= reach_limits(None).rise - 5.0 * h / 6.0 < 0.02
    with pytest.raises(InvalidInput, match="step_margin"):
        RouteCostModel(step_margin=-0.1)


@pytest.mark.parametrize(
    ("deg", "expected"), [(15, CellClass.ROLL), (30, CellClass.STEP), (40, CellClass.IMPASSABLE)]
)
def test_ramp_cells_are_classed_by_the_slope(deg, expected):
    t = ao.Terrain.ramp(math.radians(deg), start=-100.0, size=(40, 40), resolution=0.5)
    rp = RoutePlanner(t)
    assert np.allclose(np.degrees(rp.features["slope"]), deg, atol=0.01)
    assert np.all(rp.cell_class == expected)
    if expected is CellClass.ROLL:
        tan = math.tan(math.radians(deg))
        assert np.allclose(rp.cost_grid, (1 + 0.5 * tan) / rp.thresholds.roll_speed)


def test_smooth_hill_on_satellite_data_is_rollable():
    rp = RoutePlanner(hill_map())
    assert np.all(rp.cell_class == CellClass.ROLL)
    assert np.nanmax(rp.features["relief"]) < rp.thresholds.roll_height


def test_unknown_cells_follow_the_policy():
    t = ao.Terrain.flat(size=(100, 50), resolution=1.0)
    mask = np.zeros(t.shape, dtype=bool)
    mask[:, 40:61] = True  # a band of missing data across the map
    t = t.with_unknown(mask)
    rp = RoutePlanner(t)
    band = rp.cell_of((0.0, 0.0))
    assert rp.cell_class[band] == CellClass.UNKNOWN
    assert rp.cost_grid[band] == pytest.approx(10.0 / rp.thresholds.roll_speed)
    plan = rp.plan((-45.0, 0.0), (45.0, 0.0))
    assert plan.status is ao.Status.OK  # crossing unknown ground is dear but allowed
    closed = RoutePlanner(t, cost_model=RouteCostModel(unknown="impassable"))
    assert math.isinf(closed.cost_grid[band])
    blocked = closed.plan((-45.0, 0.0), (45.0, 0.0))
    assert blocked.status is ao.Status.NO_PATH and blocked.blocked == "goal"


def test_cost_model_validation():
    with pytest.raises(InvalidInput):
        RouteCostModel(step_factor=0.5)
    with pytest.raises(InvalidInput):
        RouteCostModel(max_slope=2.0)
    with pytest.raises(InvalidInput):
        RouteCostModel(roll_slope=0.7, max_slope=0.6)
    with pytest.raises(InvalidInput):
        RouteCostModel(roll_speed=0.0)
    with pytest.raises(InvalidInput):
        RouteCostModel(min_known=1.5)
    with pytest.raises(InvalidInput):
        RouteCostModel(roll_height=1.0, step_height=0.5)
    with pytest.raises(InvalidInput):
        RouteCostModel(mass=float("nan"))
    with pytest.raises(UnknownName, match="unknown-cell policy"):
        RouteCostModel(unknown="maybe")
    with pytest.raises(InvalidInput):
        RoutePlanner(ao.Terrain.flat(), cost_model="cheap")
    with pytest.raises(InvalidInput, match="must exceed roll_height"):
        RoutePlanner(ao.Terrain.flat(), cost_model=RouteCostModel(step_height=0.1))


# ------------------------------------------------------------------------------ optimality
@pytest.mark.parametrize("engine", ["python", "csgraph"])
@pytest.mark.parametrize("heuristic", ["octile", "euclidean"])
def test_cost_is_the_edge_sum_and_the_dijkstra_optimum(rp, engine, heuristic):
    start, goal = rollable(rp, (12.0, 20.0)), rollable(rp, (380.0, 350.0))
    plan = rp.plan(start, goal, engine=engine, heuristic=heuristic)
    assert plan.status is ao.Status.OK and plan.success
    assert plan.engine == engine
    # the grid searched: the planner's cost grid with the map's edge ring made impassable
    cost = plan.cost_grid
    assert np.all((cost == rp.cost_grid) | np.isinf(cost))
    rows, cols = np.indices(cost.shape)
    centres = rp.cell_center(np.stack([rows, cols], axis=-1))
    x0, x1, y0, y1 = rp.terrain.bounds
    to_edge = np.minimum.reduce(
        [centres[..., 0] - x0, x1 - centres[..., 0], centres[..., 1] - y0, y1 - centres[..., 1]]
    )
    for c in (plan.cells[0], plan.cells[-1]):  # the start and goal cells are exempt
        to_edge[c] = np.inf
    assert np.all(np.isinf(cost[to_edge < rp.edge_margin]))
    assert plan.cells[0] == rp.cell_of(start) and plan.cells[-1] == rp.cell_of(goal)
    assert plan.cost == pytest.approx(edge_sum(cost, rp.cell_size, plan.cells), rel=1e-12)
    opt = scipy_dijkstra(cost, rp.cell_size, plan.cells[0], plan.cells[-1])
    assert plan.cost == pytest.approx(opt, rel=1e-9)
    assert plan.nodes_expanded > 0 and plan.solve_time > 0
    assert np.allclose(plan.xy[0], start) and np.allclose(plan.xy[-1], goal)
    assert np.allclose(plan.xy[1:-1], rp.cell_center(np.array(plan.cells[1:-1])))


def test_route_never_crosses_impassable_cells(rp):
    cost = rp.cost_grid
    assert np.isinf(cost).any()
    start, goal = rollable(rp, (20.0, 100.0)), rollable(rp, (380.0, 100.0))
    straight = line_cells(rp, start, goal)
    assert any(np.isinf(cost[c]) for c in straight), "the scenario must block the straight line"
    plan = rp.plan(start, goal)
    assert plan.status is ao.Status.OK
    assert all(np.isfinite(cost[c]) for c in plan.cells)
    assert plan.cost == pytest.approx(
        scipy_dijkstra(cost, rp.cell_size, *plan.cells[:: len(plan.cells) - 1]), rel=1e-9
    )


def test_waypoints_are_visited_in_order(rp):
    start, w1, w2, goal = (
        rollable(rp, p) for p in [(20.0, 20.0), (350.0, 60.0), (60.0, 330.0), (370.0, 370.0)]
    )
    plan = rp.plan(start, goal, waypoints=[w1, w2])
    assert plan.status is ao.Status.OK
    cells = plan.cells
    i1 = cells.index(rp.cell_of(w1))
    i2 = cells.index(rp.cell_of(w2), i1)
    assert 0 < i1 < i2 < len(cells) - 1
    legs = [(start, w1), (w1, w2), (w2, goal)]
    assert len(plan.segment_costs) == 3
    for (a, b), seg in zip(legs, plan.segment_costs, strict=True):
        opt = scipy_dijkstra(rp.cost_grid, rp.cell_size, rp.cell_of(a), rp.cell_of(b))
        assert seg == pytest.approx(opt, rel=1e-9)
    assert plan.cost == pytest.approx(sum(plan.segment_costs))
    assert plan.cost == pytest.approx(edge_sum(rp.cost_grid, rp.cell_size, cells), rel=1e-12)
    direct = rp.plan(start, goal)
    assert plan.cost > direct.cost
    assert plan.waypoints.shape == (2, 2)


@pytest.mark.parametrize("engine", ["python", "csgraph"])
def test_start_and_goal_in_the_same_cell(rp, engine):
    a = rollable(rp, (200.0, 200.0))
    b = (a[0] + 1.0, a[1] - 1.0)
    plan = rp.plan(a, b, engine=engine)
    assert plan.status is ao.Status.OK
    assert plan.cells == [rp.cell_of(a)] and plan.cost == 0.0
    assert np.allclose(plan.xy, [a, b])


def test_engines_agree(rp):
    for a, b in [((30.0, 300.0), (300.0, 30.0)), ((200.0, 5.0), (200.0, 390.0))]:
        a, b = rollable(rp, a), rollable(rp, b)
        p1 = rp.plan(a, b, engine="python")
        p2 = rp.plan(a, b, engine="csgraph")
        assert p1.cost == pytest.approx(p2.cost, rel=1e-9)


# ------------------------------------------------------------------------------ objectives
def test_energy_detours_around_a_hill_that_time_and_distance_cross():
    t = hill_map()
    rp = RoutePlanner(t)
    start, goal = (20.0, 150.0), (380.0, 150.0)
    z = t.elevation
    peak = {o: max(z[c] for c in rp.plan(start, goal, objective=o).cells) for o in _OBJ}
    assert peak["distance"] == pytest.approx(20.0, rel=0.01)  # straight over the summit
    assert peak["time"] > 15.0  # the slope costs little time: over the hill
    assert peak["energy"] < 2.0  # climbing costs energy: around it
    time_plan = rp.plan(start, goal, objective="time")
    energy_plan = rp.plan(start, goal, objective="energy")
    assert energy_plan.length > 1.2 * time_plan.length
    # each plan is optimal for its own objective (by the independent edge rule)
    e = rp.cost_grid_for("energy")
    assert edge_sum(e, 5.0, energy_plan.cells) < edge_sum(e, 5.0, time_plan.cells)
    tc = rp.cost_grid_for("time")
    assert edge_sum(tc, 5.0, time_plan.cells) < edge_sum(tc, 5.0, energy_plan.cells)


_OBJ = ("time", "distance", "energy")


def test_time_avoids_a_rough_patch_that_distance_crosses():
    rng = np.random.default_rng(0)
    x = np.arange(41) * 5.0
    xx, yy = np.meshgrid(x, x)
    z = np.zeros(xx.shape)
    patch = (np.abs(xx - 100) < 30) & (np.abs(yy - 100) < 60)
    z[patch] += 0.15 * rng.normal(size=int(patch.sum()))
    rp = RoutePlanner(ao.Terrain.from_array(z, 5.0))
    steps = lambda plan: sum(rp.cell_class[c] == CellClass.STEP for c in plan.cells)  # noqa: E731
    t = rp.plan((10.0, 100.0), (190.0, 100.0), objective="time")
    d = rp.plan((10.0, 100.0), (190.0, 100.0), objective="distance")
    assert steps(t) == 0 and steps(d) > 5
    assert d.cost == pytest.approx(180.0)  # straight: 36 cells of 5 m
    assert t.length > d.length
    assert d.objective == "distance"


def test_reward_bends_the_route_and_never_goes_below_zero():
    rp = RoutePlanner(ao.Terrain.flat(size=(200, 200), resolution=5.0, center=(100, 100)))
    reward = np.zeros(rp.shape)
    strip = rp.cell_of((100.0, 170.0))[0]
    reward[strip - 1 : strip + 2, :] = 1.0  # a science corridor 70 m off the direct line
    cost = rp.cost_grid_for("time", reward)
    assert np.all(cost >= 0.0)
    assert np.allclose(cost, np.maximum(rp.cost_grid - reward, 0.0))
    plain = rp.plan((10.0, 100.0), (190.0, 100.0))
    bent = rp.plan((10.0, 100.0), (190.0, 100.0), reward=reward)
    in_strip = lambda plan: sum(abs(r - strip) <= 1 for r, _ in plan.cells)  # noqa: E731
    assert in_strip(plain) == 0 and in_strip(bent) > 20
    assert bent.cost < plain.cost
    assert bent.cost == pytest.approx(edge_sum(cost, rp.cell_size, bent.cells), rel=1e-12)
    with pytest.raises(InvalidInput, match="shape"):
        rp.plan((10.0, 100.0), (190.0, 100.0), reward=np.zeros((3, 3)))
    with pytest.raises(InvalidInput, match=">= 0"):
        rp.plan((10.0, 100.0), (190.0, 100.0), reward=-reward)
    # a reward never opens an impassable cell
    t = ao.Terrain.ledge(
        height=2.0, distance=100.0, size=(200, 200), resolution=1.0, center=(100, 100)
    )
    walled = RoutePlanner(t)
    wall = np.isinf(walled.cost_grid)
    assert wall.any()
    assert np.all(np.isinf(walled.cost_grid_for("time", np.full(walled.shape, 100.0))[wall]))


# ------------------------------------------------------------------------------ failures
@pytest.mark.parametrize("engine", ["python", "csgraph"])
def test_disconnected_goal_is_no_path(engine):
    rp = RoutePlanner(ring_map())
    inside, outside = (150.0, 100.0), (20.0, 20.0)
    assert rp.cell_class[rp.cell_of(inside)] == CellClass.ROLL
    plan = rp.plan(outside, inside, engine=engine)
    assert plan.status is ao.Status.NO_PATH
    assert plan.blocked == "goal" and "cannot be reached" in plan.message
    assert plan.cells == [] and math.isinf(plan.cost)
    back = rp.plan(inside, outside, engine=engine)
    assert back.status is ao.Status.NO_PATH and back.blocked == "goal"
    via = rp.plan(outside, (190.0, 190.0), waypoints=[inside], engine=engine)
    assert via.status is ao.Status.NO_PATH and via.blocked == "waypoint 0"


def test_impassable_start_goal_or_waypoint_is_no_path():
    rp = RoutePlanner(ring_map())
    wall = (150.0, 125.0)
    assert math.isinf(rp.cost_grid[rp.cell_of(wall)])
    for kwargs, who in [
        ({"start_xy": wall, "goal_xy": (20.0, 20.0)}, "start"),
        ({"start_xy": (20.0, 20.0), "goal_xy": wall}, "goal"),
        ({"start_xy": (20.0, 20.0), "goal_xy": (30.0, 20.0), "waypoints": [wall]}, "waypoint 0"),
    ]:
        plan = rp.plan(**kwargs)
        assert plan.status is ao.Status.NO_PATH and plan.blocked == who
        assert who in plan.message and "impassable" in plan.message
        assert plan.nodes_expanded == 0


@pytest.mark.parametrize("engine", ["python", "csgraph"])
def test_keep_out_discs_are_avoided(engine):
    # flat ground: the straight route crosses the disc; with keep_out it goes around it, and
    # no cell of the route has its centre in the disc (checked on the cell centres directly)
    t = ao.Terrain.flat(size=(100.0, 60.0), center=(50.0, 0.0), resolution=1.0)
    rp = RoutePlanner(t, cell_size=4.0)
    start, goal, disc = (2.0, 0.0), (98.0, 0.0), (50.0, 0.0, 9.0)
    free = rp.plan(start, goal, engine=engine)
    assert any(np.hypot(*(xy - disc[:2])) <= disc[2] for xy in free.xy)
    plan = rp.plan(start, goal, engine=engine, keep_out=[disc])
    assert plan.status is ao.Status.OK
    centres = rp.cell_center(np.array(plan.cells))
    assert np.all(np.hypot(centres[:, 0] - disc[0], centres[:, 1] - disc[1]) > disc[2])
    assert plan.cost > free.cost
    # a disc over the goal: NO_PATH naming it; a disc smaller than a cell still blocks it
    over = rp.plan(start, goal, keep_out=[(97.0, 0.5, 0.1)])
    assert over.status is ao.Status.NO_PATH and over.blocked == "goal"
    assert "keep-out" in over.message
    with pytest.raises(InvalidInput):
        rp.plan(start, goal, keep_out=[(1.0, 2.0, -1.0)])
    with pytest.raises(InvalidInput):
        rp.plan(start, goal, keep_out=[("a", 2.0, 1.0)])


def test_off_map_points_raise(rp):
    with pytest.raises(OffMap, match="start_xy"):
        rp.plan((-50.0, 10.0), (100.0, 100.0))
    with pytest.raises(OffMap, match="goal"):
        rp.plan((10.0, 10.0), (100.0, 1000.0))
    with pytest.raises(OffMap, match="waypoint 0"):
        rp.plan((10.0, 10.0), (100.0, 100.0), waypoints=[(1e4, 0.0)])


def test_bad_arguments_raise(rp):
    a, b = (10.0, 10.0), (100.0, 100.0)
    with pytest.raises(UnknownName, match="objective"):
        rp.plan(a, b, objective="fun")
    with pytest.raises(UnknownName, match="heuristic"):
        rp.plan(a, b, heuristic="manhattan")
    with pytest.raises(UnknownName, match="engine"):
        rp.plan(a, b, engine="gpu")
    with pytest.raises(InvalidInput):
        rp.plan((1.0,), b)
    with pytest.raises(InvalidInput):
        rp.plan((np.nan, 1.0), b)
    with pytest.raises(InvalidInput):
        rp.plan("here", b)
    with pytest.raises(InvalidInput):
        rp.plan(a, b, waypoints=[(1.0, 2.0, 3.0)])
    with pytest.raises(InvalidInput, match="max_expansions"):
        rp.plan(a, b, max_expansions=0)
    with pytest.raises(InvalidInput, match="time_limit"):
        rp.plan(a, b, time_limit=-1.0)
    with pytest.raises(UnknownName):
        rp.cost_grid_for("fun")
    with pytest.raises(InvalidInput, match="8-neighbours"):
        rp.path_cost([(0, 0), (0, 2)])


@pytest.mark.parametrize("engine", ["python", "csgraph"])
def test_budgets_stop_the_search(rp, engine):
    a, b = rollable(rp, (12.0, 20.0)), rollable(rp, (380.0, 350.0))
    plan = rp.plan(a, b, engine=engine, max_expansions=50)
    assert plan.status is ao.Status.NODE_LIMIT
    assert "max_expansions" in plan.message and not plan.success
    big = RoutePlanner(satellite(n=200, seed=3))
    slow = big.plan(
        rollable(big, (20.0, 20.0)), rollable(big, (980.0, 980.0)), engine=engine, time_limit=1e-6
    )
    assert slow.status is ao.Status.TIMEOUT


def test_repr_and_features(rp):
    assert "RoutePlanner(80 x 80 cells of 5 m" in repr(rp)
    f = rp.features
    assert set(f) >= {"slope", "relief", "elevation", "known_fraction"}
    counts = np.bincount(rp.cell_class.ravel(), minlength=4)
    assert counts[CellClass.ROLL] > counts[CellClass.STEP] > counts[CellClass.IMPASSABLE] > 0


def test_plot_route(rp):
    import matplotlib

    matplotlib.use("Agg")
    from athlete_opt.viz.route import plot_route

    a, b, w = rollable(rp, (12.0, 20.0)), rollable(rp, (380.0, 350.0)), rollable(rp, (300.0, 60.0))
    plan = rp.plan(a, b, waypoints=[w])
    ax = plot_route(plan, rp)
    assert ax.get_title()
    assert len(ax.lines) >= 1
    ax2 = plot_route(rp.plan(a, b, objective="energy"))
    assert ax2 is not None
    import matplotlib.pyplot as plt

    plt.close("all")


# ------------------------------------------------------------------------------ refine
def _cell_plane(t: ao.Terrain, cx: float, cy: float, cs: float) -> tuple[float, float]:
    """Slope [rad] and relief [m] of the samples of ``t`` in the cell, by numpy lstsq."""
    xx, yy = np.meshgrid(t.x, t.y)
    z = np.asarray(t.elevation)
    m = (np.abs(xx - cx) <= 0.5 * cs) & (np.abs(yy - cy) <= 0.5 * cs) & np.isfinite(z)
    m &= (xx < cx + 0.5 * cs) & (yy < cy + 0.5 * cs)
    a = np.column_stack([np.ones(m.sum()), xx[m] - cx, yy[m] - cy])
    coef, *_ = np.linalg.lstsq(a, z[m], rcond=None)
    res = z[m] - a @ coef
    return math.atan(math.hypot(coef[1], coef[2])), float(res.max() - res.min())


def test_refine_takes_the_camera_map_where_it_covers_the_cells():
    # a flat satellite map; the cameras see a 0.6 m block and a 1.5 m block in two cells it
    # does not show, and a 15 deg ramp in a third
    fine = ao.Terrain.flat(size=(40.0, 20.0), center=(10.0, 0.0), resolution=0.1)
    sat = fine.coarsen(20)  # 2 m cells
    rp = RoutePlanner(sat, cell_size=4.0, edge_margin=0.0)
    cs = rp.cell_size
    xx, yy = np.meshgrid(fine.x, fine.y)
    c_step, c_wall, c_ramp = (
        tuple(rp.cell_center(rp.cell_of(p))) for p in [(6, 0), (14, 0), (22, 0)]
    )
    z = np.zeros_like(xx)
    z[(np.abs(xx - c_step[0]) < 0.8) & (np.abs(yy - c_step[1]) < 0.8)] = 0.6
    z[(np.abs(xx - c_wall[0]) < 0.8) & (np.abs(yy - c_wall[1]) < 0.8)] = 1.5
    # the ramp runs across the whole window, level beyond its cell (a slope, not a step)
    ramp = xx > c_ramp[0] - 0.5 * cs
    lo, hi = c_ramp[0] - 0.5 * cs, c_ramp[0] + 0.5 * cs
    z[ramp] = np.tan(np.radians(15.0)) * (np.clip(xx[ramp], lo, hi) - lo)
    seen = (np.abs(xx - 14.0) < 10.0) & (np.abs(yy) < 4.0)  # the camera window, NaN outside
    observed = fine.with_elevation(np.where(seen, z, np.nan))
    assert np.all(rp.cell_class == CellClass.ROLL)
    r2 = rp.refine(observed)
    cls = {p: CellClass(int(r2.cell_class[r2.cell_of(p)])) for p in [c_step, c_wall, c_ramp]}
    assert cls[c_step] is CellClass.STEP  # relief 0.6 m > roll height 0.125 m
    assert cls[c_wall] is CellClass.IMPASSABLE  # relief 1.5 m > climb 0.9 m
    assert cls[c_ramp] is CellClass.ROLL  # a plane: no relief, 15 deg < 25 deg
    for c in (c_step, c_wall, c_ramp):
        slope, relief = _cell_plane(observed, c[0], c[1], cs)
        f = r2.features
        cell = r2.cell_of(c)
        assert f["slope"][cell] == pytest.approx(slope, abs=1e-6)
        assert f["relief"][cell] == pytest.approx(relief, abs=1e-6)
    # only the cells the window covers (at least min_known of them) changed
    assert r2.observed_mask.any() and not r2.observed_mask.all()
    outside = ~r2.observed_mask
    np.testing.assert_array_equal(r2.cell_class[outside], rp.cell_class[outside])
    assert not rp.observed_mask.any()  # the original is unchanged
    # the robot's own cell keeps its class; refinements accumulate
    kept = rp.refine(observed, keep=[c_wall])
    assert kept.cell_class[kept.cell_of(c_wall)] == CellClass.ROLL
    again = kept.refine(fine.with_elevation(np.where(xx > 20.0, z, np.nan)))
    assert again.cell_class[again.cell_of(c_step)] == CellClass.STEP  # from the first map
    # a route on the refined map goes around the wall and its cost is the edge sum
    plan = r2.plan((0.0, 0.0), (28.0, 0.0))
    assert plan.status is ao.Status.OK
    assert r2.cell_of(c_wall) not in plan.cells
    assert plan.cost_of(plan.cells) == pytest.approx(plan.cost)
    assert plan.cost_of([r2.cell_of(c_wall), r2.cell_of((18.0, 0.0))]) == math.inf


def test_refine_rejects_bad_maps():
    fine = ao.Terrain.flat(size=(40.0, 20.0), center=(10.0, 0.0), resolution=0.1)
    rp = RoutePlanner(fine.coarsen(20), cell_size=4.0)
    with pytest.raises(InvalidInput, match="too coarse"):
        rp.refine(fine.coarsen(20))
    with pytest.raises(InvalidInput, match="Terrain"):
        rp.refine(np.zeros((10, 10)))


def test_refine_never_improves_the_friction_the_satellite_knew():
    # a 20 deg slope on ground of friction 0.3 is impassable (tan 20 deg > 0.3); the camera
    # map carries the default friction, which must not open it
    fine = ao.Terrain.ramp(math.radians(20.0), start=14.5, size=(40.0, 20.0), resolution=0.1)
    xx, _ = np.meshgrid(fine.x, fine.y)
    fine = fine.with_layers(friction=np.where(xx >= 14.5, 0.3, 0.8))
    rp = RoutePlanner(fine, cell_size=4.0, edge_margin=0.0)
    steep = rp.cell_class == CellClass.IMPASSABLE
    assert steep.any()
    seen = ao.Terrain.from_array(
        np.asarray(fine.elevation), resolution=fine.resolution, origin=fine.origin
    )  # same shape, default friction 0.8
    r2 = rp.refine(seen)
    seen_steep = steep & r2.observed_mask
    assert seen_steep.any()
    np.testing.assert_array_equal(r2.cell_class[seen_steep], CellClass.IMPASSABLE)
    assert np.all(r2.features["min_friction"] <= rp.features["min_friction"] + 1e-12)


def test_leave_start_plans_out_of_an_impassable_start_cell():
    t = ao.Terrain.flat(size=(40.0, 20.0), center=(10.0, 0.0), resolution=0.1)
    z = np.array(t.elevation)
    xx, yy = np.meshgrid(t.x, t.y)
    # a rock in the start cell: no corridor as wide as the robot passes it in that cell
    z[(np.abs(xx - 0.5) < 1.5) & (np.abs(yy) < 1.5)] = 2.0
    rp = RoutePlanner(t.with_elevation(z), cell_size=4.0, edge_margin=0.0)
    assert rp.cell_class[rp.cell_of((1.0, 0.0))] == CellClass.IMPASSABLE
    stuck = rp.plan((1.0, 0.0), (20.0, 0.0))
    assert stuck.status is ao.Status.NO_PATH and stuck.blocked == "start"
    out = rp.plan((1.0, 0.0), (20.0, 0.0), leave_start=True)
    assert out.status is ao.Status.OK and out.cells[0] == rp.cell_of((1.0, 0.0))
    finite = rp.cost_grid[np.isfinite(rp.cost_grid)]
    assert out.cost_grid[out.cells[0]] == pytest.approx(finite.max())
    assert out.cost == pytest.approx(out.cost_of(out.cells))
    with pytest.raises(InvalidInput, match="outside"):
        out.cost_of([(0, 0), (-1, 0)])


# ------------------------------------------------------------------------------ swept corridors
def ridge_map(gap_y: float, gap: float, height: float = 0.9) -> ao.Terrain:
    """40 x 40 m at 0.1 m: a ``height`` rock ridge 1.2 m thick across x = 0, one gap."""
    t = ao.Terrain.flat(size=(40.0, 40.0), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    z = np.where((np.abs(xx) < 0.6) & (np.abs(yy - gap_y) > 0.5 * gap), height, 0.0)
    return t.with_elevation(z)


def crossing(plan, x: float = 0.0) -> float:
    """y [m] where the route polyline crosses the line x = ``x``."""
    xy = plan.xy
    k = int(np.flatnonzero(np.diff(np.sign(xy[:, 0] - x)) != 0)[0])
    a, b = xy[k], xy[k + 1]
    return float(a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]))


def edge_dijkstra(edges: np.ndarray, start: tuple, goal: tuple) -> float:
    """Optimum over the directed edge costs ``edges[r, c, k]`` (to neighbour k), from scratch."""
    rows, cols, _ = edges.shape
    nbrs = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            for k, (dr, dc) in enumerate(nbrs):
                if 0 <= r + dr < rows and 0 <= c + dc < cols and np.isfinite(edges[r, c, k]):
                    src.append(r * cols + c)
                    dst.append((r + dr) * cols + c + dc)
                    w.append(edges[r, c, k])
    g = csr_matrix((w, (src, dst)), shape=(rows * cols, rows * cols))
    return float(dijkstra(g, indices=start[0] * cols + start[1])[goal[0] * cols + goal[1]])


@pytest.mark.parametrize("gap_y", [0.0, 2.5, -4.9, 6.1])  # on a cell centre, a boundary, off both
def test_a_gap_as_wide_as_the_robot_is_found_wherever_it_falls_on_the_grid(gap_y):
    """The footprint (radius 2.75 m, + 0.25 m each side) sweeps through a 7.5 m gap.

    The cells are 5 m: a gap on a cell boundary holds ridge rock in both cells, and the
    whole-cell class closed it. The route crosses the ridge where a disc of the footprint's
    radius clears every ridge sample (checked on the terrain), and its cost is the optimum
    of the planner's own edge costs (an independent Dijkstra).
    """
    t = ridge_map(gap_y, 7.5)
    rp = RoutePlanner(t)
    plan = rp.plan((-15.0, 0.0), (15.0, 0.0))
    assert plan.status is ao.Status.OK
    y = crossing(plan)
    xx, yy = np.meshgrid(t.x, t.y)
    rock = np.asarray(t.elevation) > 0.5
    clearance = np.hypot(xx[rock], yy[rock] - y).min()
    assert clearance >= rp.footprint_radius
    edges = rp.edge_costs()
    assert plan.cost == pytest.approx(edge_dijkstra(edges, plan.cells[0], plan.cells[-1]), rel=1e-9)
    assert plan.cost == pytest.approx(plan.cost_of(plan.cells), rel=1e-12)
    for engine in ("python", "csgraph"):
        assert rp.plan((-15.0, 0.0), (15.0, 0.0), engine=engine).cost == pytest.approx(plan.cost)


@pytest.mark.parametrize("gap_y", [0.0, 2.5, -4.9])
def test_a_gap_narrower_than_the_robot_is_not_routed_through(gap_y):
    rp = RoutePlanner(ridge_map(gap_y, 5.0))  # the robot is 5.5 m wide
    plan = rp.plan((-15.0, 0.0), (15.0, 0.0))
    assert plan.status is ao.Status.NO_PATH and plan.blocked == "goal"
    # a ridge the legs can climb (0.6 m) is a step, not a wall: the route crosses it anywhere
    low = RoutePlanner(ridge_map(gap_y, 5.0, height=0.6)).plan((-15.0, 0.0), (15.0, 0.0))
    assert low.status is ao.Status.OK


def test_refine_sweeps_the_camera_map_and_opens_the_gap():
    """The satellite (2 m) does not show the ridge; the cameras do, with its gap off-grid."""
    truth = ridge_map(2.5, 7.5)
    sat = truth.coarsen(20)
    rp = RoutePlanner(sat, cell_size=4.0)
    seen = RoutePlanner(sat, cell_size=4.0).refine(truth)
    assert seen.observed_mask.all() and not rp.observed_mask.any()
    plan = seen.plan((-15.0, 0.0), (15.0, 0.0))
    assert plan.status is ao.Status.OK
    xx, yy = np.meshgrid(truth.x, truth.y)
    rock = np.asarray(truth.elevation) > 0.5
    assert np.hypot(xx[rock], yy[rock] - crossing(plan)).min() >= seen.footprint_radius
    assert plan.cost == pytest.approx(
        edge_dijkstra(seen.edge_costs(), plan.cells[0], plan.cells[-1]), rel=1e-9
    )
    closed = RoutePlanner(sat, cell_size=4.0).refine(ridge_map(2.5, 5.0))
    assert closed.plan((-15.0, 0.0), (15.0, 0.0)).status is ao.Status.NO_PATH


def crater_map() -> ao.Terrain:
    """A 2 m wall across x = 0 with two 9 m openings.

    Opening A (|y| < 4.5, on the straight line) holds a robot-sized crater: a paraboloid bowl
    3.5 m in radius and 0.8 m deep. Opening B (centred at y = 13 m) holds a 0.6 m rock.
    """
    t = ao.Terrain.flat(size=(40.0, 44.0), resolution=0.1, center=(0.0, 4.0))
    xx, yy = np.meshgrid(t.x, t.y)
    openings = (np.abs(yy) < 4.5) | (np.abs(yy - 13.0) < 4.5)
    z = np.where((np.abs(xx) < 0.6) & ~openings, 2.0, 0.0)
    d = np.hypot(xx, yy)
    z = z + np.where(d < 3.5, -0.8 * (1.0 - (d / 3.5) ** 2), 0.0)
    z = np.where((np.abs(xx) < 0.4) & (np.abs(yy - 13.0) < 0.4), 0.6, z)
    return t.with_elevation(z)


def test_a_crater_is_priced_as_a_bowl_not_as_a_rock():
    """The route takes the longer way through the rock's opening, round the crater.

    Priced like a rock of its depth (``bowl_factor=1``), the crater's opening is the cheaper
    way: the bowl price is what sends the route round it.
    """
    t = crater_map()
    rp = RoutePlanner(t)
    plan = rp.plan((-15.0, 0.0), (15.0, 0.0))
    assert plan.status is ao.Status.OK
    assert 8.5 < crossing(plan) < 17.5  # through opening B
    assert np.hypot(*plan.xy.T).min() > 3.5  # never over the crater
    as_rock = RoutePlanner(t, cost_model=RouteCostModel(bowl_factor=1.0))
    direct = as_rock.plan((-15.0, 0.0), (15.0, 0.0))
    assert abs(crossing(direct)) < 4.5  # through the crater's opening A
    assert direct.length < plan.length  # A is the shorter way
    # on the bowl-priced map the direct way costs more than the way round
    assert rp.path_cost(direct.cells) > plan.cost
    with pytest.raises(InvalidInput):
        RouteCostModel(bowl_factor=0.5)


def wall_map(res: float = 0.1) -> ao.Terrain:
    """36 x 36 m flat, a 2 m wall 1 m thick across the straight line: x in [12, 13], |y| < 5."""
    t = ao.Terrain.flat(size=(36.0, 36.0), center=(10.0, 0.0), resolution=res)
    xx, yy = np.meshgrid(t.x, t.y)
    return t.with_elevation(np.where((np.abs(xx - 12.5) < 0.5) & (np.abs(yy) < 5.0), 2.0, 0.0))


def wall_distance(p: np.ndarray) -> np.ndarray:
    """Distance [m] from points ``(n, 2)`` to the wall's rectangle (exact geometry)."""
    dx = np.maximum(np.abs(p[:, 0] - 12.5) - 0.5, 0.0)
    dy = np.maximum(np.abs(p[:, 1]) - 5.0, 0.0)
    return np.hypot(dx, dy)


def dense(xy: np.ndarray, ds: float = 0.05) -> np.ndarray:
    out = [xy[0]]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / ds)))
        out.extend(a + (b - a) * t for t in np.linspace(0.0, 1.0, n + 1)[1:])
    return np.array(out)


@pytest.mark.parametrize("refined", [False, True])
def test_route_points_keep_the_footprint_clear_of_a_wall(refined):
    """Every point of the route polyline keeps the footprint's half width from the wall.

    ``refined``: the satellite map (0.5 m) misses the wall and the camera map shows it, so the
    route's edges past the wall's corner are priced by the cell rule (5 m cells, the robot as
    a point); the polyline still wraps round the corner at the footprint's clearance.
    """
    t = wall_map()
    start = (6.5, -0.5) if refined else (0.0, 0.0)
    if refined:  # the cameras' view from the start: the wall and the cells beside it
        sat = ao.Terrain.flat(size=(36.0, 36.0), center=(10.0, 0.0), resolution=0.5)
        rp = RoutePlanner(sat).refine(t.crop(start, 7.0))
    else:
        rp = RoutePlanner(t)
    plan = rp.plan(start, (22.0, 0.0), leave_start=True)
    assert plan.status is ao.Status.OK
    need = rp.footprint_radius + 0.5 * rp.cost_model.corridor_margin
    d = wall_distance(dense(plan.xy))
    assert d.min() >= need - 0.15, d.min()  # the clearance layer's 0.25 m samples
    # and the polyline ends where the plan says
    assert np.allclose(plan.xy[0], start) and np.allclose(plan.xy[-1], (22.0, 0.0))


# ------------------------------------------------------------------------------ optimistic
def _band_map(kind: str) -> ao.Terrain:
    """A 2 m 'satellite' map, 80 x 40 m, flat but for a band across it at x = 36-44 m.

    ``rubble``: 4 m blocks alternately 0.6 m up and down (closed by relief only: the cells'
    quadratic fit leaves a 1.2 m residual range); ``cliff``: a 10 m step up at x = 40 (the
    quadratic fit smooths it to a slope a wheel could climb, but its cells span 10 m).
    """
    x = np.arange(41) * 2.0
    y = np.arange(21) * 2.0
    xx, yy = np.meshgrid(x, y)
    if kind == "rubble":
        sign = (-1.0) ** (np.floor(xx / 4.0) + np.floor(yy / 4.0))
        z = np.where(np.abs(xx - 40.0) <= 4.0, 0.6 * sign, 0.0)
    else:
        z = np.where(xx >= 40.0, 10.0, 0.0)
    return ao.Terrain.from_array(z, 2.0, name=kind)


def test_optimistic_opens_unseen_cells_closed_by_relief_only():
    rp = RoutePlanner(_band_map("rubble"), cell_size=4.0, edge_margin=0.0)
    start, goal = (6.0, 20.0), (74.0, 20.0)
    assert rp.plan(start, goal).status is ao.Status.NO_PATH
    hopeful = rp.optimistic()
    assert hopeful is not rp and rp.plan(start, goal).status is ao.Status.NO_PATH  # unchanged
    plan = hopeful.plan(start, goal)
    assert plan.status is ao.Status.OK, plan.message
    crossed = [c for c in plan.cells if rp.cell_class[c] == CellClass.IMPASSABLE]
    assert crossed and all(hopeful.cell_class[c] == CellClass.STEP for c in crossed)
    assert all(36.0 - 6.0 <= rp.cell_center(c)[0] <= 44.0 + 6.0 for c in crossed)
    # priced as the hardest step: step_factor (1 + (climb - roll_height) / span) x rolling
    m, t = hopeful.cost_model, hopeful.thresholds
    climb = t.step_height - m.step_margin
    expect = m.step_factor * (1.0 + (climb - t.roll_height) / (t.step_height - t.roll_height))
    for c in crossed:
        roll = (1.0 + m.slope_time_factor * math.tan(rp.features["slope"][c])) / t.roll_speed
        assert hopeful.cost_grid[c] == pytest.approx(expect * roll, rel=1e-9)


def test_optimistic_keeps_slopes_and_what_the_cameras_saw_closed():
    cliff = RoutePlanner(_band_map("cliff"), cell_size=4.0, edge_margin=0.0)
    assert cliff.plan((6.0, 20.0), (74.0, 20.0)).status is ao.Status.NO_PATH
    assert cliff.optimistic().plan((6.0, 20.0), (74.0, 20.0)).status is ao.Status.NO_PATH
    # the cameras see the rubble band as a 1 m wall all across: refined, it stays closed
    rp = RoutePlanner(_band_map("rubble"), cell_size=4.0, edge_margin=0.0)
    fx, fy = np.arange(30.0, 50.0 + 1e-9, 0.1), np.arange(0.0, 40.0 + 1e-9, 0.1)
    wall = np.where(np.abs(fx[None, :] - 40.0) < 0.6, 1.0, 0.0) + 0.0 * fy[:, None]
    seen = rp.refine(ao.Terrain.from_array(wall, 0.1, origin=(30.0, 0.0)))
    assert seen.observed_mask[rp.cell_of((40.0, 20.0))]
    assert seen.optimistic().plan((6.0, 20.0), (74.0, 20.0)).status is ao.Status.NO_PATH
