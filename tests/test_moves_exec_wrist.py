"""A step whose path wraps a wrist joint: the planner refuses what the robot refuses.

The robot's step controller holds the heading the wheel has when the step starts (its
measured rolling direction) through lift, swing and descent, each sample's wrist the solution
nearer the start. A wheel whose knee roll stands near +-pi (the other wrist solution of an
ordinary heading: a measured stance can hold either) has little room: a swing that turns the
hip yaw the wrong way takes the knee roll past its limit, the IK gives it back at the other
end of its range, and the path jumps ~2 pi between two samples -- the robot refuses the step
(base camp: "a 6.2 rad jump between two samples"; since the onboard IK chooses the wrist by
the servos' travel, ``geometry.joint_travel``, it takes the other wrist there instead). The
planner's step check must see the same: it checks the heading the stance's own joint
angles give the wheel (``moves.feasibility.wheel_heading``) and refuses a path that wraps
(``moves.feasibility.wrist_wraps``). The facts are asserted on the simulator's own answer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import Step
from athlete_opt.moves.feasibility import (
    MAX_STEP_DURATION,
    _flip_wrist,
    step_duration_bound,
    step_lift_height,
    swing_in_reach,
    wheel_heading,
    wrist_wraps,
)

LEG = 0
#: the front foot moved 0.2 m to the left: the hip yaw turns by ~0.1 rad
OFFSET = np.array([0.0, 0.2, 0.0])


@pytest.fixture(scope="module")
def turned(robot, nominal):
    """The nominal stance with leg 0's wheel on its other wrist solution, steered 10 deg.

    The same fork axis and foot, the wheel's rolling direction at 190 deg (knee roll ~2.97
    rad, 0.18 rad from its limit): the stance a roll at 10 deg can leave a wheel in.
    """
    q = nominal.q.copy()
    foot = nominal.feet[LEG][None]
    ql, _, ok = robot.leg_ik_batch(LEG, nominal.chassis, foot, heading=math.radians(10.0))
    assert ok[0]
    q[robot.q_indices(LEG)] = _flip_wrist(ql)[0]
    st = ao.Stance(
        nominal.chassis, nominal.feet, nominal.contacts, q, robot.com(q), nominal.normals, robot
    )
    assert np.allclose(st.feet, nominal.feet, atol=1e-6)  # the flip keeps the foot
    return st


def test_wheel_heading_is_the_forks_rolling_direction(robot, nominal, turned):
    """The heading of the stance's wheel is read from its joint angles (radial, or turned)."""
    assert abs(wheel_heading(robot, nominal, LEG)) < 1e-6  # leg 0 points along +x
    h = wheel_heading(robot, turned, LEG)
    assert abs(math.remainder(h - math.radians(190.0), 2 * math.pi)) < 1e-6


def test_planner_and_robot_agree_on_the_turned_wheels_step(robot, flat, turned):
    """From the turned wheel the planner's model and the robot give the same answer.

    The onboard IK picks the wrist the servos turn less to (``geometry.joint_travel``: a +-pi
    joint's servo cannot wrap), so from a knee roll near +-pi it takes the other wrist rather
    than carrying the joint past its limit: the path does not wrap, the planner plans the step
    and the robot flies it. (With the choice by wrapped angle both refused it.)
    """
    target = turned.feet[LEG] + OFFSET
    assert swing_in_reach(robot, turned, LEG, target)
    own = wheel_heading(robot, turned, LEG)
    wraps = wrist_wraps(robot, turned, LEG, target, 0.3, [own])
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(turned)
    res = sim.execute(Step(leg=LEG, target=target))
    refused = (not res.status.success) and "jump between two samples" in res.message
    assert wraps == refused, (wraps, res.status, res.message)
    assert not wraps
    assert step_duration_bound(robot, turned, LEG, target) <= MAX_STEP_DURATION
    assert res.status is ao.Status.OK, res.message
    assert np.linalg.norm(res.state.feet[LEG] - target) < 0.05


def test_the_same_step_from_the_radial_wheel_is_planned_and_flown(robot, flat, nominal):
    """The counter-case: the wheel on its ordinary wrist, the same step passes and executes."""
    target = nominal.feet[LEG] + OFFSET
    assert not wrist_wraps(robot, nominal, LEG, target, 0.3, [wheel_heading(robot, nominal, 0)])
    assert step_duration_bound(robot, nominal, LEG, target) <= MAX_STEP_DURATION
    assert step_lift_height(robot, nominal, LEG, target) == 0.3
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(nominal)
    res = sim.execute(Step(leg=LEG, target=target))
    assert res.status is ao.Status.OK, res.message
    assert np.linalg.norm(res.state.feet[LEG] - target) < 0.05
