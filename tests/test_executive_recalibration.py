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
    # a sensor re-zeroed within the last few commands is not lifted again, whatever it reads
    sim.faults.bias[:] = [200.0, 0.0, 0.0, 0.0, 0.0, 200.0]
    assert ctx.execute(cmd.ShiftChassis(-0.05, 0.0, 0.0), tok.id).status.success
    assert [i for i, _ in cspace.drifted_legs(ctx)] == [5]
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


#: Base camp seed 4 (120 m, session-7 code) when the motors refused every command at x = 61 m
#: for leg 0's drifted force sensor: legs 1 and 3 a few cm in the air, the weight on four feet.
# fmt: off
SEED4_Q = [
    61.272635, -11.590605, 2.136767, 0.004195, -0.008783, 0.164187, 0.986381, -0.109340,
    -0.563643, 1.872973, 0.913149, 0.163174, -0.205225, -7.519393, -0.532725, -0.596655,
    1.876611, 1.550064, 0.019229, -0.281302, -29.244826, -0.637405, -0.469756, 2.476808,
    -0.912569, -0.283517, -0.331648, 49.667014, 0.465216, -0.677084, 2.437185, -1.664510,
    0.031741, -0.186176, 52.158759, -0.938731, -0.584420, 2.240491, -2.022160, 0.056437,
    -0.069567, 53.564882, 0.185997, 0.514661, 2.679029, -0.122770, -1.464690, -0.106456,
    -5.004541,
]
# fmt: on
SEED4_CONTACTS = [True, False, True, False, True, True]


def test_seed4_refusal_the_rigid_model_and_the_simulator_agree_on_four_feet(robot):
    # the rule stopped the run: the rigid model needs 2.85 x an effort limit to lift leg 0
    # from this four-foot stance. The simulator, placed in the same stance on the same
    # terrain, agrees: its standing torques need at most 0.1 more than the best distribution, and
    # lifting leg 0 saturates a joint and aborts. With legs 1 and 3 put down the model spares
    # leg 0 (< 1): the prediction was right, the stance it was asked about was the wrong one
    from athlete_opt import scenarios
    from athlete_opt.executive.context import utilization
    from athlete_opt.stability import contact_forces

    terrain = scenarios.base_camp(seed=4, distance=120.0).terrain
    q = np.array(SEED4_Q)
    q[3:7] /= np.linalg.norm(q[3:7])
    stance = robot.stance_from_q(q, SEED4_CONTACTS)
    lifted = stance.with_contacts([c and i != 0 for i, c in enumerate(SEED4_CONTACTS)])
    model = contact_forces(robot, lifted, q=q)
    assert model.status is ao.Status.TORQUE_LIMIT and model.max_utilization > 2.0
    sim = ao.sim.Simulator(robot, terrain, seed=4)
    standing = sim.reset(stance)
    assert list(standing.contacts) == SEED4_CONTACTS
    best = contact_forces(robot, stance, q=np.asarray(standing.q))
    joints = np.concatenate([robot.v_indices(i) for i in range(6)])  # the 36 leg joints
    u_sim = float(utilization(robot, np.asarray(standing.tau))[joints].max())
    # no distribution holds the stance with less than the best one; the onboard one is near it
    assert best.max_utilization - 0.02 <= u_sim <= best.max_utilization + 0.1
    res = sim.execute(cmd.Recalibrate(legs=(0,)))
    assert res.status is ao.Status.TORQUE_LIMIT, res.message
    # with every foot down (the put-down the executive now sends first), leg 0 is spared
    down = sim.execute(cmd.Recalibrate(legs=(1, 3)))
    assert down.status.success and down.state.contacts.all()
    six = robot.stance_from_q(np.asarray(down.state.q), [False] + [True] * 5)
    assert contact_forces(robot, six, q=np.asarray(down.state.q)).max_utilization < 1.0
