"""Chassis planner: 10 m horizon on boulder fields at 0.1 m, and the Figure 7 ridge.

Each boulder field is 26 x 26 m at 0.1 m resolution (261 x 261 cells), random half-ellipsoid
rocks 0.3-0.9 m across and half as high, 0.1, 0.2 and 0.35 rocks per square metre, four seeds
each; only the start footprint is kept clear. The goal is
the horizon arc 10 m ahead within +-20 deg (any final yaw). "cold" is the first plan on a new
terrain (it builds the terrain maps), "warm" a replan on the same terrain, "replan" a plan from
the middle of the first plan (the executive's cycle). The straight baseline is the
fixed-orientation line to the arc's middle, evaluated with the planner's own cost and events.
"straight_across_ledges": ledges (up and down, at angles to the grid) crossed head-on, uniform
across the travel direction: the plan's largest lateral deviation from the start-goal line.
"straight_atlas": the atlas of terrains uniform across the travel direction
(:func:`athlete_opt.chassis.uniform.uniform_atlas`: ledges up and down 0.05-0.7 m, ramps 5-15
deg, 0.6 m trenches, two steps 1 m apart; edges at 0, 30, 60, 90 deg to the grid, trenches and
ramps also at 15 and 45 deg, goal straight across, 0.05 and 0.1 m), the fraction of plans with
every pose within 0.05 m of the start-goal line (goal: 1.0) and the cases that are not. By
default the edge 3.3 m ahead at a fixed yaw at both resolutions plus 2.0 m ahead, any final
yaw, at 0.1 m, ledges +-0.05, 0.15, 0.2, 0.3, 0.7 m and ramps 5, 15 deg (216 plans);
``--full-atlas``: every ledge and ramp, distance (2.0, 3.3 m) and yaw mode at both
resolutions (880 plans); ``--atlas-only``: the default atlas alone; ``--no-atlas``: no atlas.
The atlas also reports its A* expansions and CPU time.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt.chassis import ChassisPlanner, HorizonGoal
from athlete_opt.chassis.uniform import LEDGES, lateral_deviation, uniform_atlas

DEG = math.pi / 180.0


def field(seed: int, density: float) -> ao.Terrain:
    clear = [(0.0, 0.0, 1.3)] + [
        (2.5 * math.cos(a * math.pi / 3), 2.5 * math.sin(a * math.pi / 3), 0.6) for a in range(6)
    ]
    return ao.Terrain.boulders(
        density=density, sizes=(0.3, 0.9), seed=seed, size=(26, 26), resolution=0.1, clear=clear
    )


def ridge() -> ao.Terrain:
    xs = np.arange(-8.0, 8.0 + 1e-9, 0.1)
    ys = np.arange(-4.0, 4.0 + 1e-9, 0.1)
    xx, yy = np.meshgrid(xs, ys)
    across = np.clip((1.85 - np.abs(yy)) / 0.25, 0.0, 1.0)
    z = 0.4 * np.sqrt(np.maximum(1.0 - (xx / 0.5) ** 2, 0.0)) * across
    z[np.abs(yy) >= 3.0 - 1e-9] = 3.0
    return ao.Terrain.from_array(z, 0.1, (xs[0], ys[0]))


def straight_atlas(robot: ao.AthleteModel, full: bool = False) -> dict:
    """Plan every atlas case; the fraction straight (within 0.05 m of the line)."""
    if full:
        cases = uniform_atlas()
    else:
        ledges = tuple(h for h in LEDGES if abs(h) in (0.05, 0.15, 0.2, 0.3, 0.7))
        less = {"ledges": ledges, "ramps_deg": (5.0, 15.0)}
        cases = uniform_atlas(distances=(3.3,), yaws=((0.0, False),), **less)
        cases += uniform_atlas(resolutions=(0.1,), distances=(2.0,), yaws=((0.0, True),), **less)
    t0, c0 = time.perf_counter(), time.process_time()
    expansions = 0
    bad = []
    by_res: dict[float, list[int]] = {}
    cp = None
    for case in cases:
        cp = ChassisPlanner(robot, case.terrain) if cp is None else cp.with_terrain(case.terrain)
        p = cp.plan(case.start, case.goal, yaw_tolerance=math.pi if case.yaw_free else None)
        dev = lateral_deviation(p.poses, case.start, case.goal)
        expansions += p.expansions
        ok = p.status is ao.Status.OK and dev <= 0.05
        tally = by_res.setdefault(case.resolution, [0, 0])
        tally[0] += ok
        tally[1] += 1
        if not ok:
            bad.append({"case": case.name, "status": p.status.value, "lateral_m": round(dev, 3)})
            print(f"[chassis atlas] not straight: {bad[-1]}", file=sys.stderr)
    n_ok = sum(v[0] for v in by_res.values())
    return {
        "cases": len(cases),
        "straight": n_ok,
        "fraction_straight": round(n_ok / max(len(cases), 1), 4),
        "fraction_by_resolution": {f"{r:g}": round(v[0] / v[1], 4) for r, v in by_res.items()},
        "not_straight": bad,
        "expansions": expansions,
        "wall_s": round(time.perf_counter() - t0, 1),
        "cpu_s": round(time.process_time() - c0, 1),
    }


def main(atlas: str = "default") -> dict:
    """Every figure; ``atlas``: ``"default"``, ``"full"``, ``"only"`` (the default atlas alone)
    or ``"none"``."""
    robot = ao.AthleteModel.load()
    uniform = straight_atlas(robot, atlas == "full") if atlas != "none" else None
    if atlas == "only":
        return {"straight_atlas": uniform}
    goal = HorizonGoal(center_xy=(0.0, 0.0), radius=10.0, heading=0.0, half_angle=20 * DEG)
    start = ao.Pose2(0.0, 0.0, 0.0)
    cp = None
    runs = []
    for density in (0.1, 0.2, 0.35):
        for seed in range(4):
            t = field(seed, density)
            cp = ChassisPlanner(robot, t) if cp is None else cp.with_terrain(t)
            cold = cp.plan(start, goal)
            warm = cp.plan(start, goal)
            mid = cold.poses[len(cold.poses) // 2] if cold.success else start
            replan = cp.plan(mid, goal)
            straight = [ao.Pose2(0.25 * k, 0.0, 0.0) for k in range(40)]
            base = cp.evaluate(straight)
            runs.append(
                {
                    "density": density,
                    "seed": seed,
                    "status": cold.status.value,
                    "cold_s": round(cold.solve_time, 3),
                    "warm_s": round(warm.solve_time, 3),
                    "replan_s": round(replan.solve_time, 3),
                    "expansions": cold.expansions,
                    "tiles": cold.tiles,
                    "events": cold.n_events,
                    "legs_with_events": list(cold.legs_with_events),
                    "baseline_events": base.n_events,
                    "baseline_feasible": base.status is ao.Status.OK,
                    "cost": round(cold.cost, 2),
                    "baseline_cost": round(base.cost, 2) if math.isfinite(base.cost) else None,
                }
            )
            print(f"[chassis] {runs[-1]}", file=sys.stderr)
    cr = ChassisPlanner(robot, ridge())
    s30 = ao.Pose2(-5.0, 0.0, 30 * DEG)
    free = cr.plan(s30, ao.Pose2(5.0, 0.0, 0.0), yaw_tolerance=math.pi)
    fixed = cr.plan(s30, ao.Pose2(5.0, 0.0, 0.0), yaw_tolerance=math.pi, allow_rotation=False)
    straight = []
    for height, deg in ((0.5, 0.0), (0.5, 30.0), (-0.6, -50.0)):
        a = math.radians(deg)
        t = ao.Terrain.ledge(height=height, distance=3.0, angle=a, size=(22, 22), resolution=0.1)
        cl = ChassisPlanner(robot, t)
        p = cl.plan(
            ao.Pose2(0.0, 0.0, a),
            ao.Pose2(6.1 * math.cos(a), 6.1 * math.sin(a), 0.0),
            yaw_tolerance=math.pi,
        )
        n = np.array([-math.sin(a), math.cos(a)])
        straight.append(
            {
                "ledge_m": height,
                "angle_deg": deg,
                "status": p.status.value,
                "lateral_max_m": round(max(abs(float(q.xy @ n)) for q in p.poses), 3),
                "events": p.n_events,
                "s": round(p.solve_time, 2),
            }
        )
    cold = [r["cold_s"] for r in runs]
    warm = [r["warm_s"] for r in runs]
    return {
        "horizon_m": 10.0,
        "terrain_resolution_m": 0.1,
        "terrain_cells": [261, 261],
        "runs": runs,
        "cold_s_mean": round(float(np.mean(cold)), 3),
        "cold_s_max": round(float(np.max(cold)), 3),
        "warm_s_mean": round(float(np.mean(warm)), 3),
        "warm_s_max": round(float(np.max(warm)), 3),
        "replan_s_max": round(max(r["replan_s"] for r in runs), 3),
        "expansions_mean": round(float(np.mean([r["expansions"] for r in runs])), 1),
        "events_total": sum(r["events"] for r in runs),
        "baseline_events_total": sum(r["baseline_events"] for r in runs),
        "all_ok": all(r["status"] == "ok" for r in runs),
        "under_1s": bool(np.max(cold) < 1.0),
        "figure7_free_yaw_legs": list(free.legs_with_events),
        "figure7_fixed_yaw30_legs": list(fixed.legs_with_events),
        "figure7_free_s": round(free.solve_time, 3),
        "figure7_expansions": free.expansions,
        "straight_across_ledges": straight,
        "straight_lateral_max_m": max(r["lateral_max_m"] for r in straight),
        "straight_atlas": uniform,
    }


if __name__ == "__main__":
    flags = {"--full-atlas": "full", "--atlas-only": "only", "--no-atlas": "none"}
    print(json.dumps(main(next((v for k, v in flags.items() if k in sys.argv), "default"))))
