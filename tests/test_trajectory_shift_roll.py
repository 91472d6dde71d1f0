"""plan_shift and plan_roll: feet fixed / following the terrain, chassis on its path, wheels
turning by distance / radius, velocities consistent with the positions, limits respected."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.commands import LegEvent, Roll, ShiftChassis
from athlete_opt.errors import InvalidInput, NoSolutionFound
from athlete_opt.status import Status
from athlete_opt.trajectory import plan_roll, plan_shift


def _fd_velocity(robot, tr):
    """Velocities by finite differences of the configurations (interval means)."""
    q, t = tr.q, tr.t
    return np.array(
        [pin.difference(robot.model, q[k], q[k + 1]) / (t[k + 1] - t[k]) for k in range(len(t) - 1)]
    )


def _check_common(robot, tr, v_tol=0.03):
    assert tr.status is Status.OK, tr.message
    n = len(tr.t)
    assert tr.q.shape == (n, robot.model.nq) and tr.v.shape == (n, robot.model.nv)
    assert tr.t[0] == 0.0 and np.all(np.diff(tr.t) > 0)
    assert np.abs(tr.v[0]).max() < 1e-9 and np.abs(tr.v[-1]).max() < 1e-9
    # the mean velocity over an interval is close to the mean of its end velocities
    vfd = _fd_velocity(robot, tr)
    vmid = 0.5 * (tr.v[1:] + tr.v[:-1])
    assert np.abs(vfd - vmid).max() < v_tol
    for i in range(6):
        lo, hi = robot.leg_limits(i)
        ql = tr.q[:, robot.q_indices(i)]
        assert np.all(ql >= lo - 1e-9) and np.all(ql <= hi + 1e-9)
    vmax = robot.velocity_limit[6:]
    assert np.all(np.abs(tr.v[:, 6:]) <= vmax * (1 + 1e-6))
    cmd = tr.as_command()
    assert cmd.legs == (0, 1, 2, 3, 4, 5)
    assert cmd.q.shape == (n, 36)
    np.testing.assert_allclose(cmd.q[:, 6:12], tr.q[:, robot.q_indices(1)])
    assert tr.wheel_angles.shape == (n, 6)


def test_shift_keeps_the_feet(robot, flat, nominal):
    tr = plan_shift(robot, nominal, ao.Pose2(0.3, -0.15, 0.1), flat)
    _check_common(robot, tr)
    feet = np.array([robot.foot_positions(q) for q in tr.q])
    assert np.abs(feet - nominal.feet[None]).max() < 1e-6
    np.testing.assert_allclose(tr.q[0], nominal.q, atol=1e-9)
    end = pin.XYZQUATToSE3(tr.q[-1, :7])
    np.testing.assert_allclose(end.translation, [0.3, -0.15, nominal.height], atol=1e-9)
    assert ao.geometry.yaw_of(end.rotation) == pytest.approx(0.1)
    assert tr.foot_error < 1e-6
    assert tr.end.height == pytest.approx(nominal.height)
    # the chassis moves on a straight line
    xy = tr.q[:, :2]
    d = np.array([0.3, -0.15]) / np.hypot(0.3, -0.15)
    assert np.abs(xy[:, 0] * d[1] - xy[:, 1] * d[0]).max() < 1e-9


def test_shift_inputs(robot, flat, nominal):
    a = plan_shift(robot, nominal, ShiftChassis(0.2, 0.0, -0.1), flat)
    b = plan_shift(robot, nominal, nominal.chassis.translation + np.array([0.2, 0.0, -0.1]))
    assert a.success and b.success
    np.testing.assert_allclose(a.q[-1], b.q[-1], atol=1e-9)
    np.testing.assert_allclose(a.q[-1, 2], nominal.height - 0.1)
    with pytest.raises(InvalidInput):
        plan_shift(robot, nominal, "forward")
    with pytest.raises(InvalidInput):
        plan_shift(robot, nominal, ao.Pose2(0.1, 0, 0), speed=0.0)


def test_shift_out_of_reach(robot, flat, nominal):
    tr = plan_shift(robot, nominal, ao.Pose2(2.0, 0.0, 0.0), flat)
    assert tr.status is Status.UNREACHABLE
    assert "leg" in tr.message
    with pytest.raises(NoSolutionFound):
        tr.as_command()


def test_straight_roll_on_flat_ground(robot, flat, nominal):
    d = 1.0
    tr = plan_roll(robot, nominal, Roll(d, 0.0), flat)
    _check_common(robot, tr)
    np.testing.assert_allclose(tr.q[-1, :2] - nominal.q[:2], [d, 0.0], atol=1e-9)
    np.testing.assert_allclose(tr.q[:, 2], nominal.height, atol=1e-9)  # level ground
    feet = np.array([robot.foot_positions(q) for q in tr.q])
    np.testing.assert_allclose(feet, tr.feet, atol=1e-4)  # joint interpolation: < 0.1 mm
    np.testing.assert_allclose(feet[-1] - nominal.feet, np.tile([d, 0.0, 0.0], (6, 1)), atol=1e-6)
    # every wheel turns by distance / radius
    turned = np.abs(tr.wheel_angles[-1] - tr.wheel_angles[0])
    np.testing.assert_allclose(turned, d / robot.leg.wheel_radius, rtol=1e-6)
    # ... in the direction of rolling without slip: omega = (n x v_contact) / r along the axis
    data = robot.model.createData()
    k = len(tr.t) // 2
    pin.forwardKinematics(robot.model, data, tr.q[k])
    for i in range(6):
        axis = data.oMi[robot.joint_id(f"leg{i}_wheel")].rotation[:, 1]
        v_foot = (tr.feet[k + 1, i] - tr.feet[k - 1, i]) / (tr.t[k + 1] - tr.t[k - 1])
        rate = (tr.wheel_angles[k + 1, i] - tr.wheel_angles[k - 1, i]) / (tr.t[k + 1] - tr.t[k - 1])
        expect = np.cross([0.0, 0.0, 1.0], v_foot) @ axis / robot.leg.wheel_radius
        assert rate == pytest.approx(expect, rel=1e-3, abs=1e-6)
    assert set(tr.phase) == {"steer", "roll"}
    assert tr.end.contacts.all()


def test_roll_with_turn(robot, flat, nominal):
    tr = plan_roll(robot, nominal, Roll(1.0, math.radians(20), dyaw=0.2), flat)
    _check_common(robot, tr)
    yaw = ao.geometry.yaw_of(pin.XYZQUATToSE3(tr.q[-1, :7]).rotation)
    assert yaw == pytest.approx(0.2, abs=1e-9)
    np.testing.assert_allclose(
        tr.q[-1, :2], [math.cos(math.radians(20)), math.sin(math.radians(20))], atol=1e-9
    )


def test_roll_follows_the_terrain_with_the_chassis_level(robot):
    ramp = ao.Terrain.ramp(math.radians(8), start=1.0, size=(20, 20))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ramp)
    tr = plan_roll(robot, st, Roll(1.5, 0.0), ramp, smooth_window=0.02)
    _check_common(robot, tr)
    feet = np.array([robot.foot_positions(q) for q in tr.q])
    ground = ramp.height_at(feet.reshape(-1, 3)[:, :2]).reshape(feet.shape[:2])
    np.testing.assert_allclose(feet[..., 2], ground, atol=2e-3)  # wheels on the ground
    rot = [pin.XYZQUATToSE3(q[:7]).rotation for q in tr.q]
    assert max(np.abs(r - np.eye(3)).max() for r in rot) < 1e-9  # chassis level
    hip = tr.q[:, 2] - ground.mean(axis=1)
    assert np.abs(hip - (st.height - st.feet[:, 2].mean())).max() < 0.02


def test_roll_with_a_lifted_leg(robot, flat, nominal):
    cmd = Roll(1.2, 0.0, schedule=(LegEvent(0, "lift", 0.3), LegEvent(0, "put_down", 0.9)))
    tr = plan_roll(robot, nominal, cmd, flat, lift_height=0.25)
    _check_common(robot, tr)
    up = ~tr.contacts[:, 0]
    assert up.any()
    rolling_up = up & (tr.phase == "roll")
    assert np.all(tr.feet[rolling_up, 0, 2] >= 0.25 - 1e-9)
    # lifted straight up, put straight down, and on the ground at the end
    lift = tr.phase == "lift"
    assert np.ptp(tr.feet[lift, 0, 0]) < 1e-9 and np.ptp(tr.feet[lift, 0, 1]) < 1e-9
    assert tr.feet[-1, 0, 2] == pytest.approx(0.0, abs=1e-6)
    assert tr.end.contacts.all()
    # the lifted wheel does not spin while in the air
    assert np.ptp(tr.wheel_angles[rolling_up, 0]) < 1e-9
    assert {"lift", "put_down"} <= set(tr.phase)


def test_roll_errors(robot, flat, nominal):
    with pytest.raises(InvalidInput):
        plan_roll(robot, nominal, ao.commands.Step(0, (1.0, 0.0, 0.0)), flat)
    with pytest.raises(InvalidInput, match="initially_lifted"):
        plan_roll(robot, nominal, Roll(1.0, 0.0, initially_lifted=(2,)), flat)
    small = ao.Terrain.flat(size=(6.0, 6.0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), small)
    tr = plan_roll(robot, st, Roll(2.0, 0.0), small)  # rolls off the map
    assert tr.status is Status.INFEASIBLE
    assert "off-map" in tr.message or "unknown" in tr.message


def test_roll_rides_over_a_small_bump(robot):
    bump = ao.Terrain.boulders(density=0.0, rocks=[(3.0, 0.0, 0.16, 0.08)], size=(12, 12))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), bump)
    tr = plan_roll(robot, st, Roll(1.0, 0.0), bump)
    _check_common(robot, tr, v_tol=0.1)  # the contact jumps onto the bump: a velocity kink
    lifted = tr.feet[:, 0, 2] - bump.height_at(tr.feet[:, 0, :2])
    assert lifted.max() > 0.02  # the wheel is lifted by the bump before its foot point is on it
    # the wheel's rim (mid-plane) never cuts into the terrain
    data = robot.model.createData()
    r = robot.leg.wheel_radius
    ang = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)
    for q in tr.q:
        pin.forwardKinematics(robot.model, data, q)
        m = data.oMi[robot.joint_id("leg0_wheel")]
        rim = m.translation + r * (
            np.outer(np.cos(ang), m.rotation[:, 0]) + np.outer(np.sin(ang), m.rotation[:, 2])
        )
        assert np.min(rim[:, 2] - bump.height_at(rim[:, :2])) > -5e-3


def test_roll_into_a_wall_is_refused(robot):
    wall = ao.Terrain.ledge(height=0.3, distance=2.9)
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), wall)
    tr = plan_roll(robot, st, Roll(1.0, 0.0), wall)
    assert tr.status is Status.COLLISION
    assert "leg 0" in tr.message and "roll over" in tr.message
