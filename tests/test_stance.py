"""Stance: the 7-point model, checked against forward kinematics and the terrain."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, OffMap, Unreachable


def _com_inside_hull(feet_xy, com_xy):
    return Delaunay(feet_xy[ConvexHull(feet_xy).vertices]).find_simplex(com_xy) >= 0


@pytest.mark.parametrize(
    "pose", [ao.Pose2(0, 0, 0), ao.Pose2(1.5, -2.0, 0.7), ao.Pose2(-3, 4, -2.5)]
)
def test_nominal_stance_on_flat(robot, flat, pose):
    st = robot.nominal_stance(pose, flat)
    np.testing.assert_allclose(robot.foot_positions(st.q), st.feet, atol=1e-9)
    assert np.all(np.abs(st.feet[:, 2] - flat.height_at(st.feet[:, :2])) < 0.01)
    assert _com_inside_hull(st.feet[:, :2], st.com[:2])
    assert st.height == pytest.approx(robot.NOMINAL_HIP_HEIGHT)
    np.testing.assert_allclose(np.linalg.norm(st.feet[:, :2] - pose.xy, axis=1), 2.5, atol=1e-9)
    assert st.pose2.yaw == pytest.approx(pose.yaw)
    assert st.contacts.all()


def test_nominal_stance_on_ledge_and_ramp(robot, ledge):
    for terrain, pose in (
        (ledge, ao.Pose2(1.0, 0.0, 0.0)),
        (ao.Terrain.ramp(math.radians(10)), ao.Pose2(1, 0, 0)),
    ):
        st = robot.nominal_stance(pose, terrain)
        assert np.all(np.abs(st.feet[:, 2] - terrain.height_at(st.feet[:, :2])) < 0.01)
        np.testing.assert_allclose(robot.foot_positions(st.q), st.feet, atol=1e-9)
        assert _com_inside_hull(st.feet[:, :2], st.com[:2])


def test_flat_feet_follow_normals(robot):
    ramp = ao.Terrain.ramp(math.radians(15))
    st = robot.nominal_stance(ao.Pose2(3.0, 0.0, 0.0), ramp, flat_feet=True)
    robot.forward(st.q)
    for i in range(6):
        rot = robot.data.oMf[robot.frame_id(f"leg{i}_foot")].rotation
        np.testing.assert_allclose(rot[:, 2], st.normals[i], atol=1e-6)


def test_stance_is_immutable(nominal):
    with pytest.raises(ValueError):
        nominal.feet[0, 0] = 1.0
    with pytest.raises(AttributeError):
        nominal.q = None  # type: ignore[misc]


def test_with_foot_and_lift(robot, nominal):
    target = nominal.feet[0] + np.array([0.3, 0.1, 0.2])
    st = nominal.with_foot(0, target, contact=False)
    np.testing.assert_allclose(robot.foot_position(st.q, 0), target, atol=1e-9)
    np.testing.assert_allclose(st.feet[1:], nominal.feet[1:])
    np.testing.assert_allclose(st.q[nominal.robot.q_indices(1)], nominal.q[robot.q_indices(1)])
    assert not st.contacts[0] and nominal.contacts[0]
    up = nominal.lifted(3, 0.25)
    assert up.feet[3, 2] == pytest.approx(0.25)
    assert up.contact_legs == (0, 1, 2, 4, 5)
    with pytest.raises(Unreachable):
        nominal.with_foot(0, nominal.feet[0] + [3.0, 0, 0])


def test_with_chassis_keeps_feet(robot, nominal):
    st = nominal.shifted(np.array([0.2, -0.1, 0.05]))
    np.testing.assert_allclose(robot.foot_positions(st.q), nominal.feet, atol=1e-9)
    assert st.chassis.translation == pytest.approx(nominal.chassis.translation + [0.2, -0.1, 0.05])
    # The CoM moves with the chassis (most of the mass), but less than the chassis.
    d = st.com[:2] - nominal.com[:2]
    assert 0.5 * 0.2 < d[0] < 0.2
    st2 = nominal.with_chassis(ao.Pose2(0.0, 0.0, 0.2))
    np.testing.assert_allclose(robot.foot_positions(st2.q), nominal.feet, atol=1e-9)
    with pytest.raises(InvalidInput):
        nominal.shifted(np.zeros(2))


def test_stance_from_q_round_trip(robot, nominal):
    st = robot.stance_from_q(nominal.q)
    np.testing.assert_allclose(st.feet, nominal.feet, atol=1e-9)
    np.testing.assert_allclose(st.com, nominal.com)
    assert st == nominal


def test_nominal_stance_errors(robot, flat):
    with pytest.raises(OffMap):
        robot.nominal_stance(ao.Pose2(9.5, 0.0, 0.0), flat)
    z = np.zeros((100, 100))
    z[40:60, 40:60] = np.nan
    t = ao.Terrain.from_array(z, resolution=0.1, origin=(-5.0, -5.0))
    with pytest.raises(InvalidInput, match="unknown"):
        robot.nominal_stance(ao.Pose2(-2.5, 0.0, 0.0), t)
    tall = ao.Terrain.ledge(height=3.0, distance=1.0)
    with pytest.raises(Unreachable):
        robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), tall)


# ---------------------------------------------------------------------------------------------
# bad numbers get a typed error (issue 14)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("delta", [[math.nan, 0, 0], [0, math.inf, 0], [0, 0]])
def test_shifted_rejects_bad_deltas(nominal, delta):
    with pytest.raises(InvalidInput):
        nominal.shifted(delta)


@pytest.mark.parametrize("height", [-1.0, math.nan, math.inf, "up"])
def test_lifted_rejects_bad_heights(nominal, height):
    with pytest.raises(InvalidInput):
        nominal.lifted(0, height)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"xyz": [math.nan, 0.0, 0.0]},
        {"xyz": [1.0, 2.0]},
        {"normal": [0.0, 0.0, 0.0]},
        {"normal": [math.nan, 0.0, 1.0]},
    ],
)
def test_with_foot_rejects_bad_points_and_normals(nominal, kwargs):
    args = {"xyz": nominal.feet[0] + [0.0, 0.0, 0.1], **kwargs}
    with pytest.raises(InvalidInput):
        nominal.with_foot(0, **args)


def test_edits_keep_the_stance_read_only_and_consistent(robot, nominal):
    new = nominal.with_foot(1, nominal.feet[1] + [0.1, 0.0, 0.2], contact=False, normal=[0, 1, 1])
    for arr in (new.feet, new.contacts, new.q, new.com, new.normals):
        assert not arr.flags.writeable
    assert np.allclose(robot.foot_position(new.q, 1), new.feet[1], atol=1e-9)
    assert np.allclose(robot.com(new.q), new.com)
    assert np.allclose(new.normals[1], [0, 1 / math.sqrt(2), 1 / math.sqrt(2)])
    assert not new.contacts[1] and nominal.contacts[1]
    moved = nominal.shifted(np.array([0.2, -0.1, 0.05]))
    assert np.allclose(robot.foot_positions(moved.q), nominal.feet, atol=1e-9)
    assert np.allclose(moved.chassis.translation, nominal.chassis.translation + [0.2, -0.1, 0.05])


def test_robot_model_satisfies_the_stance_interface(robot, nominal):
    """The robot model is a ``StanceKinematics`` (stance.py names the interface, not the model)."""
    from athlete_opt.stance import StanceKinematics

    assert isinstance(robot, StanceKinematics)
    st = nominal
    target = st.feet[2] + np.array([0.05, -0.03, 0.04])
    q, miss, ok = robot.leg_ik_try(2, st.chassis, target)
    assert ok and miss == 0.0
    moved = robot.configuration(st.chassis, np.array([st.leg_q(i) for i in range(6)]))
    moved[robot.q_indices(2)] = q
    # forward kinematics of the returned angles puts foot 2 on the target
    np.testing.assert_allclose(robot.foot_positions(moved)[2], target, atol=1e-6)
    q_far, miss_far, ok_far = robot.leg_ik_try(2, st.chassis, st.feet[2] + np.array([5.0, 0, 0]))
    assert not ok_far and miss_far > 1.0
    with pytest.raises(Unreachable):
        robot.leg_ik(2, st.chassis, st.feet[2] + np.array([5.0, 0, 0]))
    np.testing.assert_allclose(robot.com_unchecked(st.q), robot.com(st.q), atol=0)
