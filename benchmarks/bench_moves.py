"""Move planner figures: the ledge atlas, the demo ledge, boulder fields.

The **ledge atlas** is the move planner's generality test: ledges up 0.1-0.6 m and down
0.1-0.5 m, edges 2.8-6.5 m ahead of the start (perpendicular distance from the start to the
edge line), edge angles 0-45 deg to the travel direction (+x), the goal 3.5 m past the edge.
The chassis plan is the straight line from the start to the goal in 0.5 m poses (what a
chassis planner gives on a ledge uniform along the edge), so the figures are the move
planner's own. A case succeeds when the plan is OK, every foot ends on the far level, and
every stance of the plan passes checks made here, independently of the planner: the support
margin from scipy's convex hull, every contact foot on ``terrain.height_at``, and the
contact-force QP within the torque limits.

``python benchmarks/bench_moves.py``                    demo ledge + boulders + atlas sample
``python benchmarks/bench_moves.py --atlas full``       the whole atlas (slow: minutes per case
                                                        on a busy machine)
``python benchmarks/bench_moves.py --execute 4``        also execute up to 4 OK atlas plans
                                                        open loop in the simulator
Prints one JSON object. Ratios are against the demo ledge (0.5 m, 3 m, 0 deg) planned in the
same run.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt import scenarios

#: the atlas' parameters (a ledge's signed height [m], edge distance [m], angle [deg])
UPS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
DOWNS = (0.1, 0.2, 0.3, 0.4, 0.5)
DISTANCES = (2.8, 3.4, 4.1, 4.9, 5.7, 6.5)
ANGLES = (0.0, 15.0, 30.0, 45.0)
#: the goal's distance past the edge [m]
PAST = 3.5
#: budget of an atlas plan (deterministic: moves and expansions, no clock)
BUDGET = {"max_moves": 40, "max_nodes": 150}


def atlas(kind: str = "sample") -> list[tuple[float, float, float]]:
    """The atlas cases ``(signed height [m], distance [m], angle [deg])``.

    ``"full"``: every height with every angle, the distance cycling through ``DISTANCES``
    (44 cases); ``"between"``: 18 cases whose heights and distances lie between
    the atlas' points, at 7.5-45 deg (what the planner was not tuned on); ``"half"``: every
    other one of the full atlas (22: every height, two angles each); ``"sample"``: 6 spread
    over the ranges.
    """
    heights = [*UPS, *(-d for d in DOWNS)]
    cases = []
    k = 0
    for h in heights:
        for a in ANGLES:
            cases.append((h, DISTANCES[k % len(DISTANCES)], a))
            k += 1
    if kind == "full":
        return cases
    if kind == "between":  # heights, distances and angles between the atlas' points
        hs = (0.15, 0.25, 0.35, 0.45, 0.55, -0.15, -0.25, -0.35, -0.45)
        ds = (3.1, 3.75, 4.5, 5.3, 6.1)
        angs = (15.0, 45.0, 22.5, 37.5, 7.5)
        return [(h, ds[i % len(ds)], angs[(i * 2) % len(angs)]) for i, h in enumerate(hs)] + [
            (h, ds[(i + 2) % len(ds)], angs[(i * 2 + 1) % len(angs)]) for i, h in enumerate(hs)
        ]
    if kind == "half":  # heights alternately at 0 and 30 deg, and at 15 and 45 deg
        n = len(ANGLES)
        return [c for i, c in enumerate(cases) if (i % n + i // n) % 2 == 0]
    return [(0.3, 3.4, 0.0), (0.5, 4.9, 30.0), (0.6, 2.8, 45.0), (-0.3, 4.1, 15.0),
            (-0.5, 6.5, 45.0), (0.1, 5.7, 15.0)]  # fmt: skip


def case_problem(robot, height: float, distance: float, angle_deg: float):
    """Terrain, start stance and straight chassis poses of one atlas case."""
    a = math.radians(angle_deg)
    terrain = ao.Terrain.ledge(
        height=height, distance=distance, angle=a, size=(30.0, 24.0), center=(6.0, 0.0)
    )
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    x_goal = (distance + PAST) / math.cos(a)
    n = int(math.ceil(x_goal / 0.5))
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, n + 1)]
    return terrain, stance, poses


def hull_margin(stance) -> float:
    """Support margin [m] from scipy's convex hull of the contact feet (CoM inside: > 0)."""
    pts = stance.feet[stance.contacts, :2]
    if len(pts) < 3:
        return -math.inf
    hull = ConvexHull(pts)
    d = -(hull.equations[:, :2] @ stance.com[:2] + hull.equations[:, 2])
    return float(d.min())


def check_plan(robot, terrain, plan, height, distance, angle_deg, margin) -> str:
    """'' if the plan passes the independent checks, else the first failure."""
    if plan.status is not ao.Status.OK:
        return f"status {plan.status.value}"
    n = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    final = plan.final_stance
    if not final.contacts.all():
        return "a foot lifted at the end"
    if np.any(final.feet[:, :2] @ n <= distance + 0.05) or np.any(
        np.abs(final.feet[:, 2] - height) > 0.01
    ):
        return "a foot not on the far level"
    for k, st in enumerate(plan.stances):
        m = hull_margin(st)
        if m < margin - 1e-6:
            return f"stance {k}: hull margin {m:.3f} m"
        z = terrain.height_at(st.feet[st.contacts, :2])
        if np.any(np.abs(st.feet[st.contacts, 2] - z) > 0.01):
            return f"stance {k}: a contact foot off the surface"
        fr = ao.stability.contact_forces(robot, st)
        if fr.status is not ao.Status.OK:
            return f"stance {k}: contact forces {fr.status.value}"
    return ""


def plan_case(robot, height, distance, angle_deg, **kw) -> tuple[dict, object, object]:
    """Plan one atlas case; its row, the terrain and the plan."""
    terrain, stance, poses = case_problem(robot, height, distance, angle_deg)
    mp = ao.MovePlanner(robot, terrain)
    c0 = time.process_time()
    plan = mp.plan(stance, poses, **{**BUDGET, **kw})
    cpu = time.process_time() - c0
    length = float(np.linalg.norm(poses[-1].xy - poses[0].xy))
    why = check_plan(robot, terrain, plan, height, distance, angle_deg, mp.margin)
    row = {
        "case": [height, distance, angle_deg],
        "status": plan.status.value,
        "ok": not why,
        "why": why,
        "commands": len(plan.commands),
        "by_kind": plan.counts(),
        "nodes": plan.nodes_expanded,
        "plan_s": round(plan.solve_time, 3),
        "plan_cpu_s": round(cpu, 3),
        "commands_per_m": round(len(plan.commands) / length, 3),
        "rolled_fraction": round(plan.rolled_distance / length, 3),
        "evaluations": plan.evaluations,
    }
    return row, terrain, plan


def execute_plan(robot, terrain, plan) -> dict:
    """Execute a plan open loop in the simulator, command by command (as the CLI does)."""
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(plan.start)
    t0 = time.perf_counter()
    done = 0
    status = "ok"
    for c in plan.commands:
        res = sim.execute(c)
        if not res.status.success:
            status = res.status.value
            break
        done += 1
    return {
        "completed": done == len(plan.commands),
        "commands_done": done,
        "commands": len(plan.commands),
        "status": status,
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def _summary(rows: list[dict]) -> dict:
    t = np.array([r["plan_s"] for r in rows])
    cpu = np.array([r["plan_cpu_s"] for r in rows])
    nodes = np.array([r["nodes"] for r in rows])
    ok = [r for r in rows if r["ok"]]
    return {
        "cases": len(rows),
        "success_rate": round(len(ok) / max(1, len(rows)), 3),
        "median_plan_s": round(float(np.median(t)), 3) if len(t) else None,
        "p95_plan_s": round(float(np.percentile(t, 95)), 3) if len(t) else None,
        "median_plan_cpu_s": round(float(np.median(cpu)), 3) if len(cpu) else None,
        "p95_plan_cpu_s": round(float(np.percentile(cpu, 95)), 3) if len(cpu) else None,
        "median_nodes": float(np.median(nodes)) if rows else None,
        "p95_nodes": float(np.percentile(nodes, 95)) if rows else None,
        "commands_per_m": round(float(np.mean([r["commands_per_m"] for r in ok])), 3)
        if ok
        else None,
        "rolled_fraction": round(float(np.mean([r["rolled_fraction"] for r in ok])), 3)
        if ok
        else None,
        "failures": [[r["case"], r["why"]] for r in rows if not r["ok"]],
    }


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
    c0 = time.process_time()
    plan = mp.plan(st, poses, **kw)
    cpu = time.process_time() - c0
    return {
        "status": plan.status.value,
        "commands": len(plan.commands),
        "by_kind": plan.counts(),
        "rolled_m": round(plan.rolled_distance, 3),
        "stepped_m": round(plan.stepped_distance, 3),
        "min_margin_m": round(plan.min_margin(), 3),
        "nodes": plan.nodes_expanded,
        "move_plan_s": round(plan.solve_time, 4),
        "move_plan_cpu_s": round(cpu, 4),
        "chassis_plan_s": round(t_chassis, 4),
    }


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--atlas", choices=("none", "sample", "half", "full", "between"), default="sample"
    )
    ap.add_argument("--execute", type=int, default=0, help="OK atlas plans to simulate")
    ap.add_argument("--no-boulders", action="store_true")
    ap.add_argument("--cases", type=str, default="", help="'h,d,a;h,d,a' instead of the atlas")
    args = ap.parse_args(argv)
    robot = ao.AthleteModel.load()
    out: dict[str, object] = {}
    sc = scenarios.ledge(height=0.5)
    ref = _row(robot, sc.terrain, sc.start, ao.Pose2(*sc.goal_xy, 0.0), chassis=False, **BUDGET)
    out["ledge_0.5m_reference"] = ref
    if not args.no_boulders:
        for seed in (0, 1):
            sc = scenarios.boulder_field(seed=seed, density=0.05, length=10.0)
            out[f"boulders_seed{seed}"] = _row(
                robot, sc.terrain, sc.start, ao.Pose2(*sc.goal_xy, 0.0), max_nodes=60
            )
    if args.atlas != "none":
        rows, executed = [], []
        cases = atlas(args.atlas)
        if args.cases:
            cases = [tuple(float(v) for v in c.split(",")) for c in args.cases.split(";")]
        for h, d, a in cases:
            row, terrain, plan = plan_case(robot, h, d, a)
            if row["ok"] and len(executed) < args.execute:
                row["execution"] = execute_plan(robot, terrain, plan)
                executed.append(row["execution"])
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)  # progress, one line a case
        summ = _summary(rows)
        summ["median_plan_time_ratio_to_reference"] = round(
            summ["median_plan_s"] / max(ref["move_plan_s"], 1e-9), 3
        )
        summ["median_plan_cpu_ratio_to_reference"] = round(
            summ["median_plan_cpu_s"] / max(ref["move_plan_cpu_s"], 1e-9), 3
        )
        summ["p95_plan_cpu_ratio_to_reference"] = round(
            summ["p95_plan_cpu_s"] / max(ref["move_plan_cpu_s"], 1e-9), 3
        )
        if executed:
            summ["executed"] = len(executed)
            summ["execution_success_rate"] = round(
                sum(e["completed"] for e in executed) / len(executed), 3
            )
        out["atlas"] = summ
        out["atlas_cases"] = rows
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
