"""Robot model: the URDF through Pinocchio, kinematics checked against forward kinematics."""

from __future__ import annotations

import math
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, UnknownName, Unreachable
from athlete_opt.geometry import convex_hull, se3_from_pose2, signed_distance
from athlete_opt.robot import LEG_JOINTS

ROOT = Path(__file__).resolve().parents[1]


def test_loads_from_installed_package(robot):
    assert robot.urdf_path.is_file()
    assert robot.urdf_path.parent.name == "data"
    assert robot.urdf_path.read_text() == (ROOT / "robot_model" / "athlete.urdf").read_text()


def test_urdf_is_generated_from_the_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location("gen", ROOT / "robot_model" / "generate_urdf.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    assert gen.build_urdf() == (ROOT / "robot_model" / "athlete.urdf").read_text()


def test_dof_counts_and_names(robot):
    m = robot.model
    assert m.nv == 48 and m.nq == 49
    assert m.joints[1].shortname() == "JointModelFreeFlyer"
    for i in range(6):
        for j in (*LEG_JOINTS, "wheel"):
            assert m.existJointName(f"leg{i}_{j}")
        assert robot.frame_id(f"leg{i}_foot") >= 0
    assert len(robot.joint_names()) == 43  # root + 42


def test_total_mass(robot):
    assert robot.mass == pytest.approx(850.0, abs=1e-6)
    d = robot.model.createData()
    pin.computeTotalMass(robot.model, d)
    assert d.mass[0] == pytest.approx(850.0)


def test_limits_are_real(robot):
    m = robot.model
    for i in range(6):
        lo, hi = robot.leg_limits(i)
        assert np.all(lo < hi) and np.all(np.isfinite(lo))
        assert np.all(robot.effort_limit[robot.v_indices(i)] > 0)
        assert np.all(robot.velocity_limit[robot.v_indices(i)] > 0)
    assert np.all(m.effortLimit[6:] > 0)


def test_collision_geometry_uses_capsules(robot):
    kinds = {type(g.geometry) for g in robot.collision_model.geometryObjects}
    assert coal.Capsule in kinds and coal.Cylinder in kinds
    names = [g.name for g in robot.collision_model.geometryObjects]
    assert any("chassis" in n for n in names)
    assert sum("wheel" in n for n in names) == 6


def test_zero_configuration_leg_is_straight_out(robot):
    q = pin.neutral(robot.model)
    g = robot.leg
    full = g.hip_radius + g.hip_offset + g.thigh + g.shin + g.fork + g.wheel_radius
    for i in range(6):
        p = robot.foot_position(q, i)
        a = i * math.pi / 3
        np.testing.assert_allclose(p, [full * math.cos(a), full * math.sin(a), 0.0], atol=1e-9)


def test_hip_positions(robot):
    pose = ao.Pose2(1.0, -2.0, 0.3)
    for i in range(6):
        h = robot.hip_position(i, pose)
        a = 0.3 + i * math.pi / 3
        np.testing.assert_allclose(
            h, [1.0 + 1.375 * math.cos(a), -2.0 + 1.375 * math.sin(a), 0.0], atol=1e-12
        )


def test_foot_frame_matches_fk_of_wheel_axle(robot, nominal):
    # The foot frame sits wheel_radius below the axle when the fork points down.
    robot.forward(nominal.q)
    for i in range(6):
        axle = robot.data.oMi[robot.joint_id(f"leg{i}_wheel")].translation
        np.testing.assert_allclose(
            robot.foot_position(nominal.q, i), axle - [0, 0, robot.leg.wheel_radius], atol=1e-9
        )


CHASSIS = se3_from_pose2(ao.Pose2(0.2, -0.1, 0.35), 1.3)


@settings(max_examples=60, deadline=None)
@given(
    leg=st.integers(0, 5),
    r=st.floats(1.9, 3.4),
    da=st.floats(-0.6, 0.6),
    z=st.floats(-0.4, 0.4),
    tilt=st.floats(0.0, 0.35),
    tilt_dir=st.floats(-math.pi, math.pi),
)
def test_ik_round_trip(robot, leg, r, da, z, tilt, tilt_dir):
    a = 0.35 + leg * math.pi / 3 + da
    target = np.array([0.2 + r * math.cos(a), -0.1 + r * math.sin(a), z])
    normal = np.array(
        [math.sin(tilt) * math.cos(tilt_dir), math.sin(tilt) * math.sin(tilt_dir), math.cos(tilt)]
    )
    for n in (None, normal):
        try:
            qleg = robot.leg_ik(leg, CHASSIS, target, normal=n)
        except Unreachable:
            continue
        q = robot.configuration(CHASSIS, np.zeros((6, 6)))
        q[robot.q_indices(leg)] = qleg
        lo, hi = robot.leg_limits(leg)
        assert np.all(qleg >= lo - 1e-9) and np.all(qleg <= hi + 1e-9)
        robot.forward(q)
        foot = robot.data.oMf[robot.frame_id(f"leg{leg}_foot")]
        assert np.linalg.norm(foot.translation - target) < 1e-3
        up = np.array([0.0, 0.0, 1.0]) if n is None else n
        # the foot frame's z axis is the fork's upward direction
        np.testing.assert_allclose(foot.rotation[:, 2], up, atol=1e-6)


def test_ik_nominal_targets_always_solvable(robot):
    for i in range(6):
        xy = robot.nominal_foot_xy(ao.Pose2(0.2, -0.1, 0.35))[i]
        robot.leg_ik(i, CHASSIS, np.array([xy[0], xy[1], 0.0]))


@pytest.mark.parametrize("dist", [4.5, 6.0, 10.0])
def test_ik_unreachable_reports_miss(robot, dist):
    target = np.array([0.2 + dist * math.cos(0.35), -0.1 + dist * math.sin(0.35), 0.0])
    with pytest.raises(Unreachable) as exc:
        robot.leg_ik(0, CHASSIS, target)
    hip = robot.hip_position(0, CHASSIS)
    ankle = target + [0, 0, robot.leg.fork + robot.leg.wheel_radius]
    d = np.linalg.norm(
        ankle
        - hip
        - robot.leg.hip_offset * (ankle - hip) / np.linalg.norm((ankle - hip)[:2]) * [1, 1, 0]
    )
    assert exc.value.miss > 0
    assert exc.value.miss == pytest.approx(d - robot.leg.thigh - robot.leg.shin, abs=0.05)
    assert "out of reach" in str(exc.value)


def test_ik_joint_limit_is_unreachable(robot):
    # Straight behind the hip (inside the chassis): needs hip yaw beyond +-60 deg.
    target = np.array([0.2, -0.1, 0.0]) + 1.2 * np.array([math.cos(0.35 + 2.0), math.sin(2.35), 0])
    with pytest.raises(Unreachable):
        robot.leg_ik(0, CHASSIS, target)


def test_bad_names_list_valid(robot):
    with pytest.raises(UnknownName, match="leg0"):
        robot.leg_index(7)
    with pytest.raises(UnknownName, match="valid"):
        robot.joint_id("leg9_knee")
    with pytest.raises(UnknownName):
        robot.frame_id("nope")
    assert robot.leg_index("leg4") == 4
    with pytest.raises(InvalidInput):
        robot.leg_ik(0, CHASSIS, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(InvalidInput):
        robot.leg_ik(0, CHASSIS, np.zeros(2))
    with pytest.raises(InvalidInput):
        ao.AthleteModel.load("/no/such/file.urdf")


def test_reach_polygon_is_reachable_inner_approximation(robot):
    rng = np.random.default_rng(1)
    for leg in (0, 3):
        poly = robot.reach_polygon(leg, CHASSIS, 0.0)
        assert poly.shape[0] >= 3
        lo, hi = poly.min(0), poly.max(0)
        n_in = 0
        while n_in < 300:
            p = rng.uniform(lo, hi)
            if signed_distance(poly, p) < 0:
                continue
            n_in += 1
            robot.leg_ik(leg, CHASSIS, np.array([p[0], p[1], 0.0]))  # must not raise
        # the nominal foothold is inside
        nom = robot.nominal_foot_xy(ao.Pose2(0.2, -0.1, 0.35))[leg]
        assert signed_distance(poly, nom) > 0
        np.testing.assert_allclose(convex_hull(poly), poly)


def test_reach_polygon_empty_out_of_reach(robot):
    assert robot.reach_polygon(0, CHASSIS, -5.0).shape == (0, 2)


def test_foot_jacobian_matches_finite_differences(robot, nominal):
    q = nominal.q
    jac = robot.foot_jacobian(q, 2)
    eps = 1e-6
    fd = np.zeros_like(jac)
    for k in range(robot.model.nv):
        dv = np.zeros(robot.model.nv)
        dv[k] = eps
        fd[:, k] = (
            robot.foot_position(pin.integrate(robot.model, q, dv), 2)
            - robot.foot_position(pin.integrate(robot.model, q, -dv), 2)
        ) / (2 * eps)
    np.testing.assert_allclose(jac, fd, atol=1e-6)


def test_scalar_and_batch_ik_agree(robot):
    rng = np.random.default_rng(3)
    for leg in range(6):
        nom = robot.nominal_foot_xy(ao.Pose2(0.2, -0.1, 0.35))[leg]
        pts = np.column_stack([nom + rng.uniform(-0.8, 0.8, (40, 2)), rng.uniform(-0.3, 0.3, 40)])
        qb, _, ok = robot.leg_ik_batch(leg, CHASSIS, pts)
        for k in range(len(pts)):
            if ok[k]:
                np.testing.assert_allclose(robot.leg_ik(leg, CHASSIS, pts[k]), qb[k], atol=1e-12)
            else:
                with pytest.raises(Unreachable):
                    robot.leg_ik(leg, CHASSIS, pts[k])


# ---------------------------------------------------------------------------------------------
# bad numbers get a typed error (issue 14): never a raw TypeError
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"normal": np.zeros(3)},
        {"normal": np.array([np.nan, 0.0, 1.0])},
        {"normal": np.ones(2)},
        {"heading": math.nan},
        {"heading": math.inf},
        {"heading": "north"},
    ],
)
def test_leg_ik_rejects_bad_normal_and_heading(robot, nominal, kwargs):
    target = nominal.feet[0]
    with pytest.raises(InvalidInput):
        robot.leg_ik(0, nominal.chassis, target, **kwargs)
    with pytest.raises(InvalidInput):
        robot.leg_ik_batch(0, nominal.chassis, target[None], **kwargs)


def test_leg_ik_of_a_nan_chassis_is_a_typed_error(robot, nominal):
    bad = pin.SE3(np.eye(3), np.array([np.nan, 0.0, 1.3]))
    with pytest.raises(InvalidInput):
        robot.leg_ik(0, bad, nominal.feet[0])


@pytest.mark.parametrize("value", [math.nan, math.inf, -1.0, 0.0, "high"])
def test_nominal_stance_rejects_bad_heights_and_radii(robot, flat, value):
    with pytest.raises(InvalidInput):
        robot.nominal_stance(ao.Pose2(0, 0, 0), flat, hip_height=value)
    with pytest.raises(InvalidInput):
        robot.nominal_stance(ao.Pose2(0, 0, 0), flat, radius=value)


@pytest.mark.parametrize("quat", [[0, 0, 0, 0], [0, 0, 0, 2.0], [0.1, 0, 0, 0.5]])
def test_stance_from_q_rejects_a_non_unit_quaternion(robot, nominal, quat):
    q = nominal.q.copy()
    q[3:7] = quat
    with pytest.raises(InvalidInput):
        robot.stance_from_q(q)


def test_legs_ik_batch_equals_leg_by_leg(robot, nominal):
    rng = np.random.default_rng(3)
    targets = nominal.feet[:, None, :] + rng.normal(scale=0.3, size=(6, 5, 3))
    q, miss, ok = robot.legs_ik_batch(nominal.chassis, targets)
    for i in range(6):
        qi, mi, oki = robot.leg_ik_batch(i, nominal.chassis, targets[i])
        assert np.allclose(q[i], qi, atol=1e-12)
        assert np.allclose(miss[i], mi, atol=1e-12)
        assert np.array_equal(ok[i], oki)
        for k in np.flatnonzero(ok[i]):  # forward kinematics puts the foot on the target
            full = nominal.q.copy()
            full[robot.q_indices(i)] = q[i, k]
            assert np.allclose(robot.foot_position(full, i), targets[i, k], atol=1e-9)


# ---------------------------------------------------------------------- the chassis' shape
def _urdf_chassis_collision(path: Path) -> tuple[float, float, float] | None:
    """Radius, length and origin z [m] of the chassis link's collision cylinder, from the XML."""
    import xml.etree.ElementTree as ET

    link = next(e for e in ET.parse(path).getroot().iter("link") if e.get("name") == "chassis")
    col = link.find("collision")
    if col is None:
        return None
    cyl = col.find("geometry/cylinder")
    origin = col.find("origin")
    z = float(origin.get("xyz").split()[2]) if origin is not None else 0.0
    return float(cyl.get("radius")), float(cyl.get("length")), z


def test_chassis_shape_is_the_urdf_collision_cylinder(robot):
    radius, length, z = _urdf_chassis_collision(robot.urdf_path)
    shape = robot.chassis_shape()
    assert shape.from_urdf
    assert shape.radius == pytest.approx(radius, abs=1e-12)
    assert shape.half_height == pytest.approx(0.5 * length, abs=1e-12)
    assert shape.center_z == pytest.approx(z, abs=1e-12)
    assert shape.depth == pytest.approx(0.5 * length - z, abs=1e-12)
    # the collision body is not the (wider) visual one, nor the hip circle
    assert shape.radius < robot.leg.hip_radius
    assert robot.chassis_shape() is shape  # looked up once


def test_every_belly_check_reads_the_one_chassis_shape(robot):
    from athlete_opt.executive import drift
    from athlete_opt.footholds import shift
    from athlete_opt.moves import recentre

    shape = robot.chassis_shape()
    assert recentre._chassis_shape(robot) == (shape.radius, shape.depth)
    assert shift._chassis_shape(robot) == (shape.radius, shape.depth)
    # the executive's belly test: the belly 0.05 m over flat ground is low for a 0.1 m
    # clearance, 0.15 m over it is not
    flat = ao.Terrain.flat(size=(10.0, 10.0))
    low = pin.SE3(np.eye(3), np.array([0.0, 0.0, shape.depth + 0.05]))
    high = pin.SE3(np.eye(3), np.array([0.0, 0.0, shape.depth + 0.15]))
    assert drift._belly_low(robot, flat, low, 0.0, 0.1)
    assert not drift._belly_low(robot, flat, high, 0.0, 0.1)


def test_chassis_shape_follows_an_edited_urdf_and_falls_back_without_one(robot, tmp_path):
    text = robot.urdf_path.read_text()
    old = '<origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="1.15" length="0.35"/>'
    assert text.count(old) == 1
    raised = tmp_path / "raised.urdf"
    new = '<origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="1.0" length="0.3"/>'
    raised.write_text(text.replace(old, new))
    s2 = ao.AthleteModel.load(raised).chassis_shape()
    assert _urdf_chassis_collision(raised) == pytest.approx((1.0, 0.3, 0.05))
    assert (s2.radius, s2.half_height, s2.center_z) == pytest.approx((1.0, 0.15, 0.05))
    assert s2.depth == pytest.approx(0.10)
    # no chassis collision at all: the documented fallback (the hip circle, 0.175 m)
    link_start = text.index('<link name="chassis">')
    link_end = text.index("</link>", link_start)
    block = text[link_start:link_end]
    col = block[block.index("<collision>") : block.index("</collision>") + len("</collision>")]
    bare = tmp_path / "bare.urdf"
    bare.write_text(text[:link_start] + block.replace(col, "") + text[link_end:])
    r3 = ao.AthleteModel.load(bare)
    s3 = r3.chassis_shape()
    assert not s3.from_urdf
    assert s3.radius == pytest.approx(r3.leg.hip_radius)
    assert s3.depth == pytest.approx(ao.robot.CHASSIS_FALLBACK_HALF_HEIGHT)
    # the fallback disc reaches the hips: a rock under the rim, 1.3 m out, is under the body
    z = np.zeros((101, 101))
    xs = np.linspace(-5, 5, 101)
    z[np.ix_(np.abs(xs) < 0.06, np.abs(xs - 1.3) < 0.06)] = 0.5
    rock = ao.Terrain.from_array(z, resolution=0.1, origin=(-5.0, -5.0))
    from athlete_opt.executive import drift

    chassis = pin.SE3(np.eye(3), np.array([0.0, 0.0, s3.depth + 0.3]))
    assert drift._belly_low(r3, rock, chassis, 0.0, 0.1)
