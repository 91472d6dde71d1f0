"""Issue 14's regression set: the fast feasibility core gives the original answers.

``tests/data/feasibility_regression.json`` holds 200 random cases (ledges up, down and at an
angle, ramps up to 26 deg, flat ground; random chassis pose, height and foot radius, leg,
direction, margin, friction) and what ``solve_foothold``, ``solve_shift`` and
``contact_forces`` answered with ``proxqp`` and ``daqp`` before the fast paths (commit
ce4ff6d, recorded by ``tests/data/make_feasibility_regression.py``). Every case is solved again
here: same statuses, candidates and shifts within 1e-6 m, margins within 1e-6 m, contact
forces within 1e-3 N and torque utilisations within 1e-6.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import athlete_opt as ao

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
from make_feasibility_regression import build_terrain, stance_of  # noqa: E402

TOL_M = 1e-6
TOL_N = 1e-3
TOL_UTIL = 1e-6

REFERENCE = json.loads((DATA / "feasibility_regression.json").read_text())


@pytest.fixture(scope="module")
def terrains():
    return [build_terrain(s) for s in REFERENCE["terrains"]]


def _close(a, b, tol):
    if a is None or b is None:
        return a is None and b is None
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), atol=tol, rtol=0.0))


def _nan_none(v):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def _check_case(robot, terrain, case, solver):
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


@pytest.mark.parametrize("solver", ["proxqp", pytest.param("daqp", marks=pytest.mark.slow)])
def test_same_answers_as_the_original_implementation(robot, terrains, solver):
    assert len(REFERENCE["cases"]) >= 200
    failures = {}
    for n, case in enumerate(REFERENCE["cases"]):
        bad = _check_case(robot, terrains[case["terrain"]], case, solver)
        if bad:
            failures[n] = bad
    assert not failures, f"{len(failures)} cases differ: {dict(list(failures.items())[:8])}"
