"""Route planner on a 1000 x 1000 satellite-like grid, against scipy's Dijkstra on the same graph.

The map: 5 km x 5 km at 5 m (one route cell per terrain cell), smooth hills (median slope ~7
deg), rough patches (stepping cells, ~16 %) and rubble (impassable, ~2 %). The route crosses it
corner to corner.

Baseline: ``scipy.sparse.csgraph.dijkstra`` from the start cell on the same 8-connected graph
with the same edge rule ``d (c_a + c_b) / 2``, built from ``cost_grid`` with vectorised numpy
(padded flat indices, CSR assembled directly: no sorting). Its time is graph build + solve. The
planner's times are whole ``plan`` calls: "cold" is the first plan of the planner (it builds
its neighbour table), "warm" a later plan (replanning). Everything is measured in the same run;
the machine is shared, so the figures move by +-30 % between runs. ``--fine-only`` prints only
the fine-terrain figures (swept gaps, route clearance past a wall): seconds; ``--oblique``
only the atlas of gaps at an angle to the grid (:func:`oblique_atlas`): about a minute;
``--camera`` only the gaps on the cameras' map (:func:`camera_atlas`, a route-only camera loop
over oblique ridges): minutes.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.ndimage import gaussian_filter
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import athlete_opt as ao
from athlete_opt.route import CellClass, RoutePlanner

N = 1000
RES = 5.0


def satellite(n: int = N, res: float = RES, seed: int = 0) -> ao.Terrain:
    rng = np.random.default_rng(seed)

    def field(sigma: float) -> np.ndarray:
        f = gaussian_filter(rng.normal(size=(n, n)), sigma, mode="wrap")
        return (f - f.mean()) / f.std()

    z = 25.0 * field(40) + 4.0 * field(10)
    rough = field(12)
    noise = rng.normal(size=(n, n))
    z += np.where(rough > 1.0, 0.12, 0.0) * noise
    z += np.where(rough > 2.0, 0.5, 0.0) * noise
    return ao.Terrain.from_array(z, res, name="satellite")


def scipy_baseline(cost: np.ndarray, cell: float, start: tuple, goal: tuple) -> dict:
    t0 = time.perf_counter()
    rows, cols = cost.shape
    pad = np.full((rows + 2, cols + 2), np.inf)
    pad[1:-1, 1:-1] = cost
    width = cols + 2
    n = pad.size
    flat = pad.ravel()
    nbrs = [(0, 1, 1.0), (0, -1, 1.0), (1, 0, 1.0), (-1, 0, 1.0)]
    nbrs += [
        (1, 1, math.sqrt(2)),
        (1, -1, math.sqrt(2)),
        (-1, 1, math.sqrt(2)),
        (-1, -1, math.sqrt(2)),
    ]
    offs = np.array([dr * width + dc for dr, dc, _ in nbrs])
    dist = np.array([d for _, _, d in nbrs]) * cell
    inner = np.arange(width + 1, n - width - 1)
    nb = inner[:, None] + offs[None, :]
    w = dist[None, :] * 0.5 * (flat[inner][:, None] + flat[nb])
    ok = np.isfinite(w)
    count = np.zeros(n, dtype=np.int64)
    count[inner] = ok.sum(axis=1)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(count, out=indptr[1:])
    graph = csr_matrix((w[ok], nb[ok], indptr), shape=(n, n))
    t1 = time.perf_counter()
    d = dijkstra(graph, directed=True, indices=(start[0] + 1) * width + start[1] + 1)
    t2 = time.perf_counter()
    return {
        "build_s": t1 - t0,
        "solve_s": t2 - t1,
        "total_s": t2 - t0,
        "edges": int(graph.nnz),
        "cost": float(d[(goal[0] + 1) * width + goal[1] + 1]),
    }


def rollable(rp: RoutePlanner, xy) -> tuple[float, float]:
    rows, cols = np.nonzero(rp.cell_class == CellClass.ROLL)
    c = rp.cell_center(np.stack([rows, cols], axis=1))
    k = int(np.argmin(np.hypot(*(c - np.asarray(xy)).T)))
    return float(c[k, 0]), float(c[k, 1])


def _setup() -> tuple[RoutePlanner, tuple, tuple, float, float]:
    t0 = time.perf_counter()
    terrain = satellite()
    t_gen = time.perf_counter() - t0
    t0 = time.perf_counter()
    rp = RoutePlanner(terrain)
    t_build = time.perf_counter() - t0
    start = rollable(rp, (0.05 * N * RES, 0.05 * N * RES))
    goal = rollable(rp, (0.95 * N * RES, 0.93 * N * RES))
    return rp, start, goal, t_gen, t_build


def cold(which: str) -> dict:
    """One first call in a fresh process (pays first-touch of its large arrays)."""
    rp, start, goal, _, _ = _setup()
    if which == "planner":
        plan = rp.plan(start, goal)
        return {"s": plan.solve_time, "cost": plan.cost}
    r = scipy_baseline(rp.cost_grid, rp.cell_size, rp.cell_of(start), rp.cell_of(goal))
    return {"s": r["total_s"], "cost": r["cost"], "build_s": r["build_s"], "solve_s": r["solve_s"]}


def _cold_subprocess(which: str) -> dict:
    import subprocess

    out = subprocess.run(
        [sys.executable, __file__, "--cold", which], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> dict:
    rp, start, goal, t_gen, t_build = _setup()
    print(f"[route] planner built in {t_build:.2f} s: {rp}", file=sys.stderr)
    cold_planner = _cold_subprocess("planner")
    cold_scipy = _cold_subprocess("scipy")
    print(
        f"[route] cold: planner {cold_planner['s']:.3f} s, scipy {cold_scipy['s']:.3f} s",
        file=sys.stderr,
    )
    first = rp.plan(start, goal)  # warm-up of this process
    warm = [rp.plan(start, goal) for _ in range(3)]
    warm_t = min(p.solve_time for p in warm)
    rp.plan(start, goal, engine="python")
    py = rp.plan(start, goal, engine="python")
    eu = rp.plan(start, goal, engine="python", heuristic="euclidean")
    cells = (first.cells[0], first.cells[-1])
    scipy_baseline(rp.cost_grid, rp.cell_size, *cells)  # warm-up
    base = [scipy_baseline(rp.cost_grid, rp.cell_size, *cells) for _ in range(3)]
    b = min(base, key=lambda r: r["total_s"])
    for cost in (b["cost"], cold_planner["cost"], cold_scipy["cost"], py.cost, eu.cost):
        assert abs(cost - first.cost) <= 1e-9 * first.cost, (cost, first.cost)
    counts = np.bincount(rp.cell_class.ravel(), minlength=4)
    refine_s, refined = refine_figures()
    return {
        "grid": list(rp.shape),
        "cell_size_m": rp.cell_size,
        "cells_roll_step_impassable": [int(c) for c in counts[:3]],
        "terrain_generation_s": round(t_gen, 3),
        "planner_build_s": round(t_build, 3),
        "route_cells": len(first.cells),
        "route_cost_s": round(first.cost, 3),
        "engine": first.engine,
        "nodes_expanded": first.nodes_expanded,
        "plan_cold_s": round(cold_planner["s"], 3),
        "plan_warm_s": round(warm_t, 3),
        "scipy_cold_s": round(cold_scipy["s"], 3),
        "scipy_warm_build_s": round(b["build_s"], 3),
        "scipy_warm_solve_s": round(b["solve_s"], 3),
        "scipy_warm_s": round(b["total_s"], 3),
        "scipy_edges": b["edges"],
        "ratio_cold": round(cold_planner["s"] / cold_scipy["s"], 3),
        "ratio_warm": round(warm_t / b["total_s"], 3),
        "python_engine_s": round(py.solve_time, 3),
        "python_engine_nodes": py.nodes_expanded,
        "ratio_python_engine_warm": round(py.solve_time / b["total_s"], 3),
        "python_euclidean_s": round(eu.solve_time, 3),
        "python_euclidean_nodes": eu.nodes_expanded,
        "same_cost_everywhere": True,
        "refine_camera_window_s": round(refine_s, 4),
        "refine_cells": refined,
        **gap_figures(),
        **keep_out_figures(),
        **wall_figures(),
    }


def gap_figures() -> dict:
    """Swept corridors: a 0.9 m ridge across a 60 x 40 m map at 0.1 m, one gap, 5 m cells.

    Gaps of 7.5 m (the robot is 5.5 m wide, the corridor 6.0 m) at positions on, between and
    off the cell centres must be found; 5.0 m gaps must not. Reference in the same run: the
    plane-fit cell features of the same terrain (what the planner computed before it swept
    corridors), so ``sweep_ratio`` is the planner's construction time over that.
    """
    from athlete_opt.route.cells import cell_features

    found, blocked, build = [], [], []
    positions = [0.0, 1.3, 2.5, 3.7, -4.9, 6.1, -7.4, 8.8]
    for gap, out in ((7.5, found), (5.0, blocked)):
        for gy in positions:
            t = ao.Terrain.flat(size=(60.0, 40.0), resolution=0.1)
            xx, yy = np.meshgrid(t.x, t.y)
            t = t.with_elevation(
                np.where((np.abs(xx) < 0.6) & (np.abs(yy - gy) > gap / 2), 0.9, 0.0)
            )
            t0 = time.perf_counter()
            rp = RoutePlanner(t)
            build.append(time.perf_counter() - t0)
            out.append(rp.plan((-20.0, 0.0), (20.0, 0.0)).success)
    t0 = time.perf_counter()
    cell_features(t, 50)
    ref = time.perf_counter() - t0
    return {
        "gap_7_5m_found": f"{sum(found)}/{len(found)}",
        "gap_5_0m_routed": f"{sum(blocked)}/{len(blocked)}",
        "corridor_build_s_mean": round(float(np.mean(build)), 3),
        "cell_features_s": round(ref, 3),
        "sweep_ratio": round(float(np.mean(build)) / ref, 1) if ref > 0 else None,
    }


def keep_out_figures() -> dict:
    """Keep-out discs beside a robot-wide gap (the executive's failures near a ridge).

    The gap figures' ridge with a 7.5 m gap at the same eight positions; six discs where moves
    failed beside it and elsewhere (two 0.5 m discs on the rock 0.5 m outside the gap's edges,
    four 1-2 m discs further off), and a seventh 0.5 m disc in the gap. Figures: the gaps found
    past the six discs (goal 8/8), the routes the seventh disc closes and whose report names it
    alone (goal 8/8), and the plan time with the six discs over the plan time without any
    (the reference, measured in the same run on the same planner; CPU and wall).
    """
    found, named, with_cpu, without_cpu, with_wall, without_wall = 0, 0, [], [], [], []
    positions = [0.0, 1.3, 2.5, 3.7, -4.9, 6.1, -7.4, 8.8]
    start, goal = (-20.0, 0.0), (20.0, 0.0)
    for gy in positions:
        t = ao.Terrain.flat(size=(60.0, 40.0), resolution=0.1)
        xx, yy = np.meshgrid(t.x, t.y)
        t = t.with_elevation(np.where((np.abs(xx) < 0.6) & (np.abs(yy - gy) > 3.75), 0.9, 0.0))
        rp = RoutePlanner(t)
        discs = [
            (0.0, gy + 4.25, 0.5),
            (0.0, gy - 4.25, 0.5),
            (0.5, gy + 9.0, 2.0),
            (-0.5, gy - 9.0, 2.0),
            (-8.0, 12.0, 2.0),
            (8.0, -12.0, 1.0),
        ]
        rp.plan(start, goal)  # warm the edge costs
        c0, w0 = time.process_time(), time.perf_counter()
        rp.plan(start, goal)
        c1, w1 = time.process_time(), time.perf_counter()
        found += rp.plan(start, goal, keep_out=discs).success
        c2, w2 = time.process_time(), time.perf_counter()
        without_cpu.append(c1 - c0)
        without_wall.append(w1 - w0)
        with_cpu.append(c2 - c1)
        with_wall.append(w2 - w1)
        shut = rp.plan(start, goal, keep_out=[*discs, (0.0, gy, 0.5)])
        named += (not shut.success) and shut.blocking_discs == (len(discs),)
    cpu0, cpu1 = float(np.sum(without_cpu)), float(np.sum(with_cpu))
    return {
        "keep_out_gap_found": f"{found}/{len(positions)}",
        "keep_out_gap_disc_named": f"{named}/{len(positions)}",
        "keep_out_plan_cpu_s": round(cpu1 / len(positions), 4),
        "keep_out_plan_cpu_ratio": round(cpu1 / cpu0, 2) if cpu0 > 0 else None,
        "keep_out_plan_wall_ratio": round(float(np.sum(with_wall) / np.sum(without_wall)), 2),
    }


def wall_figures() -> dict:
    """Route points past a wall the satellite missed (the executive's wall test, on its own).

    A 2 m wall 1 m thick across the straight line (x in [12, 13], |y| < 5) on flat ground; the
    satellite map (0.5 m) is flat, one camera view (7 m around the robot at (6.5, -0.5))
    shows the wall, the route's edges past its corner are priced by the cell rule. Figures:
    the smallest distance from the route polyline to the wall (exact geometry) against what
    the footprint needs (radius + half the corridor margin), and, as the reference in the same
    run, that of the polyline through the route cells' centres (the points before they kept
    the clearance).
    """
    t = ao.Terrain.flat(size=(36.0, 36.0), center=(10.0, 0.0), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    t = t.with_elevation(np.where((np.abs(xx - 12.5) < 0.5) & (np.abs(yy) < 5.0), 2.0, 0.0))
    sat = ao.Terrain.flat(size=(36.0, 36.0), center=(10.0, 0.0), resolution=0.5)
    start, goal = np.array([6.5, -0.5]), np.array([22.0, 0.0])
    rp = RoutePlanner(sat).refine(t.crop(tuple(start), 7.0))
    plan = rp.plan(start, goal, leave_start=True)

    def clearance(xy: np.ndarray) -> float:
        pts = [xy[0]]
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / 0.05)))
            pts.extend(a + (b - a) * k / n for k in range(1, n + 1))
        p = np.array(pts)
        dx = np.maximum(np.abs(p[:, 0] - 12.5) - 0.5, 0.0)
        dy = np.maximum(np.abs(p[:, 1]) - 5.0, 0.0)
        return float(np.hypot(dx, dy).min())

    centres = rp.cell_center(np.array(plan.cells))
    centres[0], centres[-1] = start, goal
    return {
        "wall_route_clearance_m": round(clearance(plan.xy), 3),
        "wall_cell_centres_clearance_m": round(clearance(centres), 3),
        "wall_clearance_needed_m": rp.footprint_radius + 0.5 * rp.cost_model.corridor_margin,
    }


def refine_figures() -> tuple[float, int]:
    """``RoutePlanner.refine`` with one camera window (20 m x 20 m at 0.1 m, 4 m route cells).

    The executive does this after every observation; the figure is the best of 5 calls.
    """
    fine = ao.Terrain.flat(size=(120.0, 60.0), center=(60.0, 0.0), resolution=0.1)
    rng = np.random.default_rng(1)
    z = gaussian_filter(rng.normal(size=fine.shape), 20.0) * 5.0
    fine = fine.with_elevation(z)
    rp = RoutePlanner(fine.coarsen(20), cell_size=4.0)
    window = fine.crop((60.0, 0.0), 10.0)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        out = rp.refine(window)
        times.append(time.perf_counter() - t0)
    return min(times), int(out.observed_mask.sum())


def oblique_atlas() -> dict:
    """Gaps at an angle to the grid: which are found, and how far the route keeps off the rock.

    A 0.9 m ridge 1.2 m thick through the middle of a 44 x 44 m map at 0.1 m, its normal at
    ``angle`` to x, one gap of width ``gap`` centred ``offset`` along it; start and goal 15 m
    either side along the normal; default (5 m) and 4 m cells. The robot and its margin are
    6.0 m wide: gaps of 6.1 m and more must be found, 5.8 m and less must not. Figures per
    width: how many of its cases were routed, the smallest distance from the densified route
    polyline to a rock sample less the footprint radius (>= 0: the footprint clears the
    rock), and the mean CPU time of construction + plan; reference in the same run: the
    plane-fit cell features of one of the maps (what the planner computed before it swept).
    """
    from scipy.spatial import cKDTree

    from athlete_opt.route.cells import cell_features

    angles, offsets, cells = (0, 15, 25, 45, 60, 80), (0.0, 1.7, -3.3), (None, 4.0)
    out: dict = {}
    wrong, cpu = 0, []
    for gap in (5.0, 5.5, 5.8, 6.1, 6.3, 7.0, 9.0):
        routed, margin = 0, math.inf
        for ang in angles:
            a = math.radians(ang)
            n = np.array([math.cos(a), math.sin(a)])
            for off in offsets:
                t = ao.Terrain.flat(size=(44.0, 44.0), resolution=0.1)
                xx, yy = np.meshgrid(t.x, t.y)
                d, s = xx * n[0] + yy * n[1], -xx * n[1] + yy * n[0]
                z = np.where((np.abs(d) < 0.6) & (np.abs(s - off) > gap / 2), 0.9, 0.0)
                t = t.with_elevation(z)
                rock = cKDTree(np.c_[xx[z > 0.5], yy[z > 0.5]])
                for cell in cells:
                    c0 = time.process_time()
                    rp = RoutePlanner(t, cell_size=cell)
                    plan = rp.plan(-15.0 * n, 15.0 * n)
                    cpu.append(time.process_time() - c0)
                    wrong += plan.success != (gap > 6.0)
                    if plan.success:
                        routed += 1
                        xy = plan.xy
                        pts = [xy[0]]
                        for p, q in zip(xy[:-1], xy[1:], strict=True):
                            k = max(1, int(math.ceil(float(np.hypot(*(q - p))) / 0.05)))
                            pts.extend(p + (q - p) * j / k for j in range(1, k + 1))
                        m = float(rock.query(np.array(pts))[0].min()) - rp.footprint_radius
                        margin = min(margin, m)
        key = f"gap_{gap:g}m".replace(".", "_")
        out[f"{key}_routed"] = f"{routed}/{len(angles) * len(offsets) * len(cells)}"
        out[f"{key}_clearance_margin_m"] = round(margin, 3) if routed else None
    c0 = time.process_time()
    cell_features(t, 40)
    ref = time.process_time() - c0
    return _atlas_summary(out, wrong, cpu, ("build_plan", "cell_features", "build"), ref)


def camera_atlas() -> dict:
    """Gaps on the cameras' map: the route-only camera loop over oblique ridges.

    ``tests/test_route_camera_map.camera_loop``: the robot starts 15 m before a 0.9 m ridge
    (40 x 40 m, the ridge spanning it), and each step the cameras ray-cast the truth, the
    terrain memory fuses it, the 4 m route map is refined and replanned and the robot moves
    3 m along the route (at most 30 steps). Per width: the cases whose robot crossed the
    ridge (through gaps of 6.1 m and more it must, through narrower ones never), those that
    also reached the goal within the steps, the mean steps and the mean CPU time per loop;
    wrong decisions in all (a crossing missed or made wrongly); reference in the same run:
    one refinement with a full 20 m camera window on flat ground.
    """
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_route_camera_map import camera_loop

    out: dict = {}
    wrong, cpu = 0, []
    for gap in (5.5, 5.8, 6.3, 7.0):
        crossings, arrivals, steps = 0, 0, []
        for ang in (0.0, 25.0, 45.0):
            for off in (0.0, 1.7, -3.3):
                c0 = time.process_time()
                _, n, visited, status, _ = camera_loop(ang, gap, off)
                cpu.append(time.process_time() - c0)
                crossed = bool((visited @ n > 0.0).any())
                crossings += crossed
                arrivals += bool(np.hypot(*(visited[-1] - 15.0 * n)) < 1.0)
                steps.append(len(visited) - 1)
                wrong += crossed != (gap > 6.0)
        key = f"gap_{gap:g}m".replace(".", "_")
        out[f"{key}_crossed"] = f"{crossings}/9"
        out[f"{key}_arrived"] = f"{arrivals}/9"
        out[f"{key}_steps_mean"] = round(float(np.mean(steps)), 1)
    flat = ao.Terrain.flat(size=(40.0, 40.0), resolution=0.1)
    rp = RoutePlanner(ao.Terrain.flat(size=(40.0, 40.0), resolution=2.0), cell_size=4.0)
    c0 = time.process_time()
    rp.refine(flat.crop((0.0, 0.0), 10.0))
    ref = time.process_time() - c0
    return _atlas_summary(out, wrong, cpu, ("loop", "refine", "loop"), ref)


def _atlas_summary(
    out: dict, wrong: int, cpu: list[float], names: tuple[str, str, str], ref: float
) -> dict:
    """``out`` with the wrong decisions, the mean CPU time and its ratio to the reference."""
    what, ref_name, ratio = names
    out["wrong_decisions"] = wrong
    out[f"{what}_cpu_s_mean"] = round(float(np.mean(cpu)), 3)
    out[f"{ref_name}_cpu_s"] = round(ref, 3)
    out[f"{ratio}_ratio"] = round(float(np.mean(cpu)) / ref, 1) if ref > 0 else None
    return out


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--cold":
        print(json.dumps(cold(sys.argv[2])))
    elif sys.argv[1:] == ["--camera"]:  # the gaps on the cameras' map alone (minutes)
        print(json.dumps(camera_atlas()))
    elif sys.argv[1:] == ["--oblique"]:  # the oblique-gap atlas alone (about a minute)
        print(json.dumps(oblique_atlas()))
    elif sys.argv[1:] == ["--fine-only"]:  # the fine-terrain figures alone (seconds)
        print(json.dumps({**gap_figures(), **keep_out_figures(), **wall_figures()}))
    else:
        print(json.dumps(main()))
