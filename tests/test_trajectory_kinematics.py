"""CasADi leg kinematics and dynamics equal Pinocchio's (full model, base fixed) to 1e-9."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.trajectory import LegKinematics, base_matrix

TOL = 1e-9


def _random_state(robot, leg, rng):
    """A random full configuration (random chassis pose, random legs and wheels) and the
    leg's velocity / acceleration, with the base and the other legs at rest."""
    m = robot.model
    q = pin.neutral(m)
    base = pin.SE3(pin.rpy.rpyToMatrix(*rng.uniform(-0.4, 0.4, 3)), rng.uniform(-2.0, 2.0, 3))
    q[:7] = pin.SE3ToXYZQUAT(base)
    for i in range(6):
        lo, hi = robot.leg_limits(i)
        q[robot.q_indices(i)] = rng.uniform(lo, hi)
    v = np.zeros(m.nv)
    a = np.zeros(m.nv)
    v[robot.v_indices(leg)] = rng.normal(0.0, 0.5, 6)
    a[robot.v_indices(leg)] = rng.normal(0.0, 1.0, 6)
    return q, v, a, base


@pytest.fixture(scope="module")
def kins(robot):
    return [LegKinematics(robot, i) for i in range(6)]


@pytest.mark.parametrize("leg", range(6))
def test_rnea_gravity_fk_jacobian_match_pinocchio(robot, kins, leg):
    rng = np.random.default_rng(leg)
    m = robot.model
    d = m.createData()
    kin = kins[leg]
    iq, iv = robot.q_indices(leg), robot.v_indices(leg)
    frames = [f"leg{leg}_{n}" for n in ("thigh", "shin", "fork", "foot")]
    for _ in range(5):
        q, v, a, base = _random_state(robot, leg, rng)
        b = base.homogeneous
        ql, vl, al = q[iq], v[iv], a[iv]
        tau = pin.rnea(m, d, q, v, a)[iv]
        np.testing.assert_allclose(
            kin.rnea_function()(ql, vl, al, b).full().ravel(), tau, atol=TOL, rtol=0
        )
        g = pin.computeGeneralizedGravity(m, d, q)[iv]
        np.testing.assert_allclose(kin.gravity_function()(ql, b).full().ravel(), g, atol=TOL)
        # the gradient of the potential energy is an independent route to the same torques
        np.testing.assert_allclose(kin.energy_gravity_function()(ql, b).full().ravel(), g, atol=TOL)
        pin.framesForwardKinematics(m, d, q)
        for name in frames:
            fid = robot.frame_id(name)
            np.testing.assert_allclose(
                kin.frame_position_function(name)(ql, b).full().ravel(),
                d.oMf[fid].translation,
                atol=TOL,
            )
            np.testing.assert_allclose(
                kin.frame_rotation_function(name)(ql, b).full(), d.oMf[fid].rotation, atol=TOL
            )
            jac = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3, iv]
            np.testing.assert_allclose(kin.jacobian_function(name)(ql, b).full(), jac, atol=TOL)


def test_rnea_is_inertia_times_acceleration_plus_bias(robot, kins):
    # M(q) a + h(q, v): the leg block of the full CRBA mass matrix (independent of RNEA)
    rng = np.random.default_rng(7)
    m, d = robot.model, robot.model.createData()
    q, v, a, base = _random_state(robot, 2, rng)
    iv = robot.v_indices(2)
    mass = pin.crba(m, d, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.rnea(m, d, q, v, np.zeros(m.nv))[iv]
    tau = kins[2].rnea_function()(q[robot.q_indices(2)], v[iv], a[iv], base.homogeneous)
    np.testing.assert_allclose(tau.full().ravel(), mass[np.ix_(iv, iv)] @ a[iv] + bias, atol=1e-8)


def test_joint_points_are_geometry_placements(robot, kins):
    rng = np.random.default_rng(3)
    q, _, _, base = _random_state(robot, 0, rng)
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    d = robot.model.createData()
    pin.updateGeometryPlacements(robot.model, d, gm, gd, q)
    names = ["leg0_thigh_0", "leg0_shin_0", "leg0_fork_0", "leg0_wheel_link_0"]
    pts = []
    for n in names:
        go = gm.geometryObjects[gm.getGeometryId(n)]
        pts.append((int(go.parentJoint), go.placement.translation))
    got = kins[0].joint_points(q[robot.q_indices(0)], base.homogeneous, pts).full()
    for k, n in enumerate(names):
        np.testing.assert_allclose(got[:, k], gd.oMg[gm.getGeometryId(n)].translation, atol=TOL)


def test_symbolic_and_numeric_agree(robot, kins):
    kin = kins[1]
    qs = ca.SX.sym("q", 6)
    b = base_matrix(pin.SE3.Identity())
    expr = kin.frame_position(qs, b, "leg1_foot")
    f = ca.Function("f", [qs], [expr])
    q0 = np.full(6, 0.1)
    np.testing.assert_allclose(
        f(q0).full().ravel(), kin.frame_position_function("leg1_foot")(q0, b).full().ravel()
    )
    assert kin.rnea_function() is kin.rnea_function()  # cached


def test_errors(robot, kins):
    with pytest.raises(UnknownName):
        LegKinematics(robot, 6)
    with pytest.raises(UnknownName, match="frame"):
        kins[0].frame_position_function("leg1_foot")  # another leg's frame
    with pytest.raises(UnknownName):
        kins[0].frame_placement(np.zeros(6), np.eye(4), "nope")
    with pytest.raises(InvalidInput):
        base_matrix(np.eye(3))
    with pytest.raises(InvalidInput):
        kins[0].joint_points(
            np.zeros(6), np.eye(4), [(robot.joint_id("leg1_knee_pitch"), [0, 0, 0])]
        )


def test_leg_name_accepted(robot):
    kin = LegKinematics(robot, "leg4")
    assert kin.leg == 4
    assert "leg4_foot" in kin.frame_names
    assert isinstance(ao.trajectory.LegKinematics, type)
