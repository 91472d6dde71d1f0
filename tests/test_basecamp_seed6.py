"""Base camp seed 6: a step whose wrist path the robot's own IK wrapped round its limit.

The fixture (``tests/data/basecamp_seed6_jump.json`` and its terrain, captured on main af2ede0
by ``tests/data/make_basecamp_command_fixtures.py 6 jump``) is the robot on the rim of a 10 m
crater near (52, 13) m, before a step of leg 4 that the planner found within the joint limits
(the leg IK from the measured chassis, any wheel orientation) and that the robot's step
controller refused at its start (``UNREACHABLE``: leg 4's knee roll jumps ~2 pi between two
samples of its path). On main that step, and five more of the same leg from the same place,
were refused in turn: the move planner excludes only the step that failed, the robot refused
every one, the chassis and route levels replanned round the rim, and the run ended 68.9 m
short of the camp.

The cause is the one of seed 8 (``tests/test_basecamp_seed8.py``): the controllers' leg IK
keeps, of the two wrist solutions of each path sample (the wheel one way or the other round
its fork), the one nearer the servo references, and it measured "nearer" by the wrapped angle.
A sample past the knee roll's +-pi limit then came back at the other end of its range, 1.27
rad away wrapped but ~2 pi - 1.27 away by the joint's travel, and the path jumped. Measured by
the travel the servos make (unwrapped only where the limits allow) the other solution is the
nearer one, and the path stays within the limits and continuous.

The facts are checked with the robot model's forward kinematics (Pinocchio) and the test's own
arithmetic, not through the controller's IK choice.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_basecamp_seed8 import load_case

from athlete_opt import commands as cmd
from athlete_opt.sim.controllers.step import StepController


@pytest.fixture(scope="module")
def case(robot):
    return load_case(robot, "basecamp_seed6_jump")


def test_seed6_the_step_is_within_reach_and_the_robot_refused_it_on_main(robot, case):
    d, sim, c = case
    assert isinstance(c, cmd.Step)
    assert "jump between two samples" in d["why"]
    q = np.array(d["q"])
    chassis = pin.XYZQUATToSE3(q[:7])
    # the planner's fact: the target is in reach within the URDF limits from the chassis
    _, _, ok = robot.leg_ik_batch(c.leg, chassis, np.asarray(c.target)[None, :])
    assert bool(ok[0])


def test_seed6_the_step_path_stays_within_the_limits_without_a_wrap(robot, case):
    d, sim, c = case
    lim = sim.limits
    ctrl = StepController(c.leg, c.target, c.lift_height, lim.settle, lim.touch_force)
    assert ctrl.start(sim) is None
    q = np.asarray(sim.state().q, dtype=float)
    lo, hi = robot.leg_limits(c.leg)
    idx = robot.q_indices(c.leg)
    path = np.vstack([ctrl.q_lift, ctrl.q_swing])
    assert np.all(path >= lo - 1e-9) and np.all(path <= hi + 1e-9)
    # no joint turns by pi or more between two samples (main: ~2 pi on the knee roll)
    assert float(np.max(np.abs(np.diff(path, axis=0)))) < np.pi
    # each sample puts the wheel's contact on its point of the lift / swing (the path's
    # own points: the lift straight up from the foot, then across at the apex height)
    foot = robot.foot_position(q, c.leg)
    top = max(foot[2], float(c.target[2])) + c.lift_height
    pts = np.vstack(
        [
            np.linspace(foot, [foot[0], foot[1], top], len(ctrl.q_lift)),
            np.linspace(
                [foot[0], foot[1], top], [c.target[0], c.target[1], top], len(ctrl.q_swing)
            ),
        ]
    )
    for qs, p in zip(path, pts, strict=True):
        qq = q.copy()
        qq[idx] = qs
        assert np.linalg.norm(robot.foot_position(qq, c.leg) - p) < 0.01
