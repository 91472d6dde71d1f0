"""Record the feasibility core's answers on a fixed random set: the regression reference.

Run once with the ORIGINAL implementation (commit ce4ff6d, before issue 14's fast paths):

    PYTHONPATH=. python tests/data/make_feasibility_regression.py

It writes ``tests/data/feasibility_regression.json``: for each case its parameters (terrain,
chassis pose, leg, direction, margin) and what ``solve_foothold``, ``solve_shift`` and
``contact_forces`` answered with the backends ``proxqp`` and ``daqp``.
``tests/test_feasibility_regression.py`` rebuilds every case and checks that the current code
gives the same statuses, candidates and shifts within 1e-6 m and margins within 1e-6 m.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import athlete_opt as ao

OUT = Path(__file__).with_name("feasibility_regression.json")
SOLVERS = ("proxqp", "daqp")
N_TERRAINS = 10
STANCES_PER_TERRAIN = 20


def terrain_specs(rng: np.random.Generator) -> list[dict]:
    """Ledges up, down and at an angle, ramps (one too steep for a foot), flat ground."""
    specs = []
    kinds = [
        "ledge_up",
        "ledge_down",
        "ledge_angle",
        "ledge_up",
        "ramp",
        "ledge_down",
        "ledge_angle",
        "flat",
        "ramp",
        "steep",
    ]
    for kind in kinds[:N_TERRAINS]:
        if kind == "ledge_up":
            specs.append(
                {
                    "kind": "ledge",
                    "height": float(rng.uniform(0.2, 0.6)),
                    "distance": float(rng.uniform(2.6, 3.4)),
                    "angle": 0.0,
                }
            )
        elif kind == "ledge_down":
            specs.append(
                {
                    "kind": "ledge",
                    "height": float(-rng.uniform(0.2, 0.5)),
                    "distance": float(rng.uniform(2.6, 3.4)),
                    "angle": 0.0,
                }
            )
        elif kind == "ledge_angle":
            specs.append(
                {
                    "kind": "ledge",
                    "height": float(rng.uniform(0.2, 0.5)),
                    "distance": float(rng.uniform(2.6, 3.2)),
                    "angle": float(rng.uniform(-0.6, 0.6)),
                }
            )
        elif kind == "ramp":
            specs.append(
                {
                    "kind": "ramp",
                    "angle": float(rng.uniform(0.05, 0.45)),
                    "start": float(rng.uniform(0.5, 2.5)),
                }
            )
        elif kind == "steep":  # the whole stance on a 24-29 deg slope: beyond max_slope
            specs.append({"kind": "ramp", "angle": float(rng.uniform(0.42, 0.5)), "start": -6.0})
        else:
            specs.append({"kind": "flat"})
    return specs


def build_terrain(spec: dict) -> ao.Terrain:
    size = (12.0, 12.0)
    if spec["kind"] == "ledge":
        return ao.Terrain.ledge(spec["height"], spec["distance"], angle=spec["angle"], size=size)
    if spec["kind"] == "ramp":
        return ao.Terrain.ramp(spec["angle"], start=spec["start"], size=size)
    return ao.Terrain.flat(size=size)


def case_specs(rng: np.random.Generator, n_terrains: int) -> list[dict]:
    out = []
    for t in range(n_terrains):
        for _ in range(STANCES_PER_TERRAIN):
            ang = float(rng.uniform(-math.pi, math.pi))
            two = int(rng.integers(1, 6))
            out.append(
                {
                    "terrain": t,
                    "pose": [
                        float(rng.uniform(-0.4, 0.6)),
                        float(rng.uniform(-0.4, 0.4)),
                        float(rng.uniform(-0.3, 0.3)),
                    ],
                    "hip_height": float(rng.uniform(0.9, 1.7)),
                    "radius": float(rng.uniform(1.9, 3.0)),
                    "leg": int(rng.integers(0, 6)),
                    "direction": [math.cos(ang), math.sin(ang)],
                    "margin": float(rng.uniform(0.0, 2.2)),
                    "shift_direction": bool(rng.uniform() < 0.8),
                    "second_leg": two,  # offset of a second lifted leg for the force check
                    "mu": float(rng.uniform(0.0, 0.9)),
                    # the chassis moved off the feet's centre: legs that need a shift first
                    "offset": [float(v) for v in rng.uniform(-0.8, 0.8, 2)] + [0.0],
                    "swing_margin": float(rng.choice([0.05, 0.05, 0.8, 1.2])),
                }
            )
    return out


def stance_of(robot, terrain, case):
    return robot.nominal_stance(
        ao.Pose2(*case["pose"]), terrain, hip_height=case["hip_height"], radius=case["radius"]
    )


def record(robot, terrain, case, solver):
    try:
        st = stance_of(robot, terrain, case)
    except ao.errors.AthleteOptError as exc:
        return {"stance": type(exc).__name__}
    leg, d, m = case["leg"], case["direction"], case["margin"]
    fh = ao.footholds.solve_foothold(
        robot, st, leg, terrain, d, margin=m, solver=solver, swing_margin=case["swing_margin"]
    )
    sh = ao.footholds.solve_shift(
        robot, st, leg, terrain, d if case["shift_direction"] else None, margin=m, solver=solver
    )
    fr = ao.stability.contact_forces(robot, st, terrain=terrain, solver=solver)
    contacts = st.contacts.copy()
    contacts[leg] = False
    fr5 = ao.stability.contact_forces(robot, st.with_contacts(contacts), solver=solver)
    contacts[(leg + case["second_leg"]) % 6] = False
    fr4 = ao.stability.contact_forces(
        robot, st.with_contacts(contacts), mu=case["mu"], solver=solver
    )
    return {
        "stance": "ok",
        "foothold": {
            "status": fh.status.name,
            "positions": [c.position.tolist() for c in fh.candidates],
            "margins": [c.margin for c in fh.candidates],
            "swing_margin": None if math.isnan(fh.swing_margin) else fh.swing_margin,
        },
        "shift": {
            "status": sh.status.name,
            "shift": sh.shift.tolist(),
            "margin": None if math.isnan(sh.margin) else sh.margin,
        },
        "forces": [
            {
                "status": f.status.name,
                "forces": f.forces.tolist(),
                "max_utilization": None if math.isnan(f.max_utilization) else f.max_utilization,
            }
            for f in (fr, fr5, fr4)
        ],
    }


TOL_M = 1e-6  # candidates, shifts and margins [m]
TOL_N = 1e-2  # contact forces [N] (proxqp at eps 1e-9 was 2e-3 N off the exact daqp forces)
TOL_UTIL = 1e-6  # torque utilisation [-]


def _close(a, b, tol):
    if a is None or b is None:
        return a is None and b is None
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), atol=tol, rtol=0.0))


def _nan_none(v):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def compare(robot, terrain, case, solver):
    """What differs between the current answers to ``case`` and the recorded ones ([] if none)."""
    want = case["expected"][solver]
    try:
        st = stance_of(robot, terrain, case)
    except ao.errors.AthleteOptError as exc:
        assert want["stance"] == type(exc).__name__
        return []
    assert want["stance"] == "ok"
    leg, d, m = case["leg"], case["direction"], case["margin"]
    bad = []
    fh = ao.footholds.solve_foothold(
        robot, st, leg, terrain, d, margin=m, solver=solver, swing_margin=case["swing_margin"]
    )
    w = want["foothold"]
    got_pos = [c.position.tolist() for c in fh.candidates]
    if fh.status.name != w["status"] or len(got_pos) != len(w["positions"]):
        bad.append(f"foothold {fh.status.name} {len(got_pos)} != {w['status']}")
    elif not (
        _close(got_pos, w["positions"], TOL_M)
        and _close([c.margin for c in fh.candidates], w["margins"], TOL_M)
        and _close(_nan_none(fh.swing_margin), w["swing_margin"], TOL_M)
    ):
        bad.append(f"foothold candidates {got_pos} != {w['positions']}")
    sh = ao.footholds.solve_shift(
        robot, st, leg, terrain, d if case["shift_direction"] else None, margin=m, solver=solver
    )
    w = want["shift"]
    if sh.status.name != w["status"]:
        bad.append(f"shift {sh.status.name} != {w['status']}")
    elif not (
        _close(sh.shift, w["shift"], TOL_M) and _close(_nan_none(sh.margin), w["margin"], TOL_M)
    ):
        bad.append(f"shift {sh.shift.tolist()} != {w['shift']}")
    contacts = st.contacts.copy()
    contacts[leg] = False
    contacts2 = contacts.copy()
    contacts2[(leg + case["second_leg"]) % 6] = False
    frs = [
        ao.stability.contact_forces(robot, st, terrain=terrain, solver=solver),
        ao.stability.contact_forces(robot, st.with_contacts(contacts), solver=solver),
        ao.stability.contact_forces(
            robot, st.with_contacts(contacts2), mu=case["mu"], solver=solver
        ),
    ]
    for n, (fr, w) in enumerate(zip(frs, want["forces"], strict=True)):
        if fr.status.name != w["status"]:
            bad.append(f"forces[{n}] {fr.status.name} != {w['status']}")
        elif not (
            _close(fr.forces, w["forces"], TOL_N)
            and _close(_nan_none(fr.max_utilization), w["max_utilization"], TOL_UTIL)
        ):
            bad.append(f"forces[{n}] {fr.max_utilization} != {w['max_utilization']}")
    return bad


def load() -> dict:
    """The recorded reference: ``{"terrains": [...], "cases": [...]}``."""
    return json.loads(OUT.read_text())


def main() -> None:
    rng = np.random.default_rng(14)
    robot = ao.AthleteModel.load()
    tspecs = terrain_specs(rng)
    cases = case_specs(rng, len(tspecs))
    terrains = [build_terrain(s) for s in tspecs]
    t0 = time.perf_counter()
    for n, case in enumerate(cases):
        case["expected"] = {s: record(robot, terrains[case["terrain"]], case, s) for s in SOLVERS}
        if n % 20 == 0:
            print(f"{n}/{len(cases)} {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    OUT.write_text(json.dumps({"terrains": tspecs, "cases": cases}, indent=0))
    print(f"wrote {OUT} ({len(cases)} cases)", file=sys.stderr)


if __name__ == "__main__":
    main()
