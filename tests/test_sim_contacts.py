"""The wheel contact law against an independent derivation on an inclined plane.

The expected wrench is worked out here from the geometry alone (the lowest point of the rim
circle over the plane, the Kelvin-Voigt normal force on the material point's velocity, the
first bristle step, the wrench about the wheel centre in the wheel frame), never from the
code under test. Also checked: the simulator's loop (the law on views of Pinocchio's data)
gives the contact forces the array entry point gives for the same wheel placements.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.sim import ContactParams, HeightField, WheelContacts

SLOPE = math.radians(12.0)
RADIUS = 0.3


@pytest.fixture(scope="module")
def plane():
    # the plane z = tan(SLOPE) x everywhere on the map (the kink is off the map)
    return ao.Terrain.ramp(SLOPE, start=-30.0, size=(6.0, 6.0), resolution=0.1)


def _height(x: float) -> float:
    return math.tan(SLOPE) * (x + 30.0)


def _expected(rot, centre, v_lin, w_ang, prm: ContactParams, dt: float, mu: float):
    """Wrench ``[f; tau]`` (wheel frame) of one step from a released bristle."""
    n = np.array([-math.sin(SLOPE), 0.0, math.cos(SLOPE)])  # the plane's upward normal
    u, w = rot[:, 0], rot[:, 2]  # the rim circle spans the wheel's x and z axes
    theta = math.atan2(-(n @ w), -(n @ u))  # the rim point lowest along n
    p = centre + RADIUS * (math.cos(theta) * u + math.sin(theta) * w)
    pen = (_height(p[0]) - p[2]) * n[2]
    vel = rot @ v_lin + np.cross(rot @ w_ang, p - centre)  # world velocity of the rim point
    vn = vel @ n
    fn = max(0.0, prm.stiffness * pen - prm.damping * vn)
    vt = vel - vn * n
    bristle = vt * dt  # released before the step, stretched by the slip over it
    ft = -prm.tangential_stiffness * bristle - prm.tangential_damping * vt
    if np.linalg.norm(ft) > mu * fn:
        ft *= mu * fn / np.linalg.norm(ft)
    f = ft + fn * n
    return np.concatenate([rot.T @ f, rot.T @ np.cross(p - centre, f)]), pen


def test_contact_wrench_matches_the_geometry(plane):
    prm = ContactParams()
    rng = np.random.default_rng(3)
    dt = 1e-3
    checked = 0
    for _ in range(40):
        # a wheel roughly upright (fork tilted up to ~25 deg), its centre a rim radius above
        # the plane minus up to 2 cm of penetration
        rot = pin.rpy.rpyToMatrix(*rng.uniform([-0.4, -3.0, -3.0], [0.4, 3.0, 3.0]))
        x, y = rng.uniform(-2.0, 2.0, 2)
        centre = np.array([x, y, 0.0])
        centre[2] = _height(x) + RADIUS * rng.uniform(0.93, 1.05)
        v_lin = rng.normal(0.0, 0.05, 3)
        w_ang = rng.normal(0.0, 0.3, 3)
        hom = np.tile(np.eye(4), (6, 1, 1))
        hom[:, :3, :3] = rot
        hom[:, :3, 3] = centre + np.arange(6)[:, None] * np.array([0.0, 0.5, 0.0])
        centre_0 = hom[0, :3, 3]
        cont = WheelContacts(HeightField(plane), np.full(6, RADIUS), prm)
        # a first step at rest finds the plane's normal (the rim point follows the last
        # normal) and leaves the bristles released (no slip at rest)
        cont.compute(hom, np.zeros((6, 6)), dt)
        vel = np.tile(np.concatenate([v_lin, w_ang]), (6, 1))
        got = cont.compute(hom, vel, dt)[0].copy()
        want, pen = _expected(rot, centre_0, v_lin, w_ang, prm, dt, float(plane.friction[0, 0]))
        if pen <= 0.0:
            np.testing.assert_array_equal(got, np.zeros(6))
            continue
        checked += 1
        scale = max(1.0, np.abs(want).max())
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-6 * scale)
    assert checked >= 15  # most draws are in contact


def test_the_bound_loop_reads_and_writes_pinocchio_data(robot, nominal, flat):
    # the simulator's entry point reads the wheels through views of a Pinocchio Data and
    # writes the external forces ABA reads; the array entry point gets copies: same wrenches
    m = robot.model
    d = m.createData()
    rng = np.random.default_rng(0)
    q = nominal.q.copy()
    q[2] -= 0.01  # 1 cm into the ground
    ids = [robot.joint_id(f"leg{i}_wheel") for i in range(6)]
    fext = pin.StdVec_Force()
    for _ in range(m.njoints):
        fext.append(pin.Force.Zero())
    radii = np.full(6, robot.leg.wheel_radius)
    bound = WheelContacts(HeightField(flat), radii, ContactParams())
    bound.bind([d.oMi[j] for j in ids], [d.v[j] for j in ids], [fext[j] for j in ids])
    bound.set_dt(1e-3)
    arrays = WheelContacts(HeightField(flat), radii, ContactParams())
    for _ in range(3):  # the views must follow the data as it changes
        v = rng.normal(0.0, 0.05, m.nv)
        pin.forwardKinematics(m, d, q, v)
        bound.step()
        hom = np.array([d.oMi[j].homogeneous for j in ids])
        vel = np.array([d.v[j].vector for j in ids])
        want = arrays.compute(hom, vel, 1e-3)
        got = np.array([fext[j].vector for j in ids])
        np.testing.assert_array_equal(got, want)
        q = pin.integrate(m, q, 1e-3 * v)
    # 1 cm of compression on each wheel at the contact stiffness (give or take the damping)
    fz = bound.normal_forces
    assert np.all(fz > 0.5 * ContactParams().stiffness * 0.01)
    for j in range(m.njoints):  # nothing else was written
        if j not in ids:
            assert not fext[j].vector.any()
