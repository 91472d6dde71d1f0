"""The onboard controllers' fast paths give the answers of the library's own routines.

The controllers' per-leg IK runs on Python floats (``leg_ik_floats``); it must be the closed form
of :meth:`AthleteModel.leg_ik_batch` (and :meth:`AthleteModel.leg_ik`) for any chassis pose,
target and heading, in reach or not. The weight-distribution feedback runs at 25 Hz (it ran at
50 Hz): a command's outcome must stay that of the 50 Hz loop (same status, feet and chassis
within millimetres, torque ratios and foot loads within a few per cent).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from athlete_opt.commands import ShiftChassis, Step
from athlete_opt.errors import Unreachable
from athlete_opt.sim import Simulator
from athlete_opt.sim.controllers import LoadDistributor
from athlete_opt.sim.controllers.common import leg_ik_floats
from athlete_opt.status import Status


def test_float_ik_is_the_batch_ik(robot, nominal):
    rng = np.random.default_rng(11)
    n_ok = 0
    for k in range(300):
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
    assert 25 < n_ok < 275  # both verdicts were exercised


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


class _Feedback50Hz(LoadDistributor):
    """The weight-distribution feedback at its earlier rate (50 Hz), for the comparison."""

    update_period = 0.02


def _run(robot, flat, nominal, cmd, distributor=None):
    import athlete_opt.sim.simulator as simulator_module

    if distributor is None:
        sim = Simulator(robot, flat, seed=0)
    else:  # the same simulator with the earlier feedback rate
        keep = simulator_module.LoadDistributor
        simulator_module.LoadDistributor = distributor
        try:
            sim = Simulator(robot, flat, seed=0)
        finally:
            simulator_module.LoadDistributor = keep
    sim.reset(nominal)
    return sim, sim.execute(cmd)


@pytest.mark.parametrize("which", ["step", "shift"])
def test_feedback_at_25_hz_gives_the_50_hz_answers(robot, flat, nominal, which):
    # the weight-distribution feedback runs at 25 Hz (it ran at 50 Hz): its own time constants
    # (0.2 s) are kept, so the outcome of a command is the same within a few mm / a few %
    if which == "step":
        cmd = Step(0, nominal.feet[0] + np.array([0.3, 0.2, 0.0]))
    else:
        cmd = ShiftChassis(0.1, 0.05, 0.0)
    sim_new, new = _run(robot, flat, nominal, cmd)
    sim_old, old = _run(robot, flat, nominal, cmd, _Feedback50Hz)
    assert sim_new.loads.period == 4 and sim_old.loads.period == 2
    assert new.status is old.status is Status.OK
    np.testing.assert_allclose(new.state.feet, old.state.feet, atol=5e-3)
    np.testing.assert_allclose(new.state.q[:3], old.state.q[:3], atol=3e-3)
    assert new.max_torque_ratio == pytest.approx(old.max_torque_ratio, rel=0.03)
    # the loads the feet end with (what the planners' force checks assume) agree too
    fz_new, fz_old = new.state.contact_forces[:, 2], old.state.contact_forces[:, 2]
    assert fz_new.sum() == pytest.approx(sim_new.weight, rel=0.01)
    np.testing.assert_allclose(fz_new, fz_old, atol=0.03 * sim_new.weight / 6)
    assert abs(new.duration - old.duration) <= 0.1
