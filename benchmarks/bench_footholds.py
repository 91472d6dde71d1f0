"""Foothold and chassis-shift solve times per QP backend, cold and warm; backend agreement.

Problem set (fixed): leg 0 stepping / shifting along +x from nominal stances at
x in {0, 0.2, 0.4} m, y in {-0.2, 0, 0.2} m on the standard ledge (0.5 m at x = 3 m), plus
three stances on a 10 deg ramp. For every backend:

- ``cold``: the functional API (``solve_foothold`` / ``solve_shift``): a new
  ``qpsolvers.Problem`` solved from scratch for every QP (the region and reach caches are warm:
  the one-off terrain decomposition is reported separately as ``first_call_ms``);
- ``warm``: ``FootholdSolver`` / ``ShiftSolver`` reused over the set (proxqp: one held
  ``proxqp.dense.QP`` updated between solves; other backends: the previous primal solution as
  ``initvals``).

Figures: median and p90 of the wall time per call (``total``) and of the summed QP backend time
(``qp``) [ms]; the largest deviation of any candidate position / shift from the ``daqp``
answers [m] against the stated tolerance; how many QP optima on the ledge survive the torque
check. Prints progress to stderr and ONE JSON object on the last stdout line.
"""

from __future__ import annotations

import ctypes
import json
import math
import sys
import time

import numpy as np
import qpsolvers

import athlete_opt as ao

BACKENDS = [s for s in ("proxqp", "daqp", "osqp", "clarabel") if s in qpsolvers.available_solvers]
REFERENCE = "daqp" if "daqp" in BACKENDS else BACKENDS[0]
TOL_FOOTHOLD = 1e-5  # m
TOL_SHIFT = 1e-4  # m
REPEATS = 2
D = (1.0, 0.0)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def stats(values: list[float]) -> dict[str, float]:
    a = 1e3 * np.asarray(values)
    return {"median": round(float(np.median(a)), 3), "p90": round(float(np.percentile(a, 90)), 3)}


def problem_set(robot):
    ledge = ao.Terrain.ledge(height=0.5, distance=3.0)
    ramp = ao.Terrain.ramp(math.radians(10.0), start=1.0)
    cases = [
        (ledge, robot.nominal_stance(ao.Pose2(x, y, 0.0), ledge))
        for x in (0.0, 0.2, 0.4)
        for y in (-0.2, 0.0, 0.2)
    ]
    cases += [(ramp, robot.nominal_stance(ao.Pose2(x, 0.0, 0.0), ramp)) for x in (0.0, 0.3, 0.6)]
    return ledge, ramp, cases


def main() -> None:
    robot = ao.AthleteModel.load()
    ledge, ramp, cases = problem_set(robot)
    # one-off cost: terrain decomposition and reach polygons on an empty cache
    t0 = time.perf_counter()
    ao.footholds.solve_foothold(robot, cases[0][1], 0, ledge, D)
    first_call = time.perf_counter() - t0
    for terrain, st in cases:  # fill the caches
        ao.footholds.solve_foothold(robot, st, 0, terrain, D)
        ao.footholds.solve_shift(robot, st, 0, terrain, D)
    out: dict[str, object] = {
        "problems": len(cases),
        "first_call_ms": round(1e3 * first_call, 1),
        "reference_backend": REFERENCE,
        "tolerance_m": {"foothold": TOL_FOOTHOLD, "shift": TOL_SHIFT},
    }
    answers: dict[str, dict[str, list]] = {}
    per_backend: dict[str, dict] = {}
    for solver in BACKENDS:
        log(f"[bench_footholds] {solver}")
        fs = {t.name: ao.footholds.FootholdSolver(robot, t, solver=solver) for t in (ledge, ramp)}
        ss = {t.name: ao.footholds.ShiftSolver(robot, t, solver=solver) for t in (ledge, ramp)}
        rec = {
            k: {"total": [], "qp": []}
            for k in ("foothold_cold", "foothold_warm", "shift_cold", "shift_warm")
        }
        ans = {"foothold": [], "shift": [], "status": []}
        for rep in range(REPEATS):
            for terrain, st in cases:
                a = ao.footholds.solve_foothold(robot, st, 0, terrain, D, solver=solver)
                b = fs[terrain.name].solve(st, 0, D)
                c = ao.footholds.solve_shift(robot, st, 0, terrain, D, solver=solver)
                d = ss[terrain.name].solve(st, 0, D)
                for key, r in (
                    ("foothold_cold", a),
                    ("foothold_warm", b),
                    ("shift_cold", c),
                    ("shift_warm", d),
                ):
                    rec[key]["total"].append(r.total_time)
                    rec[key]["qp"].append(r.solve_time)
                if rep == 0:
                    ans["status"].append(
                        [a.status.name, b.status.name, c.status.name, d.status.name]
                    )
                    ans["foothold"].append(
                        [cand.position for cand in a.candidates]
                        + [cand.position for cand in b.candidates]
                    )
                    ans["shift"].append([c.shift, d.shift])
        answers[solver] = ans
        per_backend[solver] = {k: {m: stats(v) for m, v in rec[k].items()} for k in rec}
    # agreement with the reference backend
    ref = answers[REFERENCE]
    for solver in BACKENDS:
        ans = answers[solver]
        dev_f = dev_s = 0.0
        same_status = True
        for k in range(len(cases)):
            same_status &= ans["status"][k] == ref["status"][k]
            if len(ans["foothold"][k]) == len(ref["foothold"][k]):
                for p, q in zip(ans["foothold"][k], ref["foothold"][k], strict=True):
                    dev_f = max(dev_f, float(np.max(np.abs(p - q))))
            else:
                same_status = False
            for p, q in zip(ans["shift"][k], ref["shift"][k], strict=True):
                dev_s = max(dev_s, float(np.max(np.abs(p - q))))
        per_backend[solver]["agreement"] = {
            "same_statuses": bool(same_status),
            "max_foothold_dev_m": dev_f,
            "max_shift_dev_m": dev_s,
            "within_tolerance": bool(same_status and dev_f <= TOL_FOOTHOLD and dev_s <= TOL_SHIFT),
        }
    out["backends"] = per_backend
    # how many QP optima survive the torque check on the ledge (all of them verified: p large)
    st0 = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)  # the standard start
    allc = ao.footholds.solve_foothold(robot, st0, 0, ledge, D, p=1000)
    counts = allc.counts
    solved = sum(
        v for k, v in counts.items() if k in ("candidate", "torque", "ik", "margin", "terrain")
    )
    out["ledge_torque_check"] = {
        "qp_optima_verified": solved,
        "survive_torque_check": counts.get("candidate", 0),
        "rejected_by_torque": counts.get("torque", 0),
        "rejected_by_ik_or_margin": counts.get("ik", 0) + counts.get("margin", 0),
        "best_candidate": np.round(allc.candidates[0].position, 3).tolist()
        if allc.candidates
        else None,
        "candidates_x_range": [
            round(min(c.position[0] for c in allc.candidates), 3),
            round(max(c.position[0] for c in allc.candidates), 3),
        ]
        if allc.candidates
        else None,
        "on_top_of_ledge": all(c.position[0] > 3.0 for c in allc.candidates[:3]),
    }
    try:  # OSQP prints "Polishing not needed" through C stdio: flush it before our JSON
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    sys.stdout.flush()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
