"""Move plans execute: OK atlas plans run open loop in the simulator, command by command."""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.moves import MovePlanner


def problem(robot, height, distance, angle_deg, past=3.5):
    a = math.radians(angle_deg)
    t = ao.Terrain.ledge(height=height, distance=distance, angle=a, size=(30, 24), center=(6, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    x_goal = (distance + past) / math.cos(a)
    n = int(math.ceil(x_goal / 0.5))
    return t, st, [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, n + 1)]


@pytest.mark.slow
@pytest.mark.parametrize("case", [(-0.3, 4.1, 15.0), (0.3, 3.4, 0.0)])
def test_ok_plan_executes_open_loop(robot, case):
    h, d, a = case
    t, st, poses = problem(robot, h, d, a)
    plan = MovePlanner(robot, t).plan(st, poses, max_moves=40, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    sim = ao.sim.Simulator(robot, t, seed=0)
    sim.reset(st)
    for k, (c, planned) in enumerate(zip(plan.commands, plan.stances, strict=True)):
        res = sim.execute(c)
        assert res.status.success, (k, c.describe(), res.status, res.message)
        # the robot is where the plan said (the feet within a few centimetres)
        err = float(np.abs(res.state.feet[:, :2] - planned.feet[:, :2]).max())
        assert err < 0.1, (k, c.describe(), err)
    n = np.array([math.cos(math.radians(a)), math.sin(math.radians(a))])
    assert np.all(res.state.feet[:, :2] @ n > d)
