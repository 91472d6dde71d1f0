"""The shifts' hip-yaw margin is a preference the move planner gives up only when it must.

``MovePlanner(shift_joint_margin=...)``: the end of every shift keeps each planted hip yaw this
far from its limits (``moves.shift_path.check_shift_path``). A search that finds no plan
keeping it is run once more with the joint limits only, and the plan says so in its message.
Checked here with the path check itself, independently of the search: a plan that names the
fallback has a shift that fails the margin, one that does not has none.
"""

from __future__ import annotations

import math

import pytest

import athlete_opt as ao
from athlete_opt.commands import ShiftChassis
from athlete_opt.moves import MovePlanner
from athlete_opt.moves.shift_path import SHIFT_JOINT_MARGIN, check_shift_path
from tests.test_moves_atlas import check, problem

CASE = (0.1, 2.8, 0.0)  # a 0.1 m ledge met square: its climb needs two chassis shifts


def _shifts(plan):
    """(stance before, command) of every shift of ``plan``."""
    before = [plan.start, *plan.stances[:-1]]
    return [
        (st, c) for st, c in zip(before, plan.commands, strict=True) if isinstance(c, ShiftChassis)
    ]


def test_default_margin_is_the_shift_paths(robot):
    assert MovePlanner(robot, ao.Terrain.flat()).shift_joint_margin == SHIFT_JOINT_MARGIN


@pytest.mark.parametrize("bad", [math.nan, -0.01, 0.6, math.inf])
def test_bad_margin_is_refused(robot, bad):
    with pytest.raises(ao.errors.InvalidInput, match="shift_joint_margin"):
        MovePlanner(robot, ao.Terrain.flat(), shift_joint_margin=bad)


@pytest.mark.parametrize("margin", [SHIFT_JOINT_MARGIN, 0.5])
def test_plan_names_the_fallback_exactly_when_a_shift_misses_the_margin(robot, margin):
    h, d, a = CASE
    t, st, poses = problem(robot, h, d, a)
    mp = MovePlanner(robot, t, shift_joint_margin=margin)
    plan = mp.plan(st, poses, max_moves=40, max_nodes=150)
    check(robot, t, plan, h, d, a, mp.margin)  # a valid plan either way
    shifts = _shifts(plan)
    assert shifts, "the case is meant to need a shift"
    missed = [
        c for s, c in shifts if not check_shift_path(robot, s, c.delta, joint_margin=margin).ok
    ]
    limits_ok = all(check_shift_path(robot, s, c.delta, joint_margin=0.0).ok for s, c in shifts)
    assert limits_ok  # every shift keeps the joint limits
    fell_back = "hip-yaw margin" in plan.message
    assert fell_back == bool(missed), (plan.message, missed)
