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
"""

from __future__ import annotations

import json
import math
import sys

import numpy as np

import athlete_opt as ao
from athlete_opt.chassis import ChassisPlanner, HorizonGoal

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


def main() -> dict:
    robot = ao.AthleteModel.load()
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
    }


if __name__ == "__main__":
    print(json.dumps(main()))
