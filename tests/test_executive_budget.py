"""The executive's run-wide counted move-planning budget (``move_budget``, ``move_nodes``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.executive import Executive
from athlete_opt.executive.settings import DEFAULT_MOVE_BUDGET


def _ledge_run(robot, **kw):
    scene = scenarios.ledge(height=0.5, distance=3.0)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=0)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    ex = Executive(robot, sim, plan_trajectories=False, **kw)
    return sim, scene, ex.run(scene.goal_xy, satellite=scene.satellite)


def test_a_spent_move_budget_stops_the_run_at_the_same_plan(robot):
    # a 0.5 m ledge 3 m ahead: the wheels cannot roll up it, so the move planner must search
    # (a step is an expansion's child); one expansion for the whole run is not enough
    sim, scene, out = _ledge_run(robot, move_budget=1)
    assert out.status is ao.Status.TIMEOUT, out.message
    assert "move_budget=1" in out.message
    b = out.budget
    assert b["move_budget"] == 1 and b["move_nodes"] == 150
    assert b["move_expansions"] == 1  # the first plan got what was left, then the run stopped
    assert b["move_plans"] >= 1
    # the robot is not on top: some foot is still below the ledge's top (z = 0.5 m), the
    # chassis short of the goal
    assert np.any(sim.state().feet[:, 2] < 0.25)
    assert np.linalg.norm(np.asarray(sim.state().q[:2]) - scene.goal_xy) > 0.5
    json.dumps(out.summary())
    assert out.summary()["budget"] == b
    # counted, not timed: the same run stops after the same commands
    _, _, again = _ledge_run(robot, move_budget=1)
    assert again.budget == b
    assert [c.describe() for c in again.commands] == [c.describe() for c in out.commands]


def test_budget_settings_are_checked(robot):
    scene = scenarios.ledge(height=0.5, distance=3.0)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=0)
    ex = Executive(robot, sim, plan_trajectories=False)
    assert ex.move_budget == DEFAULT_MOVE_BUDGET and ex.move_nodes == 150
    assert Executive(robot, sim, move_budget=None).move_budget is None
    for bad in (0, -5, 2.5, True, "100"):
        with pytest.raises(ao.errors.InvalidInput, match="move_budget"):
            Executive(robot, sim, move_budget=bad)
        with pytest.raises(ao.errors.InvalidInput, match="move_nodes"):
            Executive(robot, sim, move_nodes=bad)
