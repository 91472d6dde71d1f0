"""Executive: the next command is re-checked against the measured stance before it is sent.

A chassis shift planned from a predicted stance is flown from the measured one; a few
centimetres between the two can put a planted leg past its reach or limits on a long shift.
The C-space reactor's consistency check must see it before the command goes out (a replan,
cause ``state_changed``), and the simulator confirms the shift would fail from there.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive import Executive
from athlete_opt.executive.reactors import cspace


@pytest.fixture(scope="module")
def flat():
    return ao.Terrain.flat(size=(20.0, 16.0), resolution=0.05)


def test_a_shift_the_measured_stance_cannot_fly_is_caught_before_it_is_sent(robot, flat):
    planned = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat)
    # the robot stands 6 cm further forward than the plan predicted (feet where they are)
    off = np.array([0.06, 0.0, 0.0])
    measured = planned.with_chassis(
        pin.SE3(planned.chassis.rotation, planned.chassis.translation + off)
    )
    # a forward shift near the longest the planned stance allows: 1.10 m flies from the plan's
    # stance and not from the measured one (the front leg's reach; measured in the simulator)
    shift = cmd.ShiftChassis(1.10, 0.0, 0.0)
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(planned)
    assert sim.execute(shift).status.success
    sim.reset(measured)
    refused = sim.execute(shift)
    assert not refused.status.success, refused.status
    # the executive's check on the measured stance sees it before sending
    sim.reset(measured)
    ex = Executive(robot, sim, plan_trajectories=False)
    why = cspace.inconsistent(ex.context, planned, shift, None, 1)
    assert "cannot be flown from the measured stance" in why, why
    assert "leg 0" in why
    # and lets a shift the measured stance can fly go (the drift alone is no reason)
    assert cspace.inconsistent(ex.context, planned, cmd.ShiftChassis(0.5, 0.0, 0.0), None, 1) == ""
    sim.reset(measured)
    assert sim.execute(cmd.ShiftChassis(0.5, 0.0, 0.0)).status.success
