"""Executive: force-sensor drift from the joint torques, recalibration before the refusal."""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive import Executive
from athlete_opt.executive.drift import estimated_drift, foot_forces_from_torques
from athlete_opt.executive.reactors import cspace


@pytest.fixture(scope="module")
def field():
    return ao.Terrain.flat(size=(30.0, 20.0), center=(5.0, 0.0), resolution=0.05)


def _sim(robot, terrain, faults=None):
    sim = ao.sim.Simulator(robot, terrain, seed=0, faults=faults)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain))
    return sim


def test_joint_torques_give_the_foot_forces_and_the_sensor_drift(robot, field):
    # statics of each leg: the servos' measured torques hold the contact force the simulator's
    # contact model applies (an independent computation: penalty springs on the wheel rims);
    # checked on six feet and with a leg lifted (its foot force is zero)
    drift = ao.sim.Faults(sensor_drift_rate=30.0, refuse_threshold=1e4)
    sim = _sim(robot, field, faults=drift)
    for c in (cmd.Roll(distance=0.5, heading=0.0), cmd.ShiftChassis(0.1, 0.05, 0.0)):
        assert sim.execute(c).status.success
    for state in (sim.state(), None):
        if state is None:  # leg 2 in the air, the weight on five feet
            sim.execute(cmd.Recalibrate(legs=(1,)))  # re-zeroes leg 1's sensor as well
            q = np.asarray(sim.state().q).copy()
            lifted = ao.sim.Simulator(robot, field, seed=0)
            stance = robot.stance_from_q(q, np.array([True, True, False, True, True, True]))
            lifted.reset(stance.with_foot(2, stance.feet[2] + np.array([0.0, 0.0, 0.08])))
            state = lifted.state()
        f_true = np.asarray(state.contact_forces, dtype=float)
        f_hat = foot_forces_from_torques(robot, state.q, state.tau)
        # within 60 N of a foot load of ~1400 N (the wheel touches a little off the foot frame)
        np.testing.assert_allclose(f_hat, f_true, atol=60.0)
    s = sim.state()
    est = estimated_drift(robot, s.q, s.tau, s.sensed_forces)
    assert np.max(np.abs(sim.faults.bias)) > 60.0  # the sensors did drift
    np.testing.assert_allclose(est, sim.faults.bias, atol=60.0)


def test_drifting_sensors_are_recalibrated_before_the_motors_refuse(robot, field, tmp_path):
    # legs 0 and 2 drifted by 200 and -180 N (the motors refuse past 250 N), leg 5 by 40 N:
    # after a command the executive sees the drift in the joint torques and re-zeroes the two
    # drifted legs while six feet stand (the nominal stance spares every leg)
    sim = _sim(robot, field, faults=ao.sim.Faults(sensor_drift_rate=0.0))
    ex = Executive(robot, sim, log_path=tmp_path / "p.json", plan_trajectories=False)
    ctx = ex.context
    tok = ex.db.post("route", "goto", {}, owner="operator")
    sim.faults.bias[:] = [200.0, 0.0, -180.0, 0.0, 0.0, 40.0]
    assert not sim.faults.refusing
    assert ctx.execute(cmd.ShiftChassis(0.05, 0.0, 0.0), tok.id).status.success
    assert [i for i, _ in cspace.drifted_legs(ctx)] == [0, 2]  # worst first
    cspace.maintain(ctx, tok.id)
    assert ctx.executed[-1] == cmd.Recalibrate(legs=(0, 2))
    np.testing.assert_allclose(sim.faults.bias, [0.0, 0.0, 0.0, 0.0, 0.0, 40.0])
    assert cspace.drifted_legs(ctx) == []
    # switched off, nothing is recalibrated before the refusal
    off = Executive(robot, sim, plan_trajectories=False, recalibrate_drift=None)
    sim.faults.bias[:] = [200.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    off.context.forget_state()
    assert cspace.drifted_legs(off.context) == []
    with pytest.raises(ao.errors.InvalidInput, match="recalibrate_drift"):
        Executive(robot, sim, recalibrate_drift=-1.0)


def test_feet_in_the_air_are_put_down_before_a_drifted_leg_is_lifted(robot, field, tmp_path):
    # legs 1 and 3 left in the air (as after a roll with legs lifted): the rigid model, on
    # four feet, spares leg 0 far less than with six feet down, so a refusal's recalibration
    # first puts them down, then lifts leg 0, and the plan is replanned from six feet
    from athlete_opt.stability import contact_forces

    sim = ao.sim.Simulator(robot, field, seed=0, faults=ao.sim.Faults())
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), field)
    up = np.array([0.0, 0.0, 0.06])
    st = st.with_foot(1, st.feet[1] + up).with_foot(3, st.feet[3] + up)
    st = st.with_contacts([True, False, True, False, True, True])
    sim.reset(st)
    s0 = sim.state()
    assert list(s0.contacts) == [True, False, True, False, True, True]
    q = np.asarray(s0.q, dtype=float)
    four = robot.stance_from_q(q, [False, False, True, False, True, True])
    six = robot.stance_from_q(q, [False, True, True, True, True, True])
    u4 = contact_forces(robot, four, q=q)
    u6 = contact_forces(robot, six, q=q)
    assert u6.success and (not u4.success or u4.max_utilization > u6.max_utilization)
    ex = Executive(robot, sim, log_path=tmp_path / "p.json", plan_trajectories=False)
    ctx = ex.context
    tok = ex.db.post("route", "goto", {}, owner="operator")
    assert cspace.put_down(ctx, tok.id, keep=(0,)) == (1, 3)
    assert ctx.executed == [cmd.Recalibrate(legs=(1, 3))]
    assert sim.state().contacts.all()
    assert cspace.put_down(ctx, tok.id, keep=(0,)) == ()  # nothing left in the air
