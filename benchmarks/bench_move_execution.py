"""Move plans that execute: OK ledge-atlas plans run open loop in the simulator.

Each atlas case (``bench_moves.atlas``: ledges up 0.1-0.6 m and down 0.1-0.5 m, edges
2.8-6.5 m ahead, angles 0-45 deg) is planned with the atlas budget; an OK plan is then executed
open loop, command by command, in ``ao.sim.Simulator`` (seed 0), as ``athlete-opt simulate``
does: the first command that does not end ``OK`` stops the run. Per case the JSON row gives
the plan's status, the commands executed, whether the plan completed, the first aborted command
(index, text, status, message), the largest torque ratio ``|tau| / limit`` of each leg's six
joints over the run (from the simulator's telemetry and its per-tick maximum), the largest
wheel slip, the planner's own predicted torque utilisation of the worst stance and its longest
shift as the robot's controller times it (``moves.shift_path.shift_duration``), and the largest
distance between a command's planned end stance (``MovePlan.stances[i]``) and the simulator's
feet after it (item 4: consistent stances), over all feet and over the planned contact feet
(a lifted foot's height is the controller's own).

``python benchmarks/bench_move_execution.py``                 the atlas "half" (22 cases)
``python benchmarks/bench_move_execution.py --atlas full``    all 44 (slow: ~1-3 min a case)
``python benchmarks/bench_move_execution.py --cases '0.3,3.4,0;-0.3,4.1,15'``

Prints one JSON object; the reference is the demo ledge's plan (0.5 m, 3 m, 0 deg) executed in
the same run, and each case's simulation wall time is given as a ratio to it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_moves  # noqa: E402  (the atlas and its independent plan checks)

import athlete_opt as ao  # noqa: E402
from athlete_opt import scenarios  # noqa: E402
from athlete_opt.errors import InvalidInput  # noqa: E402
from athlete_opt.moves.shift_path import check_shift_path  # noqa: E402


def execute(robot, terrain, plan) -> dict:
    """Execute ``plan`` open loop; the row of what the simulator saw."""
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(plan.start)
    legs = sim.servos.leg_slices
    per_leg = np.zeros(6)
    slip = np.zeros(6)
    feet_err = contact_err = 0.0
    first_bad = None
    done = 0
    wall0, cpu0 = time.perf_counter(), time.process_time()
    sim_time = 0.0
    for k, (cmd, planned) in enumerate(zip(plan.commands, plan.stances, strict=True)):
        try:
            res = sim.execute(cmd)
        except InvalidInput as exc:  # the robot refuses the command before anything moves
            first_bad = {"index": k, "command": cmd.describe(), "status": "refused"}
            first_bad["message"] = str(exc)
            break
        sim_time += res.duration
        ratio = sim.last_torque_ratio
        per_leg = np.maximum(per_leg, ratio[legs].max(axis=1))
        slip = np.maximum(slip, res.slip)
        if not res.status.success:
            first_bad = {
                "index": k,
                "command": cmd.describe(),
                "status": res.status.value,
                "message": res.message,
            }
            break
        done += 1
        err = np.linalg.norm(res.state.feet - planned.feet, axis=1)
        feet_err = max(feet_err, float(err.max()))
        contact_err = max(contact_err, float(err[planned.contacts].max()))
    return {
        "completed": first_bad is None,
        "commands_done": done,
        "commands": len(plan.commands),
        "first_aborted": first_bad,
        "max_torque_ratio_per_leg": [round(float(v), 3) for v in per_leg],
        "max_slip_m": round(float(slip.max()), 4),
        "max_feet_error_m": round(feet_err, 4),
        "max_contact_feet_error_m": round(contact_err, 4),
        "sim_s": round(sim_time, 1),
        "wall_s": round(time.perf_counter() - wall0, 1),
        "cpu_s": round(time.process_time() - cpu0, 1),
    }


def planned_utilisation(robot, plan) -> float:
    """Largest min-max torque utilisation of the plan's stances (the planner's static model)."""
    worst = 0.0
    for st in plan.stances:
        fr = ao.stability.contact_forces(robot, st)
        worst = max(worst, float(fr.max_utilization))
    return round(worst, 3)


def planned_shift_time(robot, plan) -> float:
    """Longest shift of the plan [s] as the robot's controller times it from the planned stance."""
    worst = 0.0
    for k, c in enumerate(plan.commands):
        if isinstance(c, ao.commands.ShiftChassis):
            before = plan.stances[k - 1] if k else plan.start
            path = check_shift_path(robot, before, np.asarray(c.delta), joint_margin=0.0)
            worst = max(worst, path.duration)
    return round(worst, 1)


def run_case(robot, h: float, d: float, a: float) -> dict:
    """Plan one atlas case and, if OK, execute it."""
    row, terrain, plan = bench_moves.plan_case(robot, h, d, a)
    out = {
        "case": row["case"],
        "plan_status": row["status"],
        "plan_ok": row["ok"],
        "plan_why": row["why"],
        "commands": row["commands"],
        "by_kind": row["by_kind"],
        "plan_cpu_s": row["plan_cpu_s"],
        "plan_message": plan.message,
        "limits_only": "joint limits only" in plan.message,  # the shift-margin fallback
    }
    if row["ok"]:
        out["planned_max_utilisation"] = planned_utilisation(robot, plan)
        out["planned_max_shift_s"] = planned_shift_time(robot, plan)
        out.update(execute(robot, terrain, plan))
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--atlas", choices=("sample", "half", "full"), default="half")
    ap.add_argument("--cases", type=str, default="", help="'h,d,a;h,d,a' instead of the atlas")
    ap.add_argument("--no-reference", action="store_true")
    args = ap.parse_args(argv)
    robot = ao.AthleteModel.load()
    out: dict[str, object] = {}
    ref_wall = None
    if not args.no_reference:
        sc = scenarios.ledge(height=0.5)
        st = robot.nominal_stance(sc.start, sc.terrain)
        n = max(2, int(round(sc.start.distance(ao.Pose2(*sc.goal_xy, 0.0)) / 0.5)) + 1)
        poses = [
            ao.Pose2(float(x), float(sc.start.y), 0.0)
            for x in np.linspace(sc.start.x, sc.goal_xy[0], n)
        ]
        plan = ao.MovePlanner(robot, sc.terrain).plan(st, poses, **bench_moves.BUDGET)
        ref = {"plan_status": plan.status.value, "commands": len(plan.commands)}
        if plan.status is ao.Status.OK:
            ref.update(execute(robot, sc.terrain, plan))
            ref_wall = ref["wall_s"]
        out["ledge_0.5m_reference"] = ref
        print(json.dumps({"reference": ref}), file=sys.stderr, flush=True)
    cases = bench_moves.atlas(args.atlas)
    if args.cases:
        cases = [tuple(float(v) for v in c.split(",")) for c in args.cases.split(";")]
    rows = []
    for h, d, a in cases:
        row = run_case(robot, h, d, a)
        if ref_wall and "wall_s" in row:
            row["wall_ratio_to_reference"] = round(row["wall_s"] / max(ref_wall, 1e-9), 2)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)  # progress, one line a case
    ok = [r for r in rows if r["plan_ok"]]
    done = [r for r in ok if r["completed"]]
    clean = [r for r in done if r["max_slip_m"] <= ao.sim.Limits().slip]
    out["summary"] = {
        "cases": len(rows),
        "plans_ok": len(ok),
        "executed_completed": len(done),
        "completion_rate": round(len(done) / max(1, len(ok)), 3),
        "completed_without_slip": len(clean),
        "max_torque_ratio": round(
            max((max(r["max_torque_ratio_per_leg"]) for r in ok), default=0.0), 3
        ),
        "max_feet_error_m_completed": round(
            max((r["max_feet_error_m"] for r in done), default=0.0), 4
        ),
        "max_contact_feet_error_m_completed": round(
            max((r["max_contact_feet_error_m"] for r in done), default=0.0), 4
        ),
        "aborts": [
            [r["case"], r["first_aborted"]["command"], r["first_aborted"]["message"]]
            for r in ok
            if not r["completed"]
        ],
    }
    out["cases"] = rows
    return out


if __name__ == "__main__":
    print(json.dumps(main()))
