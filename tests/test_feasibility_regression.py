"""Issue 14's regression set: the fast feasibility core gives the original answers.

``tests/data/feasibility_regression.json`` holds 200 random cases (ledges up, down and at an
angle, ramps up to 26 deg, flat ground; random chassis pose, height and foot radius, leg,
direction, margin, friction) and what ``solve_foothold``, ``solve_shift`` and
``contact_forces`` answered with ``proxqp`` and ``daqp`` before the fast paths (commit
ce4ff6d, recorded by ``tests/data/make_feasibility_regression.py``). Every case is solved again
here: same statuses, candidates and shifts within 1e-6 m, margins within 1e-6 m, contact
forces within 1e-2 N and torque utilisations within 1e-6.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
from make_feasibility_regression import build_terrain, compare, load  # noqa: E402

REFERENCE = load()


@pytest.fixture(scope="module")
def terrains():
    return [build_terrain(s) for s in REFERENCE["terrains"]]


@pytest.mark.parametrize("solver", ["proxqp", pytest.param("daqp", marks=pytest.mark.slow)])
def test_same_answers_as_the_original_implementation(robot, terrains, solver):
    assert len(REFERENCE["cases"]) >= 200
    failures = {}
    for n, case in enumerate(REFERENCE["cases"]):
        bad = compare(robot, terrains[case["terrain"]], case, solver)
        if bad:
            failures[n] = bad
    assert not failures, f"{len(failures)} cases differ: {dict(list(failures.items())[:8])}"
