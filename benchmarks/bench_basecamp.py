"""Base camp at scale: the closed loop on ``scenarios.base_camp`` seeds, success rate.

Each seed is a 120 m traverse (satellite route, camera refinement, chassis, moves, the
Pinocchio simulator) and takes minutes of wall time. The closed loops run as one campaign
(:func:`athlete_opt.campaign.run_campaign`, Ray, two runs at a time by default); the default
is seeds 0-9 (the issue's goal is 10/10); ``python benchmarks/bench_basecamp.py 1 4`` runs
some, ``--cpus N`` sets the parallel runs, ``--out DIR`` keeps the campaign's rows (a rerun
with the same folder skips the seeds already run), and ``--route-only`` runs only the route
planner on each seed's true terrain (seconds per seed: does the route cross the ridge through
its gap?). Steps are not refined by the C-space planner (``plan_trajectories=False``: the move
plans decide reaching the camp; the refinement only smooths the executed joint paths).

Per seed: whether the robot reached the camp, the executive's message, commands executed,
simulated and wall time, the distance left to the camp. The reference measured in the same
run is the route planner's time on seed 0's true terrain (``route_s`` of the first seed):
``wall_ratio`` is each closed loop's wall time over it.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt import scenarios


def ridge_crossing(xy: np.ndarray, ridge_x: float) -> float | None:
    """y [m] where a route polyline crosses x = ``ridge_x`` (None if it does not)."""
    xy = np.asarray(xy, dtype=float)
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        if (a[0] - ridge_x) * (b[0] - ridge_x) <= 0 and a[0] != b[0]:
            return float(a[1] + (ridge_x - a[0]) / (b[0] - a[0]) * (b[1] - a[1]))
    return None


def route_on_truth(seed: int) -> dict:
    """The route planner on the true terrain (0.1 m, 4 m cells: as the camera-refined map
    would be): does the route cross the ridge through its gap? Seconds per seed."""
    from athlete_opt.route import RoutePlanner

    scene = scenarios.base_camp(seed=seed)
    t0 = time.perf_counter()
    plan = RoutePlanner(scene.terrain, cell_size=4.0).plan(scene.start.xy, scene.goal_xy)
    y = ridge_crossing(plan.xy, scene.info["ridge_x"]) if plan.success else None
    gap = scene.info["ridge_gap_y"]
    return {
        "seed": seed,
        "status": plan.status.value,
        "ridge_gap_y": round(gap, 2),
        "crosses_at_y": None if y is None else round(y, 2),
        "through_gap": y is not None and abs(y - gap) < 3.5,
        "s": round(time.perf_counter() - t0, 2),
    }


def closed_loop(
    seeds: list[int], cpus: int, out: str | None, distance: float = 120.0
) -> list[dict]:
    """The closed loop of every seed, as one campaign; one row per seed (the spec's order)."""
    spec = {
        "name": "bench_basecamp",
        "scenarios": [
            {
                "name": "base_camp",
                "params": {"distance": distance},
                "label": f"base camp {distance:g} m",
            }
        ],
        "seeds": seeds,
        "executive": {"plan_trajectories": False},
    }
    res = ao.campaign.run_campaign(spec, out=out, num_cpus=cpus, figure=False)
    rows = []
    for row in res.rows:
        rows.append(
            {
                "seed": row["seed"],
                "success": bool(row["success"]),
                "status": row["status"],
                "message": str(row.get("message") or row.get("error") or "")[:300],
                "n_commands": row["n_commands"],
                "simulated_time_s": row["simulated_time_s"],
                "wall_s": row["wall_time_s"],
                "distance_to_goal_m": row["distance_to_goal_m"],
                "replans": row["replans"],
            }
        )
    return rows


def main(
    seeds: list[int],
    closed_loop_runs: bool = True,
    cpus: int = 2,
    out: str | None = None,
    distance: float = 120.0,
) -> dict:
    """The routes on the true terrains, then (unless route-only) the closed loops."""
    routes = [route_on_truth(seed) for seed in seeds]
    for r in routes:
        print(f"[basecamp route] {r}", file=sys.stderr, flush=True)
    through = sum(r["through_gap"] for r in routes)
    if not closed_loop_runs:
        return {"seeds": seeds, "route_through_gap": f"{through}/{len(seeds)}", "routes": routes}
    runs = closed_loop(seeds, cpus, out, distance)
    ref = routes[0]["s"] if routes else 0.0
    for r in runs:
        r["wall_ratio"] = round(r["wall_s"] / ref, 1) if ref and r["wall_s"] else None
    ok = sum(r["success"] for r in runs)
    return {
        "seeds": seeds,
        "reached": ok,
        "success_rate": round(ok / len(runs), 3) if runs else None,
        "failed_seeds": [r["seed"] for r in runs if not r["success"]],
        "reference": f"route planner on seed {seeds[0]}'s true terrain: {ref} s" if seeds else None,
        "route_through_gap": f"{through}/{len(seeds)}",
        "routes": routes,
        "runs": runs,
    }


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seeds", nargs="*", type=int, help="seeds (default 0-9)")
    ap.add_argument("--route-only", action="store_true", help="only the route on the truth")
    ap.add_argument("--cpus", type=int, default=2, help="closed loops run in parallel")
    ap.add_argument("--out", default=None, help="campaign folder (rows kept, reruns resume)")
    ap.add_argument("--distance", type=float, default=120.0, help="closed-loop traverse [m]")
    args = ap.parse_args()
    chosen = args.seeds or list(range(10))
    print(json.dumps(main(chosen, not args.route_only, args.cpus, args.out, args.distance)))
