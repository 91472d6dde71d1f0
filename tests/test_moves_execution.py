"""Move plans execute: OK atlas plans run open loop in the simulator, command by command.

Each plan is executed as ``athlete-opt simulate`` does (one ``Simulator.execute`` per command,
open loop). What is asserted comes from the simulator, not from the planner: every command
ends ``OK`` (no abort, no slip), no joint torque reached its limit (the simulator's per-tick
torque ratios), and each command leaves the feet the plan says it does (``MovePlan.stances``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import Roll, Step
from athlete_opt.moves import MovePlanner
from athlete_opt.moves.feasibility import step_duration, step_duration_bound, swing_in_reach

#: largest per-tick |tau| / limit of any leg joint accepted over a plan (1.0: saturated)
TORQUE_CAP = 0.95
#: largest distance [m] between a planned foot in contact and the simulated one
FOOT_TOLERANCE = 0.1


def problem(robot, height, distance, angle_deg, past=3.5):
    """An atlas case (as ``benchmarks/bench_moves.py`` builds it)."""
    a = math.radians(angle_deg)
    t = ao.Terrain.ledge(height=height, distance=distance, angle=a, size=(30, 24), center=(6, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    x_goal = (distance + past) / math.cos(a)
    n = int(math.ceil(x_goal / 0.5))
    return t, st, [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, n + 1)]


def execute_open_loop(robot, case):
    """Plan ``case`` and execute it; assert what the simulator saw."""
    h, d, a = case
    t, st, poses = problem(robot, h, d, a)
    plan = MovePlanner(robot, t).plan(st, poses, max_moves=40, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    sim = ao.sim.Simulator(robot, t, seed=0)
    sim.reset(st)
    legs = sim.servos.leg_slices
    for k, (c, planned) in enumerate(zip(plan.commands, plan.stances, strict=True)):
        res = sim.execute(c)
        assert res.status is ao.Status.OK, (k, c.describe(), res.status, res.message)
        ratio = float(sim.last_torque_ratio[legs].max())
        assert ratio < TORQUE_CAP, (k, c.describe(), ratio)
        assert res.slip.max() <= sim.limits.slip, (k, c.describe(), res.slip)
        # item 4: the command left the robot where the plan's stance i says
        on = planned.contacts
        err = float(np.linalg.norm(res.state.feet[on] - planned.feet[on], axis=1).max())
        assert err < FOOT_TOLERANCE, (k, c.describe(), err)
    n = np.array([math.cos(math.radians(a)), math.sin(math.radians(a))])
    assert np.all(res.state.feet[:, :2] @ n > d), "a foot is not past the edge"
    assert np.all(np.abs(res.state.feet[:, 2] - h) < 0.05), "a foot is not on the far level"
    return plan


@pytest.mark.parametrize("case", [(0.2, 3.4, 45.0), (-0.4, 3.4, 15.0)])
def test_roll_over_plans_execute_open_loop(robot, case):
    """Rolls that lift each leg over the edge in turn complete in the simulator."""
    plan = execute_open_loop(robot, case)
    assert any(e.action == "lift" for c in plan.commands for e in getattr(c, "schedule", ()))


@pytest.mark.slow
@pytest.mark.parametrize(
    "case",
    [
        (0.1, 2.8, 0.0),
        (0.3, 4.1, 0.0),
        (0.6, 4.9, 15.0),
        (-0.1, 2.8, 0.0),
        (-0.5, 5.7, 0.0),
        (0.3, 5.7, 30.0),  # was xfail: two hips touched 1.0 (its plan changed: 0.84 now)
        (0.5, 2.8, 30.0),
        (0.1, 4.1, 30.0),  # was xfail: a shift's hip yaw 0.006 rad past its limit (margin)
        (0.5, 5.7, 0.0),  # aborted: a 467 s shift crept a wheel 0.068 m (shift duration)
    ],
)
def test_climb_plans_execute_open_loop(robot, case):
    """Plans with steps and shifts (ledges met square or at 30 deg) complete in the simulator."""
    execute_open_loop(robot, case)


def test_step_swing_reach_agrees_with_the_robot(robot, flat, nominal):
    """A step the planner's swing check refuses is one the robot refuses, for a lifted foot."""
    leg = 0
    target = nominal.feet[leg] + np.array([0.5, 0.0, 0.0])
    assert swing_in_reach(robot, nominal, leg, target)
    refused = None
    for h in np.arange(0.3, 1.3, 0.05):
        st = nominal.lifted(leg, float(h))
        if not swing_in_reach(robot, st, leg, target):
            refused = st
            break
    assert refused is not None, "no lifted foot whose swing leaves the reach"
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(refused)
    res = sim.execute(Step(leg=leg, target=target))
    assert res.status is ao.Status.UNREACHABLE, (res.status, res.message)


def test_step_duration_model_agrees_with_the_robot(robot, flat, nominal):
    """The planner's step timing is the robot's: the executed step takes no longer.

    The model times the step as the robot's controller plans it (the full descent and loading
    allowance, which its duration cap is checked against); the executed step stops its descent
    at touch-down, so it takes less, but not much less (the swing's timing is the same law).
    The wheels are first steered along a roll's heading (0 rad), the prediction is made from
    the measured stance with that heading.
    """
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(nominal)
    assert sim.execute(Roll(distance=0.2, heading=0.0)).status is ao.Status.OK
    st = sim.state().to_stance()
    leg = 1
    target = st.feet[leg] + np.array([0.6, 0.2, 0.0])
    predicted = step_duration(robot, st, leg, target, 0.3, heading=0.0)
    assert predicted <= step_duration_bound(robot, st, leg, target, 0.3)
    res = sim.execute(Step(leg=leg, target=target))
    assert res.status is ao.Status.OK, res.message
    # the weight shift before the lift (at most unload_time) is not in the model
    assert res.duration <= predicted + sim.limits.unload_time, (res.duration, predicted)
    assert predicted < 1.5 * res.duration, (res.duration, predicted)
