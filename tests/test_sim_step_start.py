"""A step's start does not drag the foot: it leaves the ground where it stood.

The simulator counts a wheel's slide (its material point's tangential speed while the contact
is at the friction cone, integrated) whatever the controller thinks; these tests read that
count (``ExecutionResult.slip``) and the telemetry, not the controller's state. Before the
step controller let the locked wheel's servo go with the load and held the lifting foot over
where it stood until clear, the ledge atlas' -0.2 m drop at 2.8 m, 30 deg aborted at command 11
(``STEP leg 0``) with wheel 0 slid 0.038 m: 0.021 m while unloading (the wheel's wind-up under
a shrinking friction cone), 0.017 m in the lift's first 0.3 s (the leg springing to its
reference as the weight-distribution controller's correction faded).
"""

from __future__ import annotations

import math

import numpy as np

import athlete_opt as ao
from athlete_opt.commands import Recalibrate, Step
from athlete_opt.moves import MovePlanner

#: largest slide [m] of a stepping wheel over its command (the monitor aborts at 0.03 m)
STEP_SLIDE = 0.01


def _ledge_case(robot, height: float, distance: float, angle_deg: float):
    a = math.radians(angle_deg)
    t = ao.Terrain.ledge(height=height, distance=distance, angle=a, size=(30, 24), center=(6, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    x_goal = (distance + 3.5) / math.cos(a)
    n = int(math.ceil(x_goal / 0.5))
    return t, st, [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, n + 1)]


def test_ledge_steps_leave_the_ground_without_dragging(robot):
    """Every step of the -0.2 m / 2.8 m / 30 deg plan: the stepping wheel slides < 1 cm."""
    t, st, poses = _ledge_case(robot, -0.2, 2.8, 30.0)
    plan = MovePlanner(robot, t).plan(st, poses, max_moves=40, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    sim = ao.sim.Simulator(robot, t, seed=0)
    sim.reset(st)
    steps = 0
    for k, c in enumerate(plan.commands):
        res = sim.execute(c)
        assert res.status is ao.Status.OK, (k, c.describe(), res.status, res.message)
        if isinstance(c, Step):
            steps += 1
            assert res.slip[c.leg] < STEP_SLIDE, (k, c.describe(), res.slip)
            # the foot left the ground and came back (telemetry: contact flags)
            air = ~res.telemetry.contacts[:, c.leg]
            assert air.any() and not air[-1], (k, c.describe())
    assert steps >= 5
    assert np.all(np.abs(res.state.feet[:, 2] + 0.2) < 0.05), "a foot is not on the far level"


def test_recalibration_lift_leaves_the_ground_without_dragging(robot, flat):
    """A loaded foot lifted 10 cm from the nominal stance leaves the ground where it stood."""
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat)
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(st)
    res = sim.execute(Recalibrate(legs=(0,)))
    assert res.status is ao.Status.OK, res.message
    assert res.slip[0] < STEP_SLIDE, res.slip
    tel = res.telemetry
    off = np.flatnonzero(~tel.contacts[:, 0])
    assert len(off) > 0, "the foot never left the ground"
    # until lift-off the foot frame stays within 1 cm of where it stood (horizontally)
    drift = np.linalg.norm(tel.feet[: off[0] + 1, 0, :2] - tel.feet[0, 0, :2], axis=1)
    assert drift.max() < 0.01, drift.max()
