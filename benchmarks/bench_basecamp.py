"""Base camp at scale: the closed loop on ``scenarios.base_camp`` seeds, success rate.

Each seed is a 120 m traverse (satellite route, camera refinement, chassis, moves, the
Pinocchio simulator) and takes minutes of wall time: run it alone, niced. The default is seeds
0-9 (the issue's goal is 10/10); ``python benchmarks/bench_basecamp.py 1 4`` runs some, and
``--route-only`` only the route planner on each seed's true terrain (seconds per seed: does the
route cross the ridge through its gap?).
Steps are not refined by the C-space planner (``plan_trajectories=False``: the move plans are
what decides reaching the camp; the refinement only smooths the executed joint paths).

Per seed: whether the robot reached the camp, the executive's message, commands executed,
simulated and wall time, where the ridge's gap is and where the last route crossed the ridge.
The reference measured in the same run is the wall time of seed 0's (or the first seed's)
run: ``wall_ratio`` compares each seed with it.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.executive import AutoApprove, Executive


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


def run_seed(robot: ao.AthleteModel, seed: int) -> dict:
    scene = scenarios.base_camp(seed=seed)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    ex = Executive(robot, sim, operator=AutoApprove(), plan_trajectories=False)
    t0 = time.perf_counter()
    result = ex.run(scene.goal_xy, satellite=scene.satellite)
    wall = time.perf_counter() - t0
    summary = result.summary()
    routes = [t for t in ex.db.tokens(timeline="route") if "xy" in (t.params or {})]
    last = routes[-1].params["xy"] if routes else None
    cross = ridge_crossing(last, scene.info["ridge_x"]) if last is not None else None
    return {
        "seed": seed,
        "success": bool(summary["success"]),
        "message": str(summary.get("message", ""))[:300],
        "replan_causes": summary.get("replan_causes"),
        "n_commands": summary.get("n_commands"),
        "simulated_time_s": summary.get("simulated_time_s"),
        "wall_s": round(wall, 1),
        "ridge_gap_y": round(scene.info["ridge_gap_y"], 2),
        "last_route_crosses_ridge_at_y": None if cross is None else round(cross, 2),
    }


def main(seeds: list[int], closed_loop: bool = True) -> dict:
    routes = [route_on_truth(seed) for seed in seeds]
    for r in routes:
        print(f"[basecamp route] {r}", file=sys.stderr, flush=True)
    through = sum(r["through_gap"] for r in routes)
    if not closed_loop:
        return {"seeds": seeds, "route_through_gap": f"{through}/{len(seeds)}", "routes": routes}
    robot = ao.AthleteModel.load()
    runs = []
    for seed in seeds:
        runs.append(run_seed(robot, seed))
        print(f"[basecamp] {runs[-1]}", file=sys.stderr, flush=True)
    ref = runs[0]["wall_s"] if runs else 0.0
    for r in runs:
        r["wall_ratio"] = round(r["wall_s"] / ref, 2) if ref else None
    ok = sum(r["success"] for r in runs)
    return {
        "seeds": seeds,
        "reached": ok,
        "success_rate": round(ok / len(runs), 3) if runs else None,
        "failed_seeds": [r["seed"] for r in runs if not r["success"]],
        "reference": f"wall time of seed {seeds[0]}" if seeds else None,
        "route_through_gap": f"{through}/{len(seeds)}",
        "routes": routes,
        "runs": runs,
    }


if __name__ == "__main__":
    args = sys.argv[1:]
    route_only = "--route-only" in args
    chosen = [int(a) for a in args if a != "--route-only"] or list(range(10))
    print(json.dumps(main(chosen, closed_loop=not route_only)))
