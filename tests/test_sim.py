"""The simulator: physics facts checked independently of the code under test.

Each test states the physical fact it checks (free fall at g, force balance, no creep, ...);
expected values come from Newton's laws, the robot's geometry or the command, never from a run
of the simulator itself.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.commands import (
    JointMove,
    LegEvent,
    Recalibrate,
    Roll,
    Rotate,
    ShiftChassis,
    Step,
)
from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.sim import (
    Cameras,
    ContactParams,
    ExecutionResult,
    Faults,
    Limits,
    RealityGap,
    ServoGains,
    Simulator,
)
from athlete_opt.status import Status

G = 9.81


@pytest.fixture(scope="module")
def sim(robot, flat):
    return Simulator(robot, flat, seed=0)


@pytest.fixture(scope="module")
def ramp10():
    return ao.Terrain.ramp(math.radians(10.0), start=-15.0)


def _lift_path(robot, stance, leg, dz, n=11):
    """Joint samples lifting ``leg``'s foot straight up by ``dz`` (smoothstep in height)."""
    s = np.linspace(0.0, 1.0, n)
    pts = stance.feet[leg] + np.outer(s * s * (3 - 2 * s), [0.0, 0.0, dz])
    q, _, ok = robot.leg_ik_batch(leg, stance.chassis, pts)
    assert ok.all()
    return q


def _step_move(robot, stance, leg, target, lift=0.25, n=12):
    """A planned step built from IK: lift straight up, move over, put down (JointMove)."""
    p0 = np.asarray(stance.feet[leg], dtype=float)
    top = max(p0[2], target[2]) + lift
    way = [p0, [p0[0], p0[1], top], [target[0], target[1], top], target]
    pts = np.concatenate([np.linspace(way[k], way[k + 1], n) for k in range(3)])
    q, _, ok = robot.leg_ik_batch(leg, stance.chassis, pts)
    assert ok.all()
    t = np.concatenate([k * 3.0 + 3.0 * np.linspace(0, 1, n) ** 1 for k in range(3)])
    keep = np.concatenate([[True], np.diff(t) > 1e-9])
    return JointMove((leg,), t[keep], q[keep], label=f"step leg {leg}")


# ------------------------------------------------------------------------------ physics


def test_free_fall_accelerates_at_g(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0)
    high = ao.Stance.from_feet(
        robot,
        pin.SE3(nominal.chassis.rotation, nominal.chassis.translation + [0, 0, 6.0]),
        nominal.feet + [0, 0, 6.0],
    )
    sim.reset(high)
    res = sim.hold(0.6)
    tel = res.telemetry
    assert not tel.contacts.any()
    # centre of mass: z(t) = z0 + v0 t - g t^2 / 2 exactly (gravity is the only external force)
    coef = np.polyfit(tel.t, tel.com[:, 2], 2)
    assert 2.0 * coef[0] == pytest.approx(-G, abs=1e-3)
    assert np.allclose(tel.com[:, :2], tel.com[0, :2], atol=1e-6)
    assert res.state.contact_forces.sum() == 0.0


def test_standing_five_seconds(sim, robot, nominal):
    s0 = sim.reset(nominal)
    res = sim.hold(5.0)
    assert res.status is Status.OK
    assert res.duration == pytest.approx(5.0)
    drift = np.linalg.norm(res.state.base.translation - s0.base.translation)
    assert drift < 0.01
    # stiction: the chassis does not creep at all once settled (last 2 s)
    late = res.telemetry.base_xyz[res.telemetry.t > res.telemetry.t[-1] - 2.0]
    assert np.ptp(late, axis=0).max() < 1e-4
    tau = res.telemetry.tau[:, 6:]
    assert np.all(np.abs(tau) <= robot.effort_limit[6:] + 1e-6)
    assert res.max_torque_ratio < 1.0
    # the ground carries the weight: sum of the normal forces = m g, horizontal sum = 0
    f = res.state.contact_forces
    assert f[:, 2].sum() == pytest.approx(robot.mass * G, rel=1e-3)
    assert np.abs(f[:, :2].sum(axis=0)).max() < 1.0
    assert res.state.contacts.all()
    # and the joint torques are those of static equilibrium: tau = g(q) - sum J_i^T f_i
    q = res.state.q
    expect = robot.gravity(q)
    for i in range(6):
        expect -= robot.foot_jacobian(q, i).T @ f[i]
    # (leg joints: the foot frame is on the fork; the wheel joints carry the rim's lever r f_t,
    # which the fork-fixed foot Jacobian does not see)
    legs = np.concatenate([robot.v_indices(i) for i in range(6)])
    assert np.abs(res.state.tau[legs] - expect[legs]).max() < 0.02 * robot.effort_limit.max()
    wheels = [robot.wheel_v_index(i) for i in range(6)]
    f_t = np.linalg.norm(f[:, :2], axis=1)
    assert np.all(np.abs(res.state.tau[wheels]) <= robot.leg.wheel_radius * f_t * 1.05 + 1.0)


def _best_utilisation(robot, state, contacts=None):
    """Largest joint utilisation of the best force distribution (stability.contact_forces)."""
    stance = robot.stance_from_q(state.q, state.contacts if contacts is None else contacts)
    fr = ao.stability.contact_forces(robot, stance, mu=0.5)
    assert fr.status is Status.OK
    return fr.max_utilization


def _settled_ratio(res, robot, last=0.5):
    """Largest |tau| / limit over the last ``last`` seconds of a result's telemetry."""
    tel = res.telemetry
    late = tel.t > tel.t[-1] - last
    return float(np.max(np.abs(tel.tau[late, 6:]) / robot.effort_limit[6:]))


@pytest.mark.parametrize("lifted", [None, 0])
def test_legs_share_the_load_as_the_best_distribution(robot, flat, nominal, lifted):
    stance = nominal if lifted is None else nominal.lifted(lifted, 0.3)
    best = Simulator(robot, flat, seed=0)
    best.reset(stance)
    res = best.hold(2.0)
    assert res.status is Status.OK
    # statics: the measured joint torques are those of a force distribution whose largest
    # utilisation is within 5 % of the optimum of the same (measured) stance ...
    opt = _best_utilisation(robot, res.state)
    assert _settled_ratio(res, robot) <= 1.05 * opt
    assert res.state.contacts.sum() == (6 if lifted is None else 5)
    # ... while stiff PD servos alone share it as springs do, well above the optimum
    pd = Simulator(robot, flat, seed=0, limits=Limits(load_distribution=False))
    pd.reset(stance)
    res_pd = pd.hold(2.0)
    assert _settled_ratio(res_pd, robot) >= 1.15 * _best_utilisation(robot, res_pd.state)


def test_step_shifts_the_weight_off_the_foot_before_lifting(sim, robot, nominal):
    sim.reset(nominal)
    target = nominal.feet[0] + np.array([0.3, 0.2, 0.0])
    res = sim.execute(Step(0, target))
    assert res.status is Status.OK, res.message
    assert any("unloaded" in e for _, e in res.events)
    tel = res.telemetry
    z0 = tel.feet[0, 0, 2]
    up = int(np.argmax(tel.feet[:, 0, 2] > z0 + 0.01))  # first sample 1 cm up
    assert up > 0
    # the foot was unloaded before it left the ground: its load just before lift-off was
    # below the unload force, not its ~1/6 share of the weight (~1390 N)
    assert tel.contact_forces[up - 1, 0, 2] < sim.limits.unload_force + 50.0
    # the other five feet carried the weight meanwhile, and no joint needed much more than the
    # best five-foot distribution while the foot was in the air
    apex = int(np.argmax(tel.feet[:, 0, 2]))
    five = np.ones(6, bool)
    five[0] = False
    stance5 = robot.stance_from_q(tel.q[apex], five)
    opt5 = ao.stability.contact_forces(robot, stance5, mu=0.5).max_utilization
    assert res.max_torque_ratio <= 1.1 * opt5
    assert tel.contact_forces[apex, 1:, 2].sum() == pytest.approx(robot.mass * G, rel=0.02)


def test_joint_sag_is_torque_over_stiffness(sim, robot, flat, nominal):
    gains = ServoGains()
    j = robot.v_indices(0)[1] - 6  # hip pitch of leg 0
    # pure PD servos: a joint carrying tau settles tau / kp short of its reference
    pd = Simulator(robot, flat, seed=0, limits=Limits(load_distribution=False))
    pd.reset(nominal)
    st = pd.hold(0.5).state
    np.testing.assert_array_equal(pd.tau_ff, 0.0)
    sag = pd.q_ref[j] - st.q[7 + j]
    assert sag == pytest.approx(st.tau[6 + j] / gains.kp_leg, rel=0.05)
    assert abs(sag) > 1e-3  # the achieved pose differs from the planned one
    # with the weight-distribution feedforward only the torque *not* fed forward sags
    sim.reset(nominal)
    st = sim.hold(0.5).state
    sag = sim.q_ref[j] - st.q[7 + j]
    rest = st.tau[6 + j] - sim.tau_ff[j]
    assert sag == pytest.approx(rest / gains.kp_leg, abs=2e-5)
    assert abs(sag) < 0.5 * abs(st.tau[6 + j]) / gains.kp_leg  # the feedforward carries the load


def test_planned_step_joint_move(sim, robot, nominal):
    sim.reset(nominal)
    start = sim.state().to_stance()
    target = nominal.feet[1] + np.array([0.25, 0.15, 0.0])
    res = sim.execute(_step_move(robot, start, 1, target))
    assert res.status is Status.OK, res.message
    assert np.linalg.norm(res.state.feet[1] - target) < 0.03
    assert res.state.contacts.all()
    assert res.state.tilt < math.radians(3.0)
    assert res.duration >= 9.0  # the JointMove's own 9 s (+ settle): executed, not copied


def test_step_command_touch_down(sim, nominal):
    sim.reset(nominal)
    target = nominal.feet[0] + np.array([0.3, 0.2, 0.0])
    res = sim.execute(Step(0, target, lift_height=0.25))
    assert res.status is Status.OK, res.message
    assert np.linalg.norm(res.state.feet[0] - target) < 0.03
    assert res.state.tilt < math.radians(3.0)
    assert any("touch-down" in e for _, e in res.events)
    # the foot was really lifted (telemetry), and carries load again at the end
    assert res.telemetry.feet[:, 0, 2].max() > 0.2
    assert res.state.contact_forces[0, 2] > 0.5 * ao.AthleteModel.load().mass * G / 6


def test_planned_step_from_trajectory_planner(robot, flat, nominal):
    traj = pytest.importorskip("athlete_opt.trajectory")
    if not hasattr(traj, "plan_step"):
        pytest.skip("athlete_opt.trajectory.plan_step not available yet")
    sim = Simulator(robot, flat, seed=0)
    sim.reset(nominal)
    target = nominal.feet[2] + np.array([0.2, 0.1, 0.0])
    plan = traj.plan_step(robot, sim.state().to_stance(), 2, target, flat)
    res = sim.execute(plan.as_command())
    assert res.status is Status.OK, res.message
    assert np.linalg.norm(res.state.feet[2] - target) < 0.03
    assert res.state.tilt < math.radians(3.0)


def test_joint_move_hermite_and_transition(sim, robot, nominal):
    sim.reset(nominal.lifted(0, 0.3))  # leg 0 in the air: its joints move freely
    q0 = sim.q_ref[robot.v_indices(0) - 6]
    t = np.linspace(0.0, 6.0, 7)
    w = math.pi / 6.0
    amp = np.zeros(6)
    amp[0] = 0.25  # hip yaw swings 0.25 rad
    q = q0 + np.outer(np.sin(w * t), amp)
    v = np.outer(w * np.cos(w * t), amp)
    res = sim.execute(JointMove((0,), t, q, v))
    assert res.status is Status.OK, res.message
    tel = res.telemetry
    hip = tel.q[:, robot.q_indices(0)[0]]
    want = q0[0] + 0.25 * np.sin(w * np.clip(tel.t - tel.t[0], 0.0, 6.0))
    # the cubic Hermite of a 1 s sampled sine is within 1 mrad of it; the servo lags a little
    assert np.abs(hip - want).max() < 0.02
    assert hip.max() == pytest.approx(q0[0] + 0.25, abs=0.01)
    assert not any("transition" in e for _, e in res.events)
    # a move that does not start where the leg is gets a smooth transition first
    off = q + np.r_[0.1, np.zeros(5)]
    res2 = sim.execute(JointMove((0,), t, off))
    assert res2.status is Status.OK, res2.message
    assert any("transition" in e for _, e in res2.events)
    assert res2.duration > 6.0 + 0.3
    end = res2.state.q[robot.q_indices(0)]
    np.testing.assert_allclose(end, off[-1], atol=0.01)


def test_joint_move_too_fast_is_a_tracking_error(sim, robot, nominal):
    sim.reset(nominal.lifted(0, 0.3))
    q0 = sim.q_ref[robot.v_indices(0) - 6]
    q1 = q0 + np.r_[0.8, np.zeros(5)]  # 0.8 rad of hip yaw in 0.2 s: 10x its velocity limit
    res = sim.execute(JointMove((0,), [0.0, 0.2, 0.4], np.stack([q0, q1, q1])))
    assert res.status is Status.TRACKING_ERROR
    assert "hip_yaw" in res.message
    # the motor moved at its velocity limit (the reference is rate limited; the servo overshoots
    # it by a few percent when it starts), far from the 4 rad/s the move asked for
    rate = np.abs(np.diff(res.telemetry.q[:, robot.q_indices(0)[0]])) * res.telemetry.rate
    vmax = robot.velocity_limit[robot.v_indices(0)[0]]
    assert 0.9 * vmax < rate.max() <= vmax * 1.2


def test_unstable_stance_tips(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0)
    bad = nominal
    for i in (0, 1, 2):  # three adjacent legs tucked up: the CoM is outside the support of 3-5
        d = nominal.feet[i, :2] / np.linalg.norm(nominal.feet[i, :2])
        bad = bad.with_foot(i, np.r_[2.3 * d, 0.8], contact=False)
    hull = ao.geometry.convex_hull(nominal.feet[3:, :2])
    assert ao.geometry.signed_distance(hull, bad.com[:2]) < -1.0
    sim.reset(bad)  # the crane lets go: it falls over
    res = sim.hold(3.0)
    assert res.status is Status.TIPPED
    assert res.duration < 1.0
    assert any(w in res.message for w in ("support polygon", "tilted", "hit the ground"))
    # once tipped, the robot refuses to pretend: any further command reports TIPPED
    again = sim.execute(ShiftChassis(0.1, 0.0, 0.0))
    assert again.status is Status.TIPPED and again.duration == 0.0


def test_torque_infeasible_command_is_reported(sim, robot, nominal):
    sim.reset(nominal)
    # push the loaded foot of leg 0 out along the ground from 2.5 m to 3.6 m
    pts = np.column_stack([np.linspace(2.5, 3.6, 20), np.zeros(20), np.zeros(20)])
    q, _, ok = robot.leg_ik_batch(0, nominal.chassis, pts)
    assert ok.all()
    res = sim.execute(JointMove((0,), np.linspace(0.0, 10.0, 20), q))
    assert res.status is Status.TORQUE_LIMIT
    assert not res.success
    assert "saturated" in res.message and "leg0" in res.message
    # the log shows a joint at its limit; the achieved foot is far from the commanded one
    ratio = np.abs(res.telemetry.tau[:, 6:]) / robot.effort_limit[6:]
    assert ratio.max() == pytest.approx(1.0, abs=1e-6)
    assert res.state.feet[0, 0] < 3.0
    assert res.duration < 10.0  # aborted


def test_unreachable_step_does_not_move(sim, nominal):
    sim.reset(nominal)
    before = sim.state()
    res = sim.execute(Step(0, nominal.feet[0] + np.array([3.0, 0.0, 0.0])))
    assert res.status is Status.UNREACHABLE
    assert res.duration == 0.0
    np.testing.assert_array_equal(res.state.q, before.q)


def test_step_into_a_hole_finds_no_ground(robot):
    z = np.zeros((201, 201))
    terrain = ao.Terrain.flat(size=(10, 10), resolution=0.05)
    x = terrain.x
    z[:, (x > 2.7) & (x < 3.3)] = -0.6  # a trench under the target
    terrain = terrain.with_elevation(z[: terrain.shape[0], : terrain.shape[1]])
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), terrain)
    sim = Simulator(robot, terrain, seed=0)
    sim.reset(st)
    res = sim.execute(Step(0, np.array([3.0, 0.0, 0.0])))
    assert res.status is Status.TRACKING_ERROR
    assert "no ground" in res.message


def test_shift_chassis(sim, nominal):
    s0 = sim.reset(nominal)
    res = sim.execute(ShiftChassis(0.2, -0.1, 0.05))
    assert res.status is Status.OK, res.message
    delta = res.state.base.translation - s0.base.translation
    np.testing.assert_allclose(delta, [0.2, -0.1, 0.05], atol=0.015)
    np.testing.assert_allclose(res.state.feet[:, :2], s0.feet[:, :2], atol=0.01)  # feet fixed
    assert np.abs(res.drift).max() < 0.015
    assert res.slip.max() < 0.01


def test_rotate_small_and_large(sim, nominal):
    s0 = sim.reset(nominal)
    small = sim.execute(Rotate(math.radians(3.0)))
    assert small.status is Status.OK, small.message
    assert small.state.base_rpy[2] - s0.base_rpy[2] == pytest.approx(math.radians(3), abs=0.005)
    # the small twist kept the feet where they were
    np.testing.assert_allclose(small.state.feet[:, :2], s0.feet[:, :2], atol=0.01)
    big = sim.execute(Rotate(math.radians(25.0)))
    assert big.status is Status.OK, big.message
    assert big.state.base_rpy[2] - s0.base_rpy[2] == pytest.approx(math.radians(28), abs=0.01)
    # in place: the chassis centre barely moves, the feet rolled 25 deg round their circle
    assert np.linalg.norm(big.state.base.translation[:2] - s0.base.translation[:2]) < 0.03
    ang = np.arctan2(big.state.feet[:, 1], big.state.feet[:, 0])
    ang0 = np.arctan2(s0.feet[:, 1], s0.feet[:, 0])
    np.testing.assert_allclose(ao.geometry.wrap_angle(ang - ang0), math.radians(25), atol=0.015)
    np.testing.assert_allclose(np.linalg.norm(big.state.feet[:, :2], axis=1), 2.5, atol=0.03)


def test_roll_two_metres_with_drift_reported(sim, nominal):
    s0 = sim.reset(nominal)
    res = sim.execute(Roll(2.0, 0.0))
    assert res.status is Status.OK, res.message
    moved = res.state.base.translation - s0.base.translation
    assert moved[0] == pytest.approx(2.0, abs=0.05)
    assert abs(moved[1]) < 0.05
    # the drift is reported: end position minus the commanded one
    np.testing.assert_allclose(res.drift[:2], moved[:2] - [2.0, 0.0], atol=1e-9)
    assert "drift" in res.message
    assert res.drift_yaw == pytest.approx(res.state.base_rpy[2] - s0.base_rpy[2], abs=1e-9)
    # active compliance kept the chassis level and at its height while rolling
    assert np.abs(res.telemetry.base_rpy[:, :2]).max() < math.radians(1.0)
    assert np.ptp(res.telemetry.base_xyz[:, 2]) < 0.02
    # the wheels really rolled: 2 m on a 0.25 m wheel is 8 rad (+- the steering sign)
    wheel = [sim.robot.wheel_q_index(i) for i in range(6)]
    turns = np.abs(res.state.q[wheel] - s0.q[wheel])
    np.testing.assert_allclose(turns, 2.0 / sim.robot.leg.wheel_radius, rtol=0.02)


def test_roll_drift_depends_on_the_seed(robot, flat, nominal):
    ends = []
    for seed in (1, 2):
        sim = Simulator(robot, flat, seed=seed, gap=RealityGap(wheel_radius_error=0.02))
        sim.reset(nominal)
        ends.append(sim.execute(Roll(1.0, 0.0)).drift)
    assert np.abs(ends[0] - ends[1]).max() > 1e-3
    perfect = Simulator(robot, flat, seed=1, gap=RealityGap.none())
    perfect.reset(nominal)
    res = perfect.execute(Roll(1.0, 0.0))
    assert np.abs(res.drift[:2]).max() < np.abs(ends[0][:2]).max()


def test_roll_without_compliance_sideways(sim, nominal):
    s0 = sim.reset(nominal)
    res = sim.execute(Roll(0.5, math.pi / 2, active_compliance=False))
    assert res.status is Status.OK, res.message
    moved = res.state.base.translation - s0.base.translation
    np.testing.assert_allclose(moved[:2], [0.0, 0.5], atol=0.03)
    # the wheels were steered along +y: their axles are along x
    axles = sim.measure().axles
    np.testing.assert_allclose(np.abs(axles[:, 0]), 1.0, atol=0.02)


@pytest.mark.slow
def test_recalibrate_every_leg(robot, flat, nominal):
    faults = Faults(sensor_drift_rate=100.0, refuse_threshold=120.0)
    sim = Simulator(robot, flat, seed=0, faults=faults)
    s0 = sim.reset(nominal)
    sim.execute(ShiftChassis(0.05, 0.0, 0.0))
    sim.execute(ShiftChassis(-0.05, 0.0, 0.0))
    assert faults.refusing
    res = sim.execute(Recalibrate())
    assert res.status is Status.OK, res.message
    np.testing.assert_array_equal(faults.bias, 0.0)
    assert sum("re-zeroed" in e for _, e in res.events) == 6
    np.testing.assert_allclose(res.state.feet[:, :2], s0.feet[:, :2], atol=0.02)
    assert res.state.contacts.all()
    assert sim.execute(ShiftChassis(0.05, 0.0, 0.0)).status is Status.OK


@pytest.mark.slow
def test_roll_over_a_bump_keeps_the_chassis_level(robot):
    terrain = ao.Terrain.boulders(density=0.0, rocks=[(2.4, 0.0, 1.6, 0.15)])
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), terrain)
    sim = Simulator(robot, terrain, seed=0)
    sim.reset(st)
    res = sim.execute(Roll(1.6, 0.0))
    assert res.status is Status.OK, res.message
    # wheel 0 climbed the 0.15 m rock, the chassis stayed level
    assert res.telemetry.feet[:, 0, 2].max() > 0.1
    assert np.abs(res.telemetry.base_rpy[:, :2]).max() < math.radians(2.0)


@pytest.mark.slow
def test_roll_with_a_lifted_leg_schedule(sim, nominal):
    sim.reset(nominal)
    cmd = Roll(1.0, 0.0, schedule=(LegEvent(0, "lift", 0.2), LegEvent(0, "put_down", 0.8)))
    res = sim.execute(cmd)
    assert res.status is Status.OK, res.message
    assert res.telemetry.feet[:, 0, 2].max() > 0.2
    assert res.state.contacts[0]
    assert any("lift leg 0" in e for _, e in res.events)
    assert any("leg 0 unloaded" in e for _, e in res.events)  # weight shift before the lift
    # the roll came to rest (limited deceleration) for the lift and the put-down: the chassis
    # barely moves at those events, having rolled at up to 0.25 m/s in between
    tel = res.telemetry
    speed = np.linalg.norm(np.diff(tel.base_xyz[:, :2], axis=0), axis=1) * tel.rate
    mid = 0.5 * (tel.t[1:] + tel.t[:-1])
    assert speed.max() > 0.1
    for t_ev, text in res.events:
        if "lift leg 0" in text or "put down leg 0" in text:
            assert speed[np.argmin(np.abs(mid - t_ev))] < 0.01, text


def test_slippery_cells_slip(robot, ramp10):
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), ramp10)
    grip = Simulator(robot, ramp10, seed=0)
    s0 = grip.reset(st)
    held = grip.hold(2.0)
    assert held.status is Status.OK
    assert np.linalg.norm(held.state.base.translation - s0.base.translation) < 0.01
    # the same 10 deg ramp, slippery (mu = 0.1 < tan 10 deg = 0.18): the robot slides downhill
    icy = ramp10.with_layers(slippery=True)
    sim = Simulator(robot, icy, seed=0)
    s0 = sim.reset(st)
    res = sim.hold(2.0)
    assert res.status is Status.SLIPPED
    assert res.slip.min() > 0.1
    dx = res.state.base.translation[0] - s0.base.translation[0]
    assert dx < -0.1  # downhill is -x
    # sliding friction is mu N: the net force along the slope is m g (sin a - mu cos a)
    a_expect = G * (math.sin(math.radians(10)) - 0.1 * math.cos(math.radians(10)))
    tel = res.telemetry
    late = tel.t > 0.5
    coef = np.polyfit(tel.t[late], tel.com[late, 0], 2)
    assert -2.0 * coef[0] == pytest.approx(a_expect * math.cos(math.radians(10)), rel=0.1)


def test_sensor_fault_refuses_until_recalibrate(robot, flat, nominal):
    faults = Faults(sensor_drift_rate=0.0)
    sim = Simulator(robot, flat, seed=0, faults=faults)
    sim.reset(nominal)
    assert sim.execute(ShiftChassis(0.05, 0.0, 0.0)).status is Status.OK
    faults.inject_refusal(1)
    assert sim.execute(ShiftChassis(-0.05, 0.0, 0.0)).status is Status.OK
    before = sim.state()
    res = sim.execute(ShiftChassis(0.05, 0.0, 0.0))
    assert res.status is Status.REFUSED
    assert res.duration == 0.0 and "Recalibrate" in res.message
    np.testing.assert_array_equal(res.state.q, before.q)
    leg = faults.drifted_legs[0]
    # the sensors read the drift: true force + bias
    st = sim.state()
    assert st.sensed_forces[leg] - st.contact_forces[leg, 2] == pytest.approx(faults.bias[leg])
    assert sim.execute(Rotate(0.02)).status is Status.REFUSED  # still refused
    rec = sim.execute(Recalibrate((leg,)))
    assert rec.status is Status.OK, rec.message
    assert any("re-zeroed" in e for _, e in rec.events)
    assert sim.execute(ShiftChassis(0.05, 0.0, 0.0)).status is Status.OK


def test_sensor_drift_accumulates_with_commands(robot, flat, nominal):
    faults = Faults(sensor_drift_rate=60.0, refuse_threshold=150.0)
    sim = Simulator(robot, flat, seed=3, faults=faults)
    sim.reset(nominal)
    statuses = [sim.execute(ShiftChassis(0.02 * (-1) ** k, 0, 0)).status for k in range(6)]
    assert statuses[0] is Status.OK
    assert Status.REFUSED in statuses  # 60 N/command (+-50 %) passes 150 N within 2-5 commands
    k = statuses.index(Status.REFUSED)
    assert all(s is Status.OK for s in statuses[:k])
    assert np.abs(faults.bias).max() > 150.0


def test_random_command_failures(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0, faults=Faults(failure_probability=1.0))
    s0 = sim.reset(nominal)
    res = sim.execute(ShiftChassis(0.3, 0.0, 0.0))
    assert res.status is Status.FAILED
    moved = res.state.base.translation[0] - s0.base.translation[0]
    assert 0.0 < moved < 0.3  # stopped part-way
    never = Simulator(robot, flat, seed=0, faults=Faults(failure_probability=0.0))
    never.reset(nominal)
    assert never.execute(ShiftChassis(0.3, 0.0, 0.0)).status is Status.OK


def test_reproducible_with_a_seed(robot, flat, nominal):
    def run(seed):
        s = Simulator(robot, flat, seed=seed)
        s.reset(nominal)
        r = s.execute(Roll(0.5, 0.3))
        return r.state.q, s.observe_terrain(max_range=5.0).elevation

    qa, oa = run(7)
    qb, ob = run(7)
    np.testing.assert_array_equal(qa, qb)
    np.testing.assert_array_equal(oa, ob)
    qc, oc = run(8)
    assert np.abs(qa - qc).max() > 1e-6
    assert not np.array_equal(np.nan_to_num(oa), np.nan_to_num(oc))


# ------------------------------------------------------------------------------ sensing


@pytest.fixture(scope="module")
def walled(robot, flat):
    z = np.zeros(flat.shape)
    z[:, (flat.x >= 4.0) & (flat.x <= 4.3)] = 2.0  # a 2 m wall 4 m ahead, across the map
    terrain = flat.with_elevation(z)
    sim = Simulator(robot, terrain, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(0, 0, 0), terrain))
    return sim


def test_wall_hides_the_terrain_behind_it(walled):
    obs = walled.observe_terrain()
    assert isinstance(obs, ao.Terrain)
    h = lambda x, y: obs.height_at([x, y], outside="nan")  # noqa: E731
    # in front of the wall: seen; behind it (any distance): hidden; as far on the other side: seen
    assert np.isfinite(h(3.5, 1.5))
    for x in (5.0, 6.0, 8.0, 9.5):
        for y in (-2.0, 0.0, 2.0):
            assert np.isnan(h(x, y)), (x, y)
            assert np.isfinite(h(-x + 1.0, y)), (-x + 1.0, y)
    # beyond the cameras' range: unknown
    assert np.isnan(h(-9.9, 9.9))
    # under the chassis: the cameras on its rim cannot see it
    assert np.isnan(h(0.0, 0.0))


def test_observation_noise_grows_with_distance(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0, gap=RealityGap(camera_noise=(0.005, 0.002)))
    sim.reset(nominal)
    obs = sim.observe_terrain()
    gx, gy = np.meshgrid(obs.x, obs.y)
    r = np.hypot(gx, gy)
    err = obs.elevation  # the truth is 0 everywhere
    near = err[(r > 3.0) & (r < 4.0) & obs.known]
    far = err[(r > 8.0) & (r < 9.0) & obs.known]
    assert near.size > 100 and far.size > 100
    assert np.std(far) > 3.0 * np.std(near)
    # ~a + b d^2 with d measured from the cameras (1.2 m off centre, 1.6 m up)
    assert np.std(far) == pytest.approx(0.005 + 0.002 * 7.5**2, rel=0.3)
    clean = Simulator(robot, flat, seed=0, gap=RealityGap.none())
    clean.reset(nominal)
    o2 = clean.observe_terrain()
    assert np.nanmax(np.abs(o2.elevation)) < 1e-9


def test_legs_occlude(walled):
    with_legs = walled.observe_terrain(max_range=6.0)
    no_legs = walled.observe_terrain(max_range=6.0, legs=False)
    hidden = no_legs.known & ~with_legs.known
    assert hidden.sum() > 20
    assert not (with_legs.known & ~no_legs.known).any()
    # the blind spots are just behind the feet (radially outside them)
    gx, gy = np.meshgrid(with_legs.x, with_legs.y)
    r = np.hypot(gx[hidden], gy[hidden])
    assert np.median(r) > 2.5


def test_observe_is_centred_on_the_robot_and_rejects_bad_input(walled):
    obs = walled.observe_terrain(max_range=5.0, resolution=0.2)
    assert obs.resolution == pytest.approx(0.2)
    xmin, xmax, ymin, ymax = obs.bounds
    assert xmin == pytest.approx(-5.0) and xmax == pytest.approx(5.0)
    with pytest.raises(InvalidInput):
        walled.observe_terrain(max_range=20.0)
    with pytest.raises(InvalidInput):
        walled.observe_terrain(resolution=0.0)


def test_satellite_map_is_coarse_smooth_and_wrong(robot, flat):
    terrain = ao.Terrain.boulders(density=0.05, seed=1)
    sim = Simulator(robot, terrain, seed=0)
    sat = sim.satellite_map(2.0)
    assert sat.resolution == pytest.approx(2.0)
    assert sat.shape[0] < terrain.shape[0] / 30
    truth = terrain.coarsen(40)
    err = sat.elevation - truth.elevation
    assert 0.03 < np.std(err) < 0.5  # its own error, about RealityGap.satellite_error
    np.testing.assert_array_equal(sat.elevation, sim.satellite_map(2.0).elevation)  # seeded
    other = Simulator(robot, terrain, seed=1).satellite_map(2.0)
    assert not np.array_equal(sat.elevation, other.elevation)
    with pytest.raises(InvalidInput):
        sim.satellite_map(0.01)


# ------------------------------------------------------------------------------ API and errors


def test_result_and_state_types(sim, nominal):
    sim.reset(nominal)
    zero = sim.hold(0.0)
    assert zero.status is Status.OK and zero.duration == 0.0
    res = sim.hold(0.3)
    assert isinstance(res, ExecutionResult)
    assert res.success and res.solve_time == res.wall_time > 0
    st = res.state
    assert st.q.shape == (49,) and st.v.shape == (48,) and st.tau.shape == (48,)
    assert st.feet.shape == (6, 3) and st.contacts.shape == (6,)
    assert st.contact_forces.shape == (6, 3)
    with pytest.raises(ValueError):
        st.q[0] = 1.0  # read-only
    tel = res.telemetry
    assert np.allclose(np.diff(tel.t), 1.0 / tel.rate)
    assert len(tel) == 7 and tel.q.shape == (7, 49) and tel.contact_forces.shape == (7, 6, 3)
    both = ao.sim.Telemetry.concat([tel, sim.hold(0.2).telemetry])
    assert np.all(np.diff(both.t) > 0)
    stance = st.to_stance()
    np.testing.assert_allclose(stance.feet, st.feet)
    assert "HOLD" in repr(res) and "RobotState" in repr(st)


def test_reset_places_the_stance(sim, robot, flat, nominal):
    st = sim.reset(nominal)
    assert st.t == 0.0
    # settled: the contact springs carry the weight (~7 mm compression)
    assert 0.0 < nominal.height - st.base.translation[2] < 0.03
    np.testing.assert_allclose(st.feet[:, :2], nominal.feet[:, :2], atol=0.01)
    # the references are the stance's joint angles: the weight-distribution feedforward, not
    # a position preload, sets the loads
    np.testing.assert_allclose(sim.q_ref, nominal.q[7:], atol=1e-12)
    # pure PD servos: the loaded feet are preloaded outward by limits.splay (1.5 cm)
    pd = Simulator(robot, flat, seed=0, limits=Limits(load_distribution=False))
    st_pd = pd.reset(nominal)
    np.testing.assert_allclose(pd.q_ref, nominal.q[7:], atol=0.02)
    assert np.abs(pd.q_ref - nominal.q[7:]).max() > 1e-3
    # and their joints sag under the load: the chassis stands lower than with the feedforward
    assert st_pd.base.translation[2] < st.base.translation[2] - 2e-3


def test_errors(robot, flat, nominal):
    with pytest.raises(InvalidInput):
        Simulator("robot", flat)
    with pytest.raises(InvalidInput):
        Simulator(robot, flat, dt=0.01)
    with pytest.raises(InvalidInput):
        Simulator(robot, flat, dt=1e-3, control_rate=300.0)
    with pytest.raises(InvalidInput):
        Simulator(robot, flat, seed="x")
    with pytest.raises(InvalidInput):
        Simulator(robot, flat, faults="none")
    with pytest.raises(InvalidInput):
        Simulator(robot, flat.with_unknown(np.eye(*flat.shape, dtype=bool)))
    sim = Simulator(robot, flat, seed=0)
    with pytest.raises(InvalidInput, match="reset"):
        sim.hold(1.0)
    with pytest.raises(InvalidInput, match="reset"):
        sim.execute(ShiftChassis(0, 0, 0))
    with pytest.raises(InvalidInput, match="reset"):
        sim.state()
    with pytest.raises(InvalidInput):
        sim.reset("stance")
    sunk = ao.Stance.from_feet(
        robot,
        pin.SE3(nominal.chassis.rotation, nominal.chassis.translation - [0, 0, 0.3]),
        nominal.feet - [0, 0, 0.3],
    )
    with pytest.raises(InvalidInput, match="inside the terrain"):
        sim.reset(sunk)
    sim.reset(nominal)
    with pytest.raises(InvalidInput):
        sim.hold(-1.0)
    with pytest.raises(InvalidInput):
        sim.execute("roll")
    with pytest.raises(InvalidInput):
        Faults(refuse_threshold=0.0)
    with pytest.raises(InvalidInput):
        Faults(failure_probability=2.0)
    with pytest.raises(InvalidInput):
        Faults().inject_refusal(-1)
    with pytest.raises(InvalidInput):
        RealityGap(wheel_radius_error=-0.1)
    with pytest.raises(InvalidInput):
        ServoGains(kp_leg=0.0)
    with pytest.raises(InvalidInput):
        Limits(load_gain=0.0)
    with pytest.raises(InvalidInput):
        Limits(unload_force=400.0)  # above touch_force: no hysteresis
    with pytest.raises(InvalidInput):
        Limits(tilt=-0.1)
    with pytest.raises(InvalidInput):
        Limits(load_distribution="yes")
    with pytest.raises(InvalidInput):
        ContactParams(stiffness=-1.0)
    with pytest.raises(InvalidInput):
        Cameras(fov=0.0)
    # a map that does not reach the chassis: the robot cannot be placed there
    beside = ao.Terrain.flat(size=(6.0, 6.0), center=(3.5, 0.0))
    off = Simulator(robot, beside, seed=0)
    with pytest.raises(OffMap, match="off the terrain map"):
        off.reset(nominal)


def test_limits_are_configurable(robot, flat, nominal):
    strict = Simulator(robot, flat, seed=0, limits=Limits(foot=1e-4))
    strict.reset(nominal)
    res = strict.execute(Step(0, nominal.feet[0] + np.array([0.1, 0.0, 0.0]), lift_height=0.15))
    assert res.status is Status.TRACKING_ERROR  # joint sag alone puts the foot > 0.1 mm off
    assert "from its target" in res.message


def test_swing_into_an_unmapped_block_stops_the_move(robot, nominal):
    """A step planned on flat ground swings into a 0.3 m block the plan did not know about:
    the collision stop ends the move with the foot against the block, no servo saturates and
    the other five feet stay loaded (before it, the swing pushed on until a standing leg
    saturated)."""
    flat = ao.Terrain.flat(size=(10, 10), resolution=0.05)
    foot = nominal.feet[1]
    target = foot + np.array([0.5, 0.0, 0.0])
    z = np.zeros(flat.shape)
    xx, yy = np.meshgrid(flat.x, flat.y)
    z[(np.abs(xx - foot[0] - 0.25) < 0.06) & (np.abs(yy - foot[1]) < 0.4)] = 0.3
    blocked = flat.with_elevation(z)
    s = Simulator(robot, blocked, seed=0)
    s.reset(nominal)
    res = s.execute(_step_move(robot, nominal, 1, target, lift=0.15))
    assert res.status is Status.TRACKING_ERROR, res.message
    assert "struck the terrain" in res.message
    assert res.max_torque_ratio < 1.0
    f = res.state.feet[1]
    assert f[0] < foot[0] + 0.25  # stopped short of the block's far side
    assert res.state.contacts[[0, 2, 3, 4, 5]].all()
    assert res.state.tilt < math.radians(3.0)
    # the same move over flat ground is fine (the guard does not fire on the touch-down)
    s2 = Simulator(robot, flat, seed=0)
    s2.reset(nominal)
    ok = s2.execute(_step_move(robot, nominal, 1, target, lift=0.15))
    assert ok.status is Status.OK, ok.message


def test_recalibrate_puts_down_a_foot_left_in_the_air(robot, flat, nominal):
    """A foot an aborted command left 0.3 m up (beyond a normal recalibration's 12 cm search)
    is put down by Recalibrate, which searches up to 0.6 m below it."""
    s = Simulator(robot, flat, seed=0)
    s.reset(nominal)
    up = s.execute(JointMove((2,), np.linspace(0.0, 4.0, 11), _lift_path(robot, nominal, 2, 0.3)))
    assert up.status is Status.OK, up.message
    assert not up.state.contacts[2] and up.state.feet[2, 2] > 0.25
    res = s.execute(Recalibrate((2,)))
    assert res.status is Status.OK, res.message
    assert res.state.contacts.all()
    assert abs(res.state.feet[2, 2] - flat.height_at(res.state.feet[2, :2])) < 0.02


def test_a_servo_saturated_before_a_command_does_not_abort_the_recovery(robot, flat, nominal):
    """A hip-yaw push against a pinned foot saturates and is aborted, leaving the servo
    saturated; the relax that follows (references to the measured angles: it unloads the
    servo) must run to its end instead of being aborted by the saturation it is removing."""
    s = Simulator(robot, flat, seed=0, limits=Limits(load_distribution=False))
    s.reset(nominal)
    q0 = nominal.q[robot.q_indices(0)].copy()
    q1 = q0.copy()
    q1[0] += 0.06
    push = s.execute(JointMove((0,), [0.0, 0.5, 2.0], np.stack([q0, q1, q1])))
    assert push.status is Status.TORQUE_LIMIT and "leg0_hip_yaw" in push.message
    j = s.servos.leg_slices[0][0]
    assert abs(s.state().tau[6 + j]) >= robot.effort_limit[6 + j] - 1e-6  # still saturated
    q = s.state().q
    qq = np.concatenate([q[robot.q_indices(i)] for i in range(6)])
    relax = s.execute(JointMove(tuple(range(6)), [0.0, 1.0], np.vstack([qq, qq])))
    assert relax.status is Status.OK, relax.message
    ratio = np.abs(relax.state.tau[6:]) / robot.effort_limit[6:]
    assert ratio.max() < 0.9
