"""The onboard controllers' fast paths give the answers of the library's own routines.

The controllers' per-leg IK runs on Python floats (``leg_ik_floats``); it must be the closed form
of :meth:`AthleteModel.leg_ik_batch` (and :meth:`AthleteModel.leg_ik`) for any chassis pose,
target and heading, in reach or not.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from athlete_opt.errors import Unreachable
from athlete_opt.sim.controllers.common import leg_ik_floats


def test_float_ik_is_the_batch_ik(robot, nominal):
    rng = np.random.default_rng(11)
    n_ok = 0
    for k in range(600):
        leg = k % 6
        rot = pin.rpy.rpyToMatrix(*(rng.normal(size=3) * [0.1, 0.1, 2.0]))
        chassis = pin.SE3(rot, nominal.chassis.translation + rng.normal(size=3) * 0.1)
        tgt = nominal.feet[leg] + rng.normal(size=3) * [0.4, 0.4, 0.3]
        heading = float(rng.uniform(-4.0, 4.0))
        q, miss, ok = robot.leg_ik_batch(leg, chassis, tgt[None], heading=heading)
        qf, missf, okf = leg_ik_floats(robot, leg, chassis, tgt.tolist(), heading)
        assert okf == bool(ok[0])
        assert missf == pytest.approx(float(miss[0]), abs=1e-12)
        np.testing.assert_allclose(qf, q[0], rtol=0.0, atol=1e-12)
        n_ok += okf
        if okf:  # and the single-target public IK, where it has an answer
            np.testing.assert_allclose(
                qf, robot.leg_ik(leg, chassis, tgt, heading=heading), rtol=0.0, atol=1e-12
            )
        else:
            with pytest.raises(Unreachable):
                robot.leg_ik(leg, chassis, tgt, heading=heading)
    assert 50 < n_ok < 550  # both verdicts were exercised


def test_float_ik_puts_the_foot_on_the_target(robot, nominal):
    # independent of either IK: forward kinematics of the answer reaches the target
    chassis = nominal.chassis
    for leg in range(6):
        tgt = nominal.feet[leg] + np.array([0.05, -0.03, 0.04])
        qf, miss, ok = leg_ik_floats(robot, leg, chassis, tgt.tolist(), 0.3)
        assert ok and miss == 0.0
        q = nominal.q.copy()
        q[robot.q_indices(leg)] = qf
        np.testing.assert_allclose(robot.foot_positions(q)[leg], tgt, atol=1e-9)
