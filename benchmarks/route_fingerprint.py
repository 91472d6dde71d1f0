"""The route layer's answers on a fixed set of terrains, to prove a restructuring changed nothing.

``dump OUT.pkl`` writes, for each case (flat ground, ledges, the oblique ridges of
``bench_route.py --oblique``, a crater, the satellite and camera refinements of base camp seeds
1, 4 and 7, the replayed camera maps of ``tests/data/basecamp_seed7_route_maps.npz``, a coarse
satellite map with every objective, engine, reward, waypoint and keep-out option), everything
the public API of :class:`athlete_opt.route.RoutePlanner` returns: cell features, classes, cost
grids and directed edge costs of every objective, the swept and observed masks, plans (status,
cells, polyline, cost, segment costs, expansions, messages, blocking discs), the planners of
``refine`` and ``optimistic`` with the same, and the cell features of the plane fits.
``compare A.pkl B.pkl`` compares two dumps exactly (bitwise, NaN equal to NaN; only the wall
times ``solve_time`` are left out) and prints a JSON summary with each dump's digest. Nothing
is stored in the repository: dump on the code before a change, dump after, compare.

Run it from the checkout root, e.g.
``PYTHONPATH=$PWD python benchmarks/route_fingerprint.py dump /tmp/before.pkl``.
"""

from __future__ import annotations

import hashlib
import json
import math
import pickle
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import gaussian_filter

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.route import RouteCostModel, RoutePlanner
from athlete_opt.route import _cell_features as cell_features  # the one path before and after

ROOT = Path(__file__).resolve().parents[1]


def _plan_record(plan: ao.route.RoutePlan) -> dict[str, Any]:
    return {
        "status": plan.status.value,
        "cells": [tuple(map(int, c)) for c in plan.cells],
        "xy": np.asarray(plan.xy),
        "cost": plan.cost,
        "segment_costs": list(plan.segment_costs),
        "nodes_expanded": plan.nodes_expanded,
        "objective": plan.objective,
        "engine": plan.engine,
        "blocked": plan.blocked,
        "message": plan.message,
        "cost_grid": np.asarray(plan.cost_grid),
        "edge_costs": np.asarray(plan.edge_costs),
        "blocking_discs": tuple(plan.blocking_discs),
        "cell_size": plan.cell_size,
        "origin": tuple(plan.origin),
        "length": plan.length,
        "cost_of_cells": plan.cost_of(plan.cells) if plan.cells else None,
    }


def _planner_record(rp: RoutePlanner, objectives=("time", "distance", "energy")) -> dict:
    out: dict[str, Any] = {
        "repr": repr(rp),
        "shape": rp.shape,
        "cell_size": rp.cell_size,
        "factor": rp.factor,
        "origin": rp.origin,
        "footprint_radius": rp.footprint_radius,
        "edge_margin": rp.edge_margin,
        "thresholds": repr(rp.thresholds),
        "cell_class": np.asarray(rp.cell_class),
        "features": {k: np.asarray(v) for k, v in sorted(rp.features.items())},
        "swept_mask": np.asarray(rp.swept_mask),
        "observed_mask": np.asarray(rp.observed_mask),
    }
    for obj in objectives:
        out[f"cost_grid_{obj}"] = np.asarray(rp.cost_grid_for(obj))
        out[f"edge_costs_{obj}"] = np.asarray(rp.edge_costs(obj))
    return out


def _plans(rp: RoutePlanner, queries: list[tuple], **kw: Any) -> list[dict]:
    out = []
    for q in queries:
        start, goal, extra = q[0], q[1], (q[2] if len(q) > 2 else {})
        try:
            out.append(_plan_record(rp.plan(start, goal, **{**kw, **extra})))
        except ao.errors.AthleteOptError as e:  # the same error must come back
            out.append({"error": f"{type(e).__name__}: {e}"})
    return out


def _ridge(angle: float, gap: float, offset: float, size: float = 44.0) -> tuple:
    t = ao.Terrain.flat(size=(size, size), resolution=0.1)
    xx, yy = np.meshgrid(t.x, t.y)
    a = math.radians(angle)
    n = np.array([math.cos(a), math.sin(a)])
    d, s = xx * n[0] + yy * n[1], -xx * n[1] + yy * n[0]
    z = np.where((np.abs(d) < 0.6) & (np.abs(s - offset) > gap / 2), 0.9, 0.0)
    return t.with_elevation(z), n


def case_flat() -> dict:
    out = {}
    for res in (0.5, 0.1):
        t = ao.Terrain.flat(size=(40.0, 30.0), resolution=res)
        rp = RoutePlanner(t)
        out[f"flat_{res}"] = {
            "planner": _planner_record(rp),
            "plans": _plans(rp, [((-12.0, -8.0), (12.0, 9.0)), ((-12.0, 0.0), (12.0, 0.0))]),
        }
    return out


def case_ledges() -> dict:
    out = {}
    for h, ang, res in ((0.5, 0.0, 0.1), (0.5, 30.0, 0.1), (1.2, 0.0, 0.1), (0.3, 15.0, 0.25)):
        t = ao.Terrain.ledge(
            height=h, distance=3.0, angle=math.radians(ang), size=(30.0, 30.0), resolution=res
        )
        for cell in (None, 3.0):
            rp = RoutePlanner(t, cell_size=cell)
            out[f"ledge_{h}_{ang}_{res}_{cell}"] = {
                "planner": _planner_record(rp),
                "plans": _plans(rp, [((-8.0, 0.0), (9.0, 0.0)), ((-8.0, -6.0), (9.0, 7.0))]),
            }
    return out


def case_oblique() -> dict:
    out = {}
    cases = [
        (0, 6.1, 0.0),
        (15, 5.8, 1.7),
        (25, 6.3, -3.3),
        (45, 7.0, 1.7),
        (60, 5.5, 0.0),
        (80, 9.0, -3.3),
    ]
    for ang, gap, off in cases:
        t, n = _ridge(ang, gap, off)
        for cell in (None, 4.0):
            rp = RoutePlanner(t, cell_size=cell)
            s, g = tuple(-15.0 * n), tuple(15.0 * n)
            key = f"oblique_{ang}_{gap}_{off}_{cell}"
            out[key] = {
                "planner": _planner_record(rp),
                "plans": _plans(
                    rp,
                    [
                        (s, g),
                        (s, g, {"engine": "csgraph"}),
                        (s, g, {"keep_out": [(0.0, 0.0, 0.5), (3.0, 8.0, 1.5)]}),
                    ],
                ),
            }
    return out


def case_crater() -> dict:
    sys.path.insert(0, str(ROOT / "tests"))
    from test_route import crater_map

    t = crater_map()
    out = {}
    for model in (None, RouteCostModel(bowl_factor=1.0)):
        rp = RoutePlanner(t, cost_model=model)
        b = t.bounds
        s = (b[0] + 6.0, 0.5 * (b[2] + b[3]))
        g = (b[1] - 6.0, 0.5 * (b[2] + b[3]))
        out[f"crater_{model}"] = {"planner": _planner_record(rp), "plans": _plans(rp, [(s, g)])}
    c = ao.Terrain.crater(radius=4.0, depth=1.2, size=(30.0, 30.0), resolution=0.1)
    rp = RoutePlanner(c)
    out["crater_gen"] = {
        "planner": _planner_record(rp),
        "plans": _plans(rp, [((-10.0, 0.0), (10.0, 0.5)), ((-10.0, -9.0), (10.0, 9.0))]),
    }
    return out


def case_base_camp() -> dict:
    out = {}
    for seed in (1, 4, 7):
        scene = scenarios.base_camp(seed=seed)
        start, goal = (0.0, 0.0), (120.0, 0.0)
        rp = RoutePlanner(scene.satellite)
        rec: dict[str, Any] = {"sat": _planner_record(rp), "sat_plans": _plans(rp, [(start, goal)])}
        opt = rp.optimistic()
        rec["optimistic_same"] = opt is rp
        rec["optimistic"] = _planner_record(opt, ("time",))
        # camera-like windows along the traverse, the ridge's among them
        rx, gy = scene.info["ridge_x"], scene.info["ridge_gap_y"]
        ref = rp
        for k, c in enumerate([(8.0, 0.0), (rx - 8.0, 0.5 * gy), (rx, gy), (rx + 6.0, 0.0)]):
            ref = ref.refine(scene.terrain.crop(c, 10.0), keep=[c])
            rec[f"refined_{k}"] = _planner_record(ref, ("time", "distance"))
            rec[f"refined_{k}_plans"] = _plans(
                ref,
                [
                    (c, goal, {"leave_start": True}),
                    (c, goal, {"leave_start": True, "keep_out": [(rx, gy, 1.0)]}),
                ],
            )
        rec["refined_optimistic"] = _planner_record(ref.optimistic(), ("time",))
        out[f"base_camp_{seed}"] = rec
    return out


def case_camera_fixture() -> dict:
    sys.path.insert(0, str(ROOT / "tests" / "data"))
    from make_route_ridge_fixtures import load_compact

    maps, heres, req, seed = load_compact(ROOT / "tests" / "data" / "basecamp_seed7_route_maps.npz")
    scene = scenarios.base_camp(seed=seed)
    rp = RoutePlanner(scene.satellite)
    out: dict[str, Any] = {}
    for k, (t, h) in enumerate(zip(maps, heres, strict=True)):
        rp = rp.refine(t, keep=[tuple(h)])
        if k % 3 == 2 or k == len(maps) - 1:
            out[f"step_{k}"] = _planner_record(rp, ("time",))
    out["plan"] = _plans(
        rp,
        [
            (req["start"], req["goal"], {"leave_start": True}),
            (req["start"], req["goal"], {"leave_start": True, "engine": "csgraph"}),
        ],
    )
    return {"camera_fixture": out}


def case_satellite() -> dict:
    rng = np.random.default_rng(3)
    n = 150
    z = 25.0 * gaussian_filter(rng.normal(size=(n, n)), 20, mode="wrap") * 10.0
    rough = gaussian_filter(rng.normal(size=(n, n)), 6, mode="wrap")
    rough /= rough.std()
    noise = rng.normal(size=(n, n))
    z += np.where(rough > 1.0, 0.12, 0.0) * noise + np.where(rough > 2.0, 0.5, 0.0) * noise
    t = ao.Terrain.from_array(z, 5.0, name="satellite")
    out = {}
    for cell in (None, 10.0):
        rp = RoutePlanner(t, cell_size=cell)
        b = t.bounds
        s, g = (b[0] + 40.0, b[2] + 40.0), (b[1] - 40.0, b[3] - 60.0)
        w = [(0.5 * (b[0] + b[1]), b[3] - 80.0)]
        reward = np.where(np.arange(rp.shape[1])[None, :] % 7 == 0, 0.3, 0.0) * np.ones(rp.shape)
        qs = [
            (s, g),
            (s, g, {"engine": "python"}),
            (s, g, {"engine": "csgraph"}),
            (s, g, {"heuristic": "euclidean"}),
            (s, g, {"objective": "energy"}),
            (s, g, {"objective": "distance"}),
            (s, g, {"waypoints": w}),
            (s, g, {"reward": reward}),
            (s, g, {"max_expansions": 50}),
            (s, g, {"keep_out": [(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 60.0)]}),
            ((b[0] - 5.0, 0.0), g),
        ]
        rec = {"planner": _planner_record(rp), "plans": _plans(rp, qs)}
        rec["cost_grid_reward"] = np.asarray(rp.cost_grid_for("time", reward))
        rec["optimistic"] = _planner_record(rp.optimistic(), ("time",))
        out[f"satellite_{cell}"] = rec
    # the plane fits of the bench's reference on a fine map
    ft, _ = _ridge(25, 6.3, -3.3)
    out["cell_features_40"] = {k: np.asarray(v) for k, v in cell_features(ft, 40).items()}
    out["cell_features_2"] = {k: np.asarray(v) for k, v in cell_features(t, 2).items()}
    return out


CASES = [
    case_flat,
    case_ledges,
    case_oblique,
    case_crater,
    case_satellite,
    case_base_camp,
    case_camera_fixture,
]


def dump(path: str) -> dict:
    data: dict[str, Any] = {}
    times = {}
    for case in CASES:
        c0, w0 = time.process_time(), time.perf_counter()
        data.update(case())
        times[case.__name__] = (
            round(time.process_time() - c0, 2),
            round(time.perf_counter() - w0, 2),
        )
    with open(path, "wb") as f:
        pickle.dump(data, f)
    return {"cases": len(data), "cpu_wall_s": times, "digest": digest(data)}


def _canon(x: Any) -> Any:
    """A hashable, order-fixed view of a record (arrays as dtype, shape and bytes)."""
    if isinstance(x, dict):
        return tuple((k, _canon(v)) for k, v in sorted(x.items()))
    if isinstance(x, (list, tuple)):
        return tuple(_canon(v) for v in x)
    if isinstance(x, np.ndarray):
        return (str(x.dtype), x.shape, np.ascontiguousarray(x).tobytes())
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return repr(x)


def digest(data: dict) -> str:
    return hashlib.sha256(repr(_canon(data)).encode()).hexdigest()[:16]


def _diff(a: Any, b: Any, where: str, out: list[str]) -> None:
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}/{k}: only in {'B' if k not in a else 'A'}")
            else:
                _diff(a[k], b[k], f"{where}/{k}", out)
    elif isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            _diff(x, y, f"{where}[{i}]", out)
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        same = a.dtype == b.dtype and a.shape == b.shape
        if same:
            same = (
                np.array_equal(a, b, equal_nan=True)
                if a.dtype.kind == "f"
                else np.array_equal(a, b)
            )
            # bitwise, not only equal (-0.0 == 0.0)
            same = same and np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
        if not same:
            out.append(f"{where}: arrays differ")
    elif isinstance(a, float) and isinstance(b, float):
        if not (a == b or (math.isnan(a) and math.isnan(b))):
            out.append(f"{where}: {a!r} != {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} != {b!r}")


def compare(path_a: str, path_b: str) -> dict:
    with open(path_a, "rb") as f:
        a = pickle.load(f)
    with open(path_b, "rb") as f:
        b = pickle.load(f)
    diffs: list[str] = []
    _diff(a, b, "", diffs)
    return {
        "cases": [len(a), len(b)],
        "digest": [digest(a), digest(b)],
        "differences": len(diffs),
        "first": diffs[:20],
    }


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "dump":
        print(json.dumps(dump(sys.argv[2])))
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        r = compare(sys.argv[2], sys.argv[3])
        print(json.dumps(r))
        sys.exit(1 if r["differences"] else 0)
    else:
        sys.exit(__doc__)
