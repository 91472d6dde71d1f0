"""Move planner: every bad argument is refused up front with a typed error, never a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, OffMap, UnknownName
from athlete_opt.moves import MovePlanner


def line(x1=1.0, n=3):
    return [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x1, n)]


@pytest.mark.parametrize(
    ("kw", "err", "word"),
    [
        ({"solver": "bogus"}, UnknownName, "solver"),
        ({"mu": math.nan}, InvalidInput, "mu"),
        ({"mu": -1.0}, InvalidInput, "mu"),
        ({"mu": 0.0}, InvalidInput, "mu"),
        ({"max_step": math.nan}, InvalidInput, "max_step"),
        ({"max_step": -0.1}, InvalidInput, "max_step"),
        ({"max_shift": -1.0}, InvalidInput, "max_shift"),
        ({"max_slope": -1.0}, InvalidInput, "max_slope"),
        ({"max_slope": 2.0}, InvalidInput, "max_slope"),
        ({"margin": math.inf}, InvalidInput, "margin"),
        ({"ds": 0.0}, InvalidInput, "ds"),
        ({"p": 0}, InvalidInput, "p"),
        ({"p": 2.5}, InvalidInput, "p"),
        ({"branch": True}, InvalidInput, "branch"),
        ({"max_lifted": 4}, InvalidInput, "max_lifted"),
        ({"max_torque_ratio": 1.5}, InvalidInput, "max_torque_ratio"),
        ({"lookahead": math.nan}, InvalidInput, "lookahead"),
        ({"step_pull": 0.0}, InvalidInput, "step_pull"),
        ({"belly_clearance": "a lot"}, InvalidInput, "belly_clearance"),
    ],
)
def test_bad_settings_refused(robot, flat, kw, err, word):
    with pytest.raises(err, match=word):
        MovePlanner(robot, flat, **kw)


@pytest.mark.parametrize(
    ("kw", "word"),
    [
        ({"max_moves": 0}, "max_moves"),
        ({"max_moves": -1}, "max_moves"),
        ({"max_moves": None}, "max_moves"),
        ({"max_moves": 3.0}, "max_moves"),
        ({"max_nodes": 0}, "max_nodes"),
        ({"timeout": math.nan}, "timeout"),
        ({"timeout": -1.0}, "timeout"),
        ({"timeout": 0.0}, "timeout"),
        ({"goal_tolerance": math.nan}, "goal_tolerance"),
        ({"goal_tolerance": -5.0}, "goal_tolerance"),
        ({"settle_tolerance": -0.1}, "settle_tolerance"),
        ({"backtrack": "yes"}, "backtrack"),
        ({"exclude": [1, 2]}, "exclude"),
    ],
)
def test_bad_budget_refused(robot, flat, nominal, kw, word):
    with pytest.raises(InvalidInput, match=word):
        MovePlanner(robot, flat).plan(nominal, line(), **kw)


def test_bad_robot_terrain_stance_and_poses(robot, flat, nominal):
    with pytest.raises(InvalidInput, match="robot"):
        MovePlanner("athlete", flat)
    with pytest.raises(InvalidInput, match="terrain"):
        MovePlanner(robot, np.zeros((3, 3)))
    mp = MovePlanner(robot, flat)
    with pytest.raises(InvalidInput, match="stance"):
        mp.plan(nominal.q, line())
    with pytest.raises(InvalidInput, match="at least one pose"):
        mp.plan(nominal, [])
    with pytest.raises(InvalidInput, match="finite"):
        mp.plan(nominal, [ao.Pose2(0.0, 0.0, 0.0), (math.nan, 0.0, 0.0)])
    with pytest.raises(InvalidInput, match="sequence of Pose2"):
        mp.plan(nominal, "forward")


@pytest.mark.parametrize("x", [500.0, 1e300, -1e6])
def test_chassis_poses_off_the_terrain_map_are_refused(robot, flat, nominal, x):
    """A pose outside the map's bounds (checked against them here) is OffMap, not a search."""
    x0, x1, y0, y1 = flat.bounds
    assert not x0 <= x <= x1
    mp = MovePlanner(robot, flat)
    with pytest.raises(OffMap, match="pose 1 .*off the terrain map"):
        mp.plan(nominal, [ao.Pose2(0.0, 0.0, 0.0), ao.Pose2(x, 0.0, 0.0)])
    with pytest.raises(OffMap, match="pose 0"):
        mp.plan(nominal, ao.Pose2(0.0, y1 + 1.0, 0.0))


def test_failed_chassis_plan_refused(robot):
    # a 2.5 m wall across the whole map: the chassis planner finds no path
    t = ao.Terrain.ledge(height=2.5, distance=3.0, size=(12.0, 8.0), center=(2.0, 0.0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    cplan = ao.ChassisPlanner(robot, t).plan(st.pose2, ao.Pose2(6.0, 0.0, 0.0))
    assert cplan.status is not ao.Status.OK
    with pytest.raises(InvalidInput, match="chassis plan failed"):
        MovePlanner(robot, t).plan(st, cplan)


def test_at_the_goal_already_gives_ok_with_no_commands(robot, flat, nominal):
    mp = MovePlanner(robot, flat)
    for poses in ([nominal.pose2], nominal.pose2, [nominal.pose2, nominal.pose2]):
        plan = mp.plan(nominal, poses)
        assert plan.status is ao.Status.OK
        assert plan.commands == [] and plan.stances == []
    # one pose elsewhere: go there from the stance's pose
    plan = mp.plan(nominal, [ao.Pose2(0.6, 0.0, 0.0)])
    assert plan.status is ao.Status.OK
    assert plan.final_stance.pose2.x == pytest.approx(0.6, abs=0.06)


def test_programming_errors_are_not_read_as_no_foothold(robot, ledge, monkeypatch):
    # a bug inside the foothold QP (here injected) must surface, not read as "no foothold"
    from athlete_opt import footholds

    def broken(*args, **kwargs):
        raise TypeError("a bug")

    monkeypatch.setattr(footholds, "solve_foothold", broken)
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    with pytest.raises(TypeError, match="a bug"):
        MovePlanner(robot, ledge).plan(st, line(6.0, 13), max_moves=3, max_nodes=3)
