"""Foothold and chassis-shift solve times per QP backend, cold and warm; backend agreement.

Problem set (fixed): leg 0 stepping / shifting along +x from nominal stances at
x in {0, 0.2, 0.4} m, y in {-0.2, 0, 0.2} m on the standard ledge (0.5 m at x = 3 m), plus
three stances on a 10 deg ramp. For every backend:

- ``cold``: the functional API (``solve_foothold`` / ``solve_shift``): a new
  ``qpsolvers.Problem`` solved from scratch for every QP (the region and reach caches are warm:
  the one-off terrain decomposition is reported separately as ``first_call_ms``);
- ``warm``: ``FootholdSolver`` / ``ShiftSolver`` reused over the set (daqp / proxqp: the
  direct paths with daqp warm-started per QP shape, and the solver's memo of the swing checks
  and shift linearizations per stance object, which the second pass over the set hits; other
  backends: the previous primal solution as ``initvals``).

Figures: median and p90 of the wall time per call (``total``) and of the summed QP backend time
(``qp``) [ms]; ``warm_over_cold``: the median per-stance ratio of the warm solver's time to the
cold call's, on the first pass (``fresh``: every stance new to the solver object) and on the
second (``repeated``: the same stance objects again, where the stance memo applies); the
largest deviation of any candidate position / shift from the ``daqp`` answers [m] against the
stated tolerance; how many QP optima on the ledge survive the torque check.

``qp_ratio`` (issue 14): on ledges up, down and at an angle, each call of ``solve_foothold``,
``solve_shift`` and ``contact_forces`` against ONE solve of its own QP (``res.problem``) through
``qpsolvers.solve_problem`` with the same backend, interleaved in the same run; medians of the
thread CPU time (``time.thread_time``: on a shared machine it is far less noisy than the wall
clock) and of the wall time, the ratio of each, the targets (40x, 40x, 5x), and the per-phase
split (build, QP, verify) of the calls [ms] (wall clock, as the results time themselves) and
the shares of the three. ``regression``: the 200 recorded cases of
``tests/data/feasibility_regression.json`` (answers of the implementation before issue 14)
solved again with proxqp: how many differ.

Prints progress to stderr and ONE JSON object on the last stdout line.
"""

from __future__ import annotations

import ctypes
import json
import math
import sys
import time
from pathlib import Path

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


RATIO_TARGETS = {"solve_foothold": 40.0, "solve_shift": 40.0, "contact_forces": 5.0}
RATIO_REPEATS = 15


def _timed(f):
    """Thread CPU time and wall time [s] of one call of ``f`` and its result."""
    c0, w0 = time.thread_time(), time.perf_counter()
    r = f()
    return time.thread_time() - c0, time.perf_counter() - w0, r


def qp_ratios(robot) -> dict:
    """Each call against one qpsolvers solve of its own QP, same backend, interleaved."""
    terrains = {
        "ledge_up": ao.Terrain.ledge(0.45, 2.85),
        "ledge_down": ao.Terrain.ledge(-0.4, 2.85),
        "ledge_angle": ao.Terrain.ledge(0.4, 2.85, angle=0.4),
    }
    out: dict[str, dict] = {}
    for solver in [s for s in ("proxqp", "daqp") if s in BACKENDS]:
        kw = {"proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0}}.get(solver, {})
        per: dict[str, dict] = {}
        for tname, terrain in terrains.items():
            st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
            calls = {
                "solve_foothold": lambda st=st, t=terrain, s=solver: ao.footholds.solve_foothold(
                    robot, st, 0, t, D, solver=s
                ),
                "solve_shift": lambda st=st, t=terrain, s=solver: ao.footholds.solve_shift(
                    robot, st, 0, t, D, solver=s
                ),
                "contact_forces": lambda st=st, t=terrain, s=solver: ao.stability.contact_forces(
                    robot, st, terrain=t, solver=s
                ),
            }
            for name, call in calls.items():
                res = call()  # warm the caches (regions, reach polygons)
                if res.problem is None:
                    continue
                cpu, wall, qcpu, qwall, phases = [], [], [], [], []
                for _ in range(RATIO_REPEATS):
                    c, w, r = _timed(call)
                    qc, qw, _ = _timed(
                        lambda r=r, s=solver, kw=kw: qpsolvers.solve_problem(
                            r.problem, solver=s, **kw
                        )
                    )
                    cpu.append(c), wall.append(w), qcpu.append(qc), qwall.append(qw)
                    phases.append([r.build_time, r.solve_time, getattr(r, "verify_time", 0.0)])
                m = {
                    k: float(np.median(v))
                    for k, v in (("cpu", cpu), ("wall", wall), ("qcpu", qcpu), ("qwall", qwall))
                }
                ph = np.median(np.asarray(phases), axis=0)
                per.setdefault(name, {})[tname] = {
                    "status": res.status.name,
                    "call_ms": round(1e3 * m["cpu"], 3),
                    "qp_ms": round(1e3 * m["qcpu"], 4),
                    "ratio_cpu": round(m["cpu"] / m["qcpu"], 1),
                    "ratio_wall": round(m["wall"] / m["qwall"], 1),
                    "phases_ms": {
                        "build": round(1e3 * ph[0], 3),
                        "qp": round(1e3 * ph[1], 3),
                        "verify": round(1e3 * ph[2], 3),
                    },
                    # the phases are wall-clock (the results' own timers): on a loaded machine
                    # their shares of the call are the comparable figure
                    "phases_share": {
                        k: round(float(v / max(ph.sum(), 1e-12)), 3)
                        for k, v in zip(("build", "qp", "verify"), ph, strict=True)
                    },
                }
        for name, rows in per.items():
            worst = max(v["ratio_cpu"] for v in rows.values())
            rows["worst_ratio_cpu"] = worst
            rows["target"] = RATIO_TARGETS[name]
            rows["within_target"] = bool(worst <= RATIO_TARGETS[name])
        out[solver] = per
        log(
            f"[bench_footholds] ratios {solver}: "
            + ", ".join(f"{k} {v['worst_ratio_cpu']}x" for k, v in per.items())
        )
    return out


def regression(robot) -> dict:
    """The recorded cases (answers before issue 14) solved again with proxqp."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "data"))
    import make_feasibility_regression as reg

    ref = reg.load()
    terrains = [reg.build_terrain(s) for s in ref["terrains"]]
    t0 = time.perf_counter()
    differ = [
        n
        for n, case in enumerate(ref["cases"])
        if reg.compare(robot, terrains[case["terrain"]], case, "proxqp")
    ]
    return {
        "cases": len(ref["cases"]),
        "solver": "proxqp",
        "differ": len(differ),
        "differing_cases": differ[:10],
        "tolerance": {"position_m": reg.TOL_M, "margin_m": reg.TOL_M, "force_N": reg.TOL_N},
        "seconds": round(time.perf_counter() - t0, 1),
    }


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
        split = {k: {"fresh": [], "repeated": []} for k in rec}
        ans = {"foothold": [], "shift": [], "status": []}
        for rep in range(REPEATS):
            for n, (terrain, st) in enumerate(cases):
                # cold and warm alternate in order: the second of a pair finds the processor's
                # caches warm with the same data (with the warm solver always second it came
                # out 0.86-0.90 of the cold call on fresh stances; alternated, ~1.0)
                f_s, s_s = fs[terrain.name], ss[terrain.name]
                if (n + rep) % 2 == 0:
                    a = ao.footholds.solve_foothold(robot, st, 0, terrain, D, solver=solver)
                    b = f_s.solve(st, 0, D)
                    c = ao.footholds.solve_shift(robot, st, 0, terrain, D, solver=solver)
                    d = s_s.solve(st, 0, D)
                else:
                    b = f_s.solve(st, 0, D)
                    a = ao.footholds.solve_foothold(robot, st, 0, terrain, D, solver=solver)
                    d = s_s.solve(st, 0, D)
                    c = ao.footholds.solve_shift(robot, st, 0, terrain, D, solver=solver)
                for key, r in (
                    ("foothold_cold", a),
                    ("foothold_warm", b),
                    ("shift_cold", c),
                    ("shift_warm", d),
                ):
                    rec[key]["total"].append(r.total_time)
                    rec[key]["qp"].append(r.solve_time)
                    # pass 0: every stance new to the warm solvers; pass 1: seen before
                    split[key]["fresh" if rep == 0 else "repeated"].append(r.total_time)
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
        # warm against cold on the same calls, stances new to the warm solver vs seen before:
        # the median over the set of the per-stance ratio warm / cold (< 1: the warm one wins)
        per_backend[solver]["warm_over_cold"] = {
            f"{kind}_{when}": round(
                float(
                    np.median(
                        np.asarray(split[f"{kind}_warm"][when])
                        / np.asarray(split[f"{kind}_cold"][when])
                    )
                ),
                3,
            )
            for kind in ("foothold", "shift")
            for when in ("fresh", "repeated")
        }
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
    out["qp_ratio"] = qp_ratios(robot)
    log("[bench_footholds] regression set")
    out["regression"] = regression(robot)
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
