"""Property tests of the feasibility core (hypothesis): random terrains, stances, directions
and margins for solve_foothold, solve_shift and contact_forces.

Nothing but AthleteOptError subclasses may be raised, and every result must satisfy what it
claims, checked independently of the code under test: margins with scipy's convex hull and a
CoM from a fresh Pinocchio data, torques as g(q) - sum J_i^T f_i from Pinocchio's frame
Jacobians, feet on the surface via Terrain.height_at, joint angles within the model's limits
and the foot where forward kinematics puts it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt.errors import AthleteOptError

PROPS = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
TERRAIN_SPECS = [
    ("ledge", 0.45, 2.85, 0.0),
    ("ledge", -0.35, 3.0, 0.0),
    ("ledge", 0.35, 2.9, 0.5),
    ("ramp", 0.2, 1.0, 0.0),
    ("flat", 0.0, 0.0, 0.0),
]
_TERRAINS: dict[int, ao.Terrain] = {}


def terrain_of(k: int) -> ao.Terrain:
    if k not in _TERRAINS:
        kind, a, b, c = TERRAIN_SPECS[k]
        size = (12.0, 12.0)
        if kind == "ledge":
            _TERRAINS[k] = ao.Terrain.ledge(a, b, angle=c, size=size)
        elif kind == "ramp":
            _TERRAINS[k] = ao.Terrain.ramp(a, start=b, size=size)
        else:
            _TERRAINS[k] = ao.Terrain.flat(size=size)
    return _TERRAINS[k]


stances = st.fixed_dictionaries(
    {
        "terrain": st.integers(0, len(TERRAIN_SPECS) - 1),
        "x": st.floats(-0.5, 0.5),
        "y": st.floats(-0.5, 0.5),
        "yaw": st.floats(-0.6, 0.6),
        "hip": st.floats(1.0, 1.6),
        "radius": st.floats(2.1, 2.8),
        "offset": st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)),
    }
)
directions = st.one_of(
    st.floats(-math.pi, math.pi).map(lambda a: (math.cos(a), math.sin(a))),
    st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True)),
)
margins = st.one_of(st.floats(0.0, 2.5), st.floats(allow_nan=True, allow_infinity=True))


def make_stance(robot, spec):
    terrain = terrain_of(spec["terrain"])
    try:
        s = robot.nominal_stance(
            ao.Pose2(spec["x"], spec["y"], spec["yaw"]),
            terrain,
            hip_height=spec["hip"],
            radius=spec["radius"],
        )
        s = s.shifted(np.array([*spec["offset"], 0.0]))
    except AthleteOptError:
        assume(False)
    return terrain, s


def hull_margin(points_xy, c_xy):
    """Signed distance of c to the hull boundary, inside only (else -inf): Qhull facets."""
    hull = ConvexHull(np.asarray(points_xy))
    dist = -(hull.equations[:, :2] @ np.asarray(c_xy) + hull.equations[:, 2])
    return float(dist.min()) if np.all(dist >= 0) else -math.inf


def own_com(robot, q):
    return pin.centerOfMass(robot.model, robot.model.createData(), q).copy()


def check_kinematics(robot, stance, terrain, legs_on_ground):
    q = stance.q
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert np.all(q[7:] >= lo[7:] - 1e-9) and np.all(q[7:] <= hi[7:] + 1e-9)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    for i in range(6):
        fid = robot.model.getFrameId(f"leg{i}_foot", pin.FrameType.BODY)
        assert np.allclose(data.oMf[fid].translation, stance.feet[i], atol=1e-7)
    for i in legs_on_ground:
        assert abs(stance.feet[i, 2] - terrain.height_at(stance.feet[i, :2])) < 1e-6


def own_torques(robot, stance, forces):
    """g(q) - sum_i J_i^T f_i with a fresh Pinocchio data."""
    m = robot.model
    data = m.createData()
    q = stance.q
    tau = pin.computeGeneralizedGravity(m, data, q).copy()
    pin.computeJointJacobians(m, data, q)
    pin.updateFramePlacements(m, data)
    for i in range(6):
        fid = m.getFrameId(f"leg{i}_foot", pin.FrameType.BODY)
        jac = pin.getFrameJacobian(m, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        tau -= jac.T @ forces[i]
    return tau


def check_forces(robot, stance, fr):
    weight = robot.mass * 9.81
    if fr.status in (ao.Status.OK, ao.Status.TORQUE_LIMIT):
        tau = own_torques(robot, stance, fr.forces)
        assert np.max(np.abs(tau[:6])) < 1e-4 * weight  # equilibrium
        assert np.allclose(tau[6:], fr.tau[6:], atol=1e-6 * weight)
        for i in stance.contact_legs:
            f, n = fr.forces[i], stance.normals[i]
            fn = float(f @ n)
            ft = float(np.linalg.norm(f - fn * n))
            assert fn > 0.0 and ft <= fr.mu[i] * fn * (1 + 1e-6) + 1e-6
        util = np.abs(tau[6:]) / robot.effort_limit[6:]
        wheels = {robot.wheel_v_index(i) - 6 for i in range(6)}
        leg_rows = [j for j in range(len(util)) if j not in wheels]  # the 36 leg joints
        if fr.status is ao.Status.OK:
            assert np.all(util[leg_rows] <= 1.0 + 1e-6)
        else:
            assert fr.max_utilization > 1.0


def solve_or_typed_error(solve, robot, stance, leg, terrain, direction, margin):
    """The result, or None after an AthleteOptError that only bad input may cause."""
    try:
        return solve(robot, stance, leg, terrain, direction, margin=margin)
    except AthleteOptError:
        bad = not all(map(math.isfinite, direction)) or not (0.0 <= margin <= 100.0)
        assert bad or np.hypot(*direction) < 1e-9
        return None


@PROPS
@given(spec=stances, leg=st.integers(0, 5), direction=directions, margin=margins)
def test_solve_foothold_answers_are_what_they_claim(robot, spec, leg, direction, margin):
    terrain, stance = make_stance(robot, spec)
    fh = solve_or_typed_error(
        ao.footholds.solve_foothold, robot, stance, leg, terrain, direction, margin
    )
    if fh is None:
        return
    assert isinstance(fh.status, ao.Status)
    assert fh.success == bool(fh.candidates)
    for c in fh.candidates:
        after = c.stance
        assert after.contacts[leg]
        check_kinematics(robot, after, terrain, after.contact_legs)
        com = own_com(robot, after.q)
        own = hull_margin(after.feet[after.contacts, :2], com[:2])
        assert own >= margin - 1e-7 and abs(own - c.margin) < 1e-7
        check_forces(robot, after, c.forces)
        assert c.forces.status is ao.Status.OK


@PROPS
@given(spec=stances, leg=st.integers(0, 5), direction=directions, margin=margins)
def test_solve_shift_answers_are_what_they_claim(robot, spec, leg, direction, margin):
    terrain, stance = make_stance(robot, spec)
    sh = solve_or_typed_error(
        ao.footholds.solve_shift, robot, stance, leg, terrain, direction, margin
    )
    if sh is None:
        return
    if not sh.success:
        assert np.all(sh.shift == 0.0)
        return
    assert np.allclose(sh.stance.feet, stance.feet)  # the feet stay where they are
    assert np.allclose(sh.stance.chassis.translation, stance.chassis.translation + sh.shift)
    check_kinematics(robot, sh.stance, terrain, stance.contact_legs)
    swing = sh.swing_stance
    others = [i for i in stance.contact_legs if i != leg]
    own = hull_margin(swing.feet[others, :2], own_com(robot, swing.q)[:2])
    assert own >= margin - 1e-7
    check_forces(robot, swing, sh.forces)


@PROPS
@given(
    spec=stances,
    lifted=st.sets(st.integers(0, 5), max_size=3),
    mu=st.one_of(st.none(), st.floats(0.0, 1.0)),
    solver=st.sampled_from(["proxqp", "daqp"]),
)
def test_contact_forces_answers_are_what_they_claim(robot, spec, lifted, mu, solver):
    terrain, stance = make_stance(robot, spec)
    s = stance.with_contacts([i not in lifted for i in range(6)])
    fr = ao.stability.contact_forces(robot, s, mu, terrain=terrain, solver=solver)
    check_forces(robot, s, fr)
    if fr.status is ao.Status.UNSTABLE:  # the other backend agrees
        other = "daqp" if solver == "proxqp" else "proxqp"
        assert ao.stability.contact_forces(robot, s, mu, terrain=terrain, solver=other).status is (
            ao.Status.UNSTABLE
        )


@pytest.mark.parametrize("facets", [5000, 65, 0, -3])
def test_contact_forces_never_crashes_on_facets(robot, nominal, facets):
    with pytest.raises(ao.errors.InvalidInput):
        ao.stability.contact_forces(robot, nominal, facets=facets)


@pytest.mark.parametrize("direction", [(1e308, 1e308), (-1e300, 1e300), (3e200, -1.0)])
def test_huge_or_tiny_directions_keep_their_heading(robot, flat, nominal, direction):
    fh = ao.footholds.solve_foothold(robot, nominal, 0, flat, direction)
    d = np.asarray(direction) / np.max(np.abs(direction))
    assert np.allclose(fh.direction, d / np.linalg.norm(d))
