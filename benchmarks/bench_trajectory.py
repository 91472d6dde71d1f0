"""C-space layer figures: per-step seed / smooth / verify times, and "one body length".

* ``ledge_step``: leg 0 from the nominal stance at the origin (foot at x = 2.5 m on the ground)
  onto the top of the 0.5 m ledge at x = 3.3 m (reachable from there: 1.74 m from the hip
  pitch axis, 2.2 m of reach);
* ``boulder_step``: leg 0 over a 0.2 m rock from x = 2.5 m to x = 3.3 m, and leg 1 stepping
  0.45 m on a random boulder field;
* ``body_length``: 2.75 m (the chassis diameter) of advance on a boulder field with the simple
  sequence the move planner will replace: each leg in turn steps 0.45 m forward (target
  projected on the terrain; shorter or sideways if that fails), front legs then rear legs, each
  half followed by a chassis shift (``plan_shift``) that re-centres the chassis over the feet;
  six cycles advance 2.70 m and a last shift moves the chassis the remaining 5 cm.
  Every move's trajectory is planned (and verified); the total planning time is compared with
  the 26 minutes Hauser, Bretl and Latombe (2006) needed for one body length on irregular
  ground. The first solve (CasADi function generation, collision model; on a machine's first
  run, the one-time compilation of the NLP's derivative blocks, ``compiler_cpu_s``, see
  ``athlete_opt.trajectory.compiled``) is included. Reported
  per phase (seed, smooth, verify, the rest of ``plan_step``: target and stance checks; shifts),
  in wall-clock and in process CPU time (less sensitive to a shared machine), with the quality
  figures (smallest clearance, largest swing-leg torque ratio) next to those of the
  implementation before issue 21 (``BEFORE``: the same benchmark at commit ce4ff6d);
* ``body_length_uncompiled``: the in-run reference, ``body_length`` again in a fresh process
  with ``ATHLETE_OPT_COMPILE=0`` (CasADi's virtual machine and numpy for what is otherwise
  machine code), with the CPU and wall ratios of ``body_length`` to it (``--body-length``
  runs ``body_length`` alone).

Prints progress to stderr and one JSON object on the last stdout line.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt import trajectory as tj
from athlete_opt.trajectory import solver as tj_solver

HAUSER_S = 26 * 60.0
#: body_length before issue 21 (commit ce4ff6d): the issue's idle-machine figures [s] and the
#: quality figures of its trajectories (the same terrain and sequence, so the same steps).
BEFORE = {
    "total_planning_s": 14.6,
    "smooth_s": 9.4,
    "verify_s": 2.4,
    "seed_s": 0.6,
    "min_clearance_m": 0.0168,
    "max_torque_ratio": 0.431,
}
STEP = 0.45
ADVANCE = 2.75
FRONT, REAR = (0, 1, 5), (2, 3, 4)


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _timings(runs: list) -> dict:
    ok = [r for r in runs if r.success]
    pick = ok if ok else runs

    def med(key: str) -> float:
        return round(statistics.median(getattr(r, key) for r in pick), 4)

    return {
        "status": runs[-1].status.value,
        "runs": len(runs),
        "first_total_s": round(runs[0].solve_time, 4),
        "seed_s": med("seed_time"),
        "smooth_s": med("smooth_time"),
        "verify_s": med("verify_time"),
        "total_s": med("solve_time"),
        "duration_s": round(pick[-1].duration, 3),
        "min_clearance_m": round(float(pick[-1].min_clearance), 4),
        "max_torque_ratio": round(float(pick[-1].max_torque_ratio), 3),
        "attempts": pick[-1].attempts,
    }


def ledge_step(robot) -> dict:
    terrain = ao.Terrain.ledge(height=0.5, distance=3.0)
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    target = np.array([3.3, 0.0, 0.5])
    runs = [tj.plan_step(robot, stance, 0, target, terrain, seed=k) for k in range(3)]
    out = _timings(runs)
    out["fatrop"] = _timings([tj.plan_step(robot, stance, 0, target, terrain, solver="fatrop")])
    return out


def boulder_steps(robot) -> dict:
    rock = ao.Terrain.boulders(density=0.0, rocks=[(2.9, 0.0, 0.25, 0.2)])
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)
    over = [
        tj.plan_step(robot, st, 0, np.array([3.3, 0.0, 0.0]), rock, lift_height=0.1, seed=k)
        for k in range(3)
    ]
    field = ao.Terrain.boulders(density=0.15, sizes=(0.2, 0.6), seed=4, clear=[(0.0, 0.0, 3.0)])
    st2 = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), field)
    tgt = st2.feet[1] + np.array([STEP, 0.0, 0.0])
    tgt[2] = field.height_at(tgt[:2])
    rand = [tj.plan_step(robot, st2, 1, tgt, field, seed=k) for k in range(3)]
    return {"over_rock": _timings(over), "field_leg1": _timings(rand)}


def _targets(foot: np.ndarray, terrain) -> list[np.ndarray]:
    out = []
    for dx, dy in ((STEP, 0.0), (STEP, 0.12), (STEP, -0.12), (0.35, 0.0), (0.25, 0.0)):
        t = foot + np.array([dx, dy, 0.0])
        t[2] = float(terrain.height_at(t[:2]))
        out.append(t)
    return out


def body_length(robot) -> dict:
    terrain = ao.Terrain.boulders(
        density=0.12, sizes=(0.2, 0.6), seed=7, size=(14.0, 10.0), center=(2.5, 0.0)
    )
    t_start = time.perf_counter()
    c_start = time.process_time()
    k_start = os.times()
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    x0 = stance.chassis.translation[0]
    max_torque = 0.0
    first_step = None
    steps = shifts = failed_targets = 0
    step_times: list[float] = []
    shift_times: list[float] = []
    seed_t = smooth_t = verify_t = 0.0
    cpu = {"step": 0.0, "shift": 0.0, "seed": 0.0, "smooth": 0.0, "verify": 0.0}
    min_clear = np.inf
    n_fail = 0
    cycle = 0
    while stance.chassis.translation[0] - x0 + STEP <= ADVANCE + 1e-6 and cycle < 12:
        cycle += 1
        for group in (FRONT, REAR):
            for leg in group:
                done = False
                for tgt in _targets(stance.feet[leg], terrain):
                    tr = tj.plan_step(robot, stance, leg, tgt, terrain, seed=steps)
                    first_step = tr.solve_time if first_step is None else first_step
                    seed_t += tr.seed_time
                    smooth_t += tr.smooth_time
                    verify_t += tr.verify_time
                    step_times.append(tr.solve_time)
                    cpu["step"] += tr.cpu_time
                    cpu["seed"] += tr.seed_cpu_time
                    cpu["smooth"] += tr.smooth_cpu_time
                    cpu["verify"] += tr.verify_cpu_time
                    if tr.success:
                        stance = tr.final_stance
                        steps += 1
                        min_clear = min(min_clear, tr.min_clearance)
                        max_torque = max(max_torque, float(tr.max_torque_ratio))
                        done = True
                        break
                    failed_targets += 1
                if not done:
                    n_fail += 1
            # re-centre the chassis over the feet, hip height 1.3 m above their mean height
            c = stance.feet.mean(axis=0)
            goal = np.array([c[0], c[1], c[2] + robot.NOMINAL_HIP_HEIGHT])
            sh = tj.plan_shift(robot, stance, goal, terrain)
            shift_times.append(sh.solve_time)
            cpu["shift"] += sh.cpu_time
            if sh.success:
                stance = sh.end
                shifts += 1
            else:
                _log(f"shift failed: {sh.message}")
                n_fail += 1
        _log(
            f"cycle {cycle}: chassis x = {stance.chassis.translation[0]:.2f} m, "
            f"{steps} steps, {time.perf_counter() - t_start:.1f} s"
        )
    # the last few centimetres: shift the chassis forward over the feet
    goal = stance.chassis.translation.copy()
    goal[0] = x0 + ADVANCE
    sh = tj.plan_shift(robot, stance, goal, terrain)
    shift_times.append(sh.solve_time)
    cpu["shift"] += sh.cpu_time
    if sh.success:
        stance = sh.end
        shifts += 1
    else:
        _log(f"final shift failed: {sh.message}")
        n_fail += 1
    total = time.perf_counter() - t_start
    cpu_total = time.process_time() - c_start
    k_end = os.times()  # the C compiler's CPU time, if it ran (a cold cache)
    compile_cpu = k_end.children_user + k_end.children_system
    compile_cpu -= k_start.children_user + k_start.children_system
    solvers = [entry[1] for entry in tj_solver._SOLVERS.values()]
    advanced = float(stance.chassis.translation[0] - x0)
    step_total = sum(step_times)
    before_torque = BEFORE["max_torque_ratio"]
    return {
        "terrain": "boulders density 0.12/m^2, 0.2-0.6 m, seed 7",
        "advance_m": round(advanced, 3),
        "steps": steps,
        "shifts": shifts,
        "rejected_targets": failed_targets,
        "unplanned_moves": n_fail,
        "total_planning_s": round(total, 3),
        "step_planning_s": round(sum(step_times), 3),
        "shift_planning_s": round(sum(shift_times), 3),
        "seed_s": round(seed_t, 3),
        "smooth_s": round(smooth_t, 3),
        "verify_s": round(verify_t, 3),
        "step_checks_s": round(step_total - seed_t - smooth_t - verify_t, 3),
        "first_step_s": round(float(first_step or 0.0), 3),
        "cpu_s": round(cpu_total, 3),
        "compiled_stage_functions": sorted({sv.compile_note for sv in solvers}),
        "compiler_cpu_s": round(compile_cpu, 3),
        "cpu_phases_s": {
            "step_planning": round(cpu["step"], 3),
            "shift_planning": round(cpu["shift"], 3),
            "seed": round(cpu["seed"], 3),
            "smooth": round(cpu["smooth"], 3),
            "verify": round(cpu["verify"], 3),
            "step_checks": round(cpu["step"] - cpu["seed"] - cpu["smooth"] - cpu["verify"], 3),
        },
        "mean_step_s": round(step_total / max(1, len(step_times)), 4),
        "min_clearance_m": round(float(min_clear), 4),
        "max_torque_ratio": round(max_torque, 3),
        "before": BEFORE,
        "clearance_not_worse": bool(min_clear >= BEFORE["min_clearance_m"] - 5e-5),
        "torque_not_worse": bool(before_torque is None or max_torque <= before_torque + 1e-3),
        "hauser_2006_s": HAUSER_S,
        "speedup_vs_hauser": round(HAUSER_S / total, 1),
        "target_s": 3.0,
        "under_target": bool(total < 3.0),
        "cpu_under_target": bool(cpu_total < 3.0),
    }


def body_length_move_planner(robot) -> dict:
    """The same 2.75 m with ``ao.MovePlanner`` choosing the moves (rolls, steps, shifts), then
    every move's trajectory (``plan_roll`` / ``plan_step`` / ``plan_shift``)."""
    from athlete_opt import commands as cm

    terrain = ao.Terrain.boulders(
        density=0.12, sizes=(0.2, 0.6), seed=7, size=(14.0, 10.0), center=(2.5, 0.0)
    )
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    t0 = time.perf_counter()
    plan = ao.MovePlanner(robot, terrain).plan(
        stance, [ao.Pose2(0.0, 0.0, 0.0), ao.Pose2(ADVANCE, 0.0, 0.0)], max_moves=40, timeout=30
    )
    t_moves = time.perf_counter() - t0
    t1 = time.perf_counter()
    statuses: dict[str, int] = {}
    prev = plan.start
    for c, after in zip(plan.commands, plan.stances, strict=True):
        if isinstance(c, cm.Step):
            tr = tj.plan_step(robot, prev, c.leg, c.target, terrain, lift_height=c.lift_height)
        elif isinstance(c, cm.ShiftChassis):
            tr = tj.plan_shift(robot, prev, c, terrain)
        elif isinstance(c, cm.Roll):
            tr = tj.plan_roll(robot, prev, c, terrain)
        else:
            statuses[c.kind] = statuses.get(c.kind, 0) + 1
            prev = after
            continue
        key = f"{c.kind}:{tr.status.value}"
        statuses[key] = statuses.get(key, 0) + 1
        prev = after
    t_traj = time.perf_counter() - t1
    total = t_moves + t_traj
    return {
        "move_plan_status": plan.status.value,
        "commands": plan.counts(),
        "progress_m": round(float(plan.progress[-1]) if plan.progress else 0.0, 3),
        "move_planning_s": round(t_moves, 3),
        "trajectory_planning_s": round(t_traj, 3),
        "trajectory_statuses": statuses,
        "total_s": round(total, 3),
        "speedup_vs_hauser": round(HAUSER_S / total, 1),
    }


def body_length_uncompiled() -> dict:
    """``body_length`` in a fresh process with ``ATHLETE_OPT_COMPILE=0``: the in-run reference.

    The same code, terrain and sequence with the NLP's derivative blocks and the terrain look-up
    in CasADi's virtual machine and numpy instead of machine code (the same trajectories to
    rounding), measured in the same run as ``body_length``.
    """
    env = dict(os.environ, ATHLETE_OPT_COMPILE="0")
    done = subprocess.run(
        [sys.executable, __file__, "--body-length"],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    lines = done.stdout.strip().splitlines()
    if done.returncode != 0 or not lines:
        return {"error": (done.stderr.strip().splitlines() or ["no output"])[-1]}
    return json.loads(lines[-1])


def _reference(new: dict, ref: dict) -> dict:
    if "error" in ref:
        return ref
    keys = ("cpu_s", "total_planning_s", "min_clearance_m", "max_torque_ratio")
    out = {k: ref[k] for k in keys}
    out["cpu_phases_s"] = ref["cpu_phases_s"]
    out["cpu_ratio"] = round(new["cpu_s"] / ref["cpu_s"], 3)
    out["wall_ratio"] = round(new["total_planning_s"] / ref["total_planning_s"], 3)
    return out


def main() -> dict:
    t0 = time.perf_counter()
    robot = ao.AthleteModel.load()
    out: dict[str, object] = {}
    _log("body length ...")
    out["body_length"] = body_length(robot)  # first: includes the first solve
    _log("body length, compiled blocks off (a fresh process) ...")
    out["body_length_uncompiled"] = _reference(out["body_length"], body_length_uncompiled())
    _log("body length with the move planner ...")
    try:
        out["body_length_move_planner"] = body_length_move_planner(robot)
    except Exception as exc:  # noqa: BLE001 - the move planner is another layer: report, go on
        out["body_length_move_planner"] = {"error": f"{type(exc).__name__}: {exc}"}
    _log("ledge step ...")
    out["ledge_step"] = ledge_step(robot)
    _log("boulder steps ...")
    out["boulder_step"] = boulder_steps(robot)
    out["bench_s"] = round(time.perf_counter() - t0, 2)
    return out


if __name__ == "__main__":
    if "--body-length" in sys.argv[1:]:
        print(json.dumps(body_length(ao.AthleteModel.load())))
    else:
        print(json.dumps(main()))
