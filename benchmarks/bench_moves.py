"""Move planner figures: ledge climbs and boulder fields (commands, rolled/stepped, time)."""

from __future__ import annotations

import json
import math
import time

import numpy as np

import athlete_opt as ao
from athlete_opt import scenarios


def _row(robot, terrain, start, goal, chassis=True, **kw):
    st = robot.nominal_stance(start, terrain)
    t0 = time.perf_counter()
    if chassis:
        cplan = ao.ChassisPlanner(robot, terrain).plan(start, goal, yaw_tolerance=math.pi)
        poses = cplan.poses
    else:
        n = max(2, int(round(start.distance(goal) / 0.5)) + 1)
        poses = [
            ao.Pose2(float(x), float(y), start.yaw)
            for x, y in zip(
                np.linspace(start.x, goal.x, n), np.linspace(start.y, goal.y, n), strict=True
            )
        ]
    t_chassis = time.perf_counter() - t0
    mp = ao.MovePlanner(robot, terrain)
    plan = mp.plan(st, poses, **kw)
    return {
        "status": plan.status.value,
        "commands": len(plan.commands),
        "by_kind": plan.counts(),
        "rolled_m": round(plan.rolled_distance, 3),
        "stepped_m": round(plan.stepped_distance, 3),
        "min_margin_m": round(plan.min_margin(), 3),
        "nodes": plan.nodes_expanded,
        "move_plan_s": round(plan.solve_time, 4),
        "chassis_plan_s": round(t_chassis, 4),
    }


#: the ledge climb needs ~10-14 commands: a deeper budget than the executive's 10 per cycle
LEDGE = {"max_moves": 16, "max_nodes": 150, "timeout": 60.0}


def main() -> dict:
    robot = ao.AthleteModel.load()
    out: dict[str, object] = {}
    for h in (0.3, 0.5, 0.7):
        sc = scenarios.ledge(height=h)
        out[f"ledge_{h:.1f}m"] = _row(
            robot, sc.terrain, sc.start, ao.Pose2(*sc.goal_xy, 0.0), chassis=False, **LEDGE
        )
    sc = scenarios.ledge(height=0.5, angle=math.radians(30))
    out["ledge_0.5m_30deg"] = _row(
        robot, sc.terrain, sc.start, ao.Pose2(*sc.goal_xy, sc.start.yaw), chassis=False, **LEDGE
    )
    for seed in (0, 1, 2):
        sc = scenarios.boulder_field(seed=seed, density=0.05, length=10.0)
        out[f"boulders_seed{seed}"] = _row(
            robot, sc.terrain, sc.start, ao.Pose2(*sc.goal_xy, 0.0), max_nodes=60, timeout=30
        )
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
