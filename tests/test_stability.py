"""Stability: support polygon, margin and the contact-force QP, checked independently.

Independent checks: margins against scipy's convex hull, equilibrium against the sum of forces
and of moments about the CoM, joint torques against Pinocchio's gravity minus J^T f with frame
Jacobians computed here, friction against the true Coulomb cone.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.stability import (
    DEFAULT_MU,
    ForceResult,
    contact_forces,
    friction_pyramid,
    hull_margin,
    solve_qp_problem,
    support_margin,
    support_polygon,
)

BACKENDS = [s for s in ("proxqp", "daqp", "osqp", "clarabel") if s in qpsolvers.available_solvers]
G = 9.81


def scipy_margin(points_xy: np.ndarray, c_xy: np.ndarray) -> float:
    """Signed distance to the hull boundary via scipy (Qhull): min over facets inside."""
    hull = ConvexHull(points_xy)
    eq = hull.equations  # n . x + d <= 0 inside, |n| = 1
    dist = -(eq[:, :2] @ c_xy + eq[:, 2])
    if np.all(dist >= 0):
        return float(dist.min())
    v = points_xy[hull.vertices]
    best = math.inf
    for k in range(len(v)):
        a, b = v[k], v[(k + 1) % len(v)]
        t = np.clip(np.dot(c_xy - a, b - a) / np.dot(b - a, b - a), 0, 1)
        best = min(best, float(np.linalg.norm(c_xy - (a + t * (b - a)))))
    return -best


def stance_at(robot, terrain, radius=None, hip=None, pose=(0.0, 0.0, 0.0)):
    return robot.nominal_stance(ao.Pose2(*pose), terrain, hip_height=hip, radius=radius)


@pytest.fixture(scope="module")
def spread_far(robot, flat):
    return stance_at(robot, flat, radius=3.75, hip=0.56)


@pytest.fixture(scope="module")
def ramp():
    return ao.Terrain.ramp(math.radians(15.0), start=-20.0)


# ------------------------------------------------------------------------- support polygon


def test_support_polygon_and_margin_of_the_nominal_hexagon(robot, nominal):
    poly = support_polygon(nominal)
    assert poly.shape == (6, 2)
    c = nominal.com[:2]
    expected = scipy_margin(nominal.feet[:, :2], c)
    assert support_margin(nominal) == pytest.approx(expected, abs=1e-9)
    # the hexagon's apothem 2.5 cos 30 deg, the CoM at the centre
    assert support_margin(nominal) == pytest.approx(2.5 * math.cos(math.pi / 6), abs=0.01)
    lifted = nominal.lifted(0)
    assert support_polygon(lifted).shape == (5, 2)
    assert support_margin(lifted) == pytest.approx(
        scipy_margin(lifted.feet[lifted.contacts, :2], lifted.com[:2]), abs=1e-9
    )
    assert support_margin(lifted) == pytest.approx(1.25, abs=0.02)


def test_margin_sign_outside_and_degenerate(robot, nominal):
    c = np.array([4.0, 0.0, 1.0])
    m = support_margin(nominal, com=c)
    assert m < 0
    assert m == pytest.approx(scipy_margin(nominal.feet[:, :2], c[:2]), abs=1e-9)
    two = nominal.with_contacts([1, 1, 0, 0, 0, 0])
    assert support_polygon(two).shape[0] == 2
    assert support_margin(two) < 0
    none = nominal.with_contacts([0] * 6)
    assert support_margin(none) == -math.inf
    assert hull_margin(np.zeros((0, 2)), np.zeros(2)) == -math.inf


@pytest.mark.parametrize("seed", range(5))
def test_margin_matches_scipy_on_random_stances(robot, flat, seed):
    rng = np.random.default_rng(seed)
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), flat)
    feet = st.feet.copy()
    feet[:, :2] += rng.uniform(-0.4, 0.4, (6, 2))
    st = ao.Stance.from_feet(robot, st.chassis, feet)
    contacts = rng.random(6) > 0.3
    contacts[:3] = True
    st = st.with_contacts(contacts)
    for com in (st.com[:2], rng.uniform(-3, 3, 2)):
        assert support_margin(st, com=com) == pytest.approx(
            scipy_margin(st.feet[contacts, :2], com), abs=1e-9
        )


def test_margin_rejects_bad_com(nominal):
    with pytest.raises(InvalidInput):
        support_margin(nominal, com=np.array([np.nan, 0.0]))
    with pytest.raises(InvalidInput):
        support_margin(nominal, com=np.zeros(4))
    with pytest.raises(InvalidInput):
        hull_margin(np.zeros((3, 4)), np.zeros(2))


# ------------------------------------------------------------------------- contact forces


def pinocchio_tau(robot, q, forces):
    """g(q) - sum J_i^T f_i with frame Jacobians computed here (not robot.foot_jacobian)."""
    model = robot.model
    data = model.createData()
    g = pin.computeGeneralizedGravity(model, data, q).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    tau = g.copy()
    for i in range(6):
        fid = model.getFrameId(f"leg{i}_foot", pin.FrameType.BODY)
        jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        tau -= jac.T @ forces[i]
    return tau, data


def check_equilibrium(robot, stance, fr, tol_f=1e-3, tol_m=1e-3):
    q = stance.q
    f = fr.forces
    assert f.shape == (6, 3)
    assert np.all(f[~stance.contacts] == 0.0)
    # sum of forces = weight
    np.testing.assert_allclose(f.sum(axis=0), [0.0, 0.0, robot.mass * G], atol=tol_f)
    # moments about the CoM vanish (foot points by forward kinematics, CoM by Pinocchio)
    model = robot.model
    data = model.createData()
    com = pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    moment = np.zeros(3)
    for i in range(6):
        p = data.oMf[model.getFrameId(f"leg{i}_foot", pin.FrameType.BODY)].translation
        moment += np.cross(p - com, f[i])
    np.testing.assert_allclose(moment, 0.0, atol=tol_m)
    # torques recomputed with Pinocchio
    tau, _ = pinocchio_tau(robot, q, f)
    np.testing.assert_allclose(fr.tau, tau, atol=1e-6)
    np.testing.assert_allclose(tau[:6], 0.0, atol=1e-3)
    assert fr.residual < 1e-3


def check_friction(stance, fr, mu, min_normal=50.0):
    for i in stance.contact_legs:
        n = stance.normals[i]
        fn = fr.forces[i] @ n
        ft = np.linalg.norm(fr.forces[i] - fn * n)
        assert fn >= min_normal - 1e-4
        assert ft <= mu * fn + 1e-4


def check_limits(robot, stance, fr):
    lim = robot.model.effortLimit
    legs = np.concatenate([robot.v_indices(i) for i in range(6)])
    assert np.all(np.abs(fr.tau[legs]) <= lim[legs] * (1 + 1e-6) + 1e-6)
    # the locked wheel's brake: moment of the contact force about the axle, recomputed here
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, stance.q)
    for i in range(6):
        jid = model.getJointId(f"leg{i}_wheel")
        axis = data.oMi[jid].rotation[:, 1]
        p = data.oMf[model.getFrameId(f"leg{i}_foot", pin.FrameType.BODY)].translation
        brake = -np.cross(axis, p - data.oMi[jid].translation) @ fr.forces[i]
        assert fr.wheel_torque[i] == pytest.approx(brake, abs=1e-6)
        assert abs(brake) <= lim[robot.wheel_v_index(i)] * (1 + 1e-6)


@pytest.mark.parametrize("solver", BACKENDS)
def test_nominal_equilibrium_torques_and_friction(robot, nominal, solver):
    fr = contact_forces(robot, nominal, solver=solver)
    assert isinstance(fr, ForceResult)
    assert fr.status is ao.Status.OK and fr.success
    check_equilibrium(robot, nominal, fr)
    check_friction(nominal, fr, DEFAULT_MU)
    check_limits(robot, nominal, fr)
    # robot_model/README.md: min-max utilisation 0.30 with six feet (mu = 0.5)
    assert fr.max_utilization == pytest.approx(0.30, abs=0.02)
    assert fr.solve_time > 0 and fr.build_time > 0
    assert fr.solver == solver


@pytest.mark.parametrize("solver", BACKENDS)
def test_one_leg_lifted(robot, nominal, solver):
    st = nominal.lifted(0, 0.3)
    fr = contact_forces(robot, st, solver=solver)
    assert fr.success
    check_equilibrium(robot, st, fr)
    check_friction(st, fr, DEFAULT_MU)
    check_limits(robot, st, fr)
    assert np.all(fr.forces[0] == 0.0)
    assert fr.max_utilization == pytest.approx(0.55, abs=0.02)  # robot_model/README.md


def test_backends_agree(robot, nominal):
    st = nominal.lifted(2, 0.3)
    ref = contact_forces(robot, st, solver="daqp" if "daqp" in BACKENDS else BACKENDS[0])
    for solver in BACKENDS:
        fr = contact_forces(robot, st, solver=solver)
        assert fr.max_utilization == pytest.approx(ref.max_utilization, abs=1e-5)
        np.testing.assert_allclose(fr.forces, ref.forces, atol=0.5)  # N, of ~2000 N


def test_quadratic_objective(robot, nominal):
    st = nominal.lifted(0)
    fr = contact_forces(robot, st, objective="quadratic")
    assert fr.success
    check_equilibrium(robot, st, fr)
    check_limits(robot, st, fr)
    minmax = contact_forces(robot, nominal.lifted(0))
    assert fr.max_utilization >= minmax.max_utilization - 1e-6


def test_slope_uses_normal_frames(robot, ramp):
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), ramp)
    assert not np.allclose(st.normals[:, 2], 1.0)
    fr = contact_forces(robot, st, mu=0.6)
    assert fr.success
    check_equilibrium(robot, st, fr)
    check_friction(st, fr, 0.6)
    # gravity is vertical, the normals are not: friction (tangential force) holds the robot
    ft = [np.linalg.norm(f - (f @ n) * n) for f, n in zip(fr.forces, st.normals, strict=True)]
    assert max(ft) > 100.0


def test_wide_stance_is_geometrically_stable_but_torque_limited(robot, spread_far):
    assert support_margin(spread_far) > 3.0
    fr = contact_forces(robot, spread_far)
    assert fr.status is ao.Status.TORQUE_LIMIT and not fr.success
    assert fr.max_utilization > 1.0
    assert fr.message and "effort limit" in fr.message
    check_equilibrium(robot, spread_far, fr)  # the least-loaded distribution is returned
    quad = contact_forces(robot, spread_far, objective="quadratic")
    assert quad.status is ao.Status.TORQUE_LIMIT
    assert quad.relaxed_problem is not None and quad.relaxed_solution is not None


def test_unstable_when_the_com_is_outside(robot, nominal):
    st = nominal.with_contacts([1, 1, 0, 0, 0, 0])
    for objective in ("min_max", "quadratic"):
        fr = contact_forces(robot, st, objective=objective)
        assert fr.status is ao.Status.UNSTABLE
        assert np.all(fr.forces == 0.0)
        assert "balance gravity" in fr.message
        np.testing.assert_allclose(fr.tau, robot.gravity(st.q))
    fr = contact_forces(robot, nominal.with_contacts([0] * 6))
    assert fr.status is ao.Status.UNSTABLE and "no foot" in fr.message


def test_friction_from_the_terrain_layer(robot):
    steep = ao.Terrain.ramp(math.radians(20.0), start=-20.0)
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), steep)
    icy = steep.with_layers(friction=0.1)
    fr = contact_forces(robot, st, terrain=icy)
    assert fr.status is ao.Status.UNSTABLE
    np.testing.assert_allclose(fr.mu, 0.1)
    assert contact_forces(robot, st, terrain=steep).success  # default layer: 0.8
    assert contact_forces(robot, st, mu=0.8, terrain=icy).success  # explicit mu wins


def test_friction_pyramid_is_inside_the_cone():
    rng = np.random.default_rng(1)
    for facets in (3, 4, 8):
        n = rng.normal(size=3)
        n[2] = abs(n[2]) + 1.0
        n /= np.linalg.norm(n)
        rows = friction_pyramid(n, 0.5, facets)
        f = rng.normal(size=(4000, 3)) * 3.0
        inside = np.all(f @ rows.T <= 0, axis=1)
        fn = f[inside] @ n
        ft = np.linalg.norm(f[inside] - fn[:, None] * n, axis=1)
        assert inside.sum() > 50
        assert np.all(ft <= 0.5 * fn + 1e-9)


def test_problem_is_kept_and_can_be_resolved(robot, nominal):
    fr = contact_forces(robot, nominal)
    prob = fr.problem
    assert isinstance(prob, qpsolvers.Problem)
    n = 3 * 6 + 1  # forces + t
    assert prob.P.shape == (n, n) and prob.A.shape == (6, n)
    out = solve_qp_problem(prob, BACKENDS[-1])
    assert out.status is ao.Status.OK
    np.testing.assert_allclose(out.solution.x[:-1] * fr.force_scale, fr.forces.ravel(), atol=0.5)
    # the kept problem of the direct (stacked) path goes through qpsolvers' own wrappers too
    for solver in [s for s in ("daqp", "proxqp") if s in qpsolvers.available_solvers]:
        fs = contact_forces(robot, nominal, solver=solver)
        sol = qpsolvers.solve_problem(fs.problem, solver=solver)
        assert sol.found
        np.testing.assert_allclose(sol.x[:-1] * fs.force_scale, fs.forces.ravel(), atol=0.5)
        again = contact_forces(robot, nominal, solver=solver)  # shared parts left intact
        np.testing.assert_array_equal(again.forces, fs.forces)


def test_bad_inputs(robot, nominal):
    with pytest.raises(UnknownName, match="proxqp"):
        contact_forces(robot, nominal, solver="nope")
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, mu=-1.0)
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, mu=np.ones(3))
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, facets=2)
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, objective="fastest")
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, min_normal=-1.0)
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, q=np.zeros(3))
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, regularization=0.0)
    with pytest.raises(InvalidInput):
        friction_pyramid(np.zeros(3), 0.5)
    off = ao.Terrain.flat(size=(2.0, 2.0))
    with pytest.raises(InvalidInput, match="off the terrain"):
        contact_forces(robot, nominal, terrain=off)


def test_all_names_exist():
    import athlete_opt.stability as stab

    assert stab.__all__ == sorted(stab.__all__)
    for name in stab.__all__:
        assert hasattr(stab, name)


# ------------------------------------------------------------------------- the QP helper


def small_qp(h=1.0):
    return qpsolvers.Problem(np.eye(2), -np.ones(2), np.array([[1.0, 1.0]]), np.array([h]))


@pytest.mark.parametrize("solver", BACKENDS)
def test_solve_qp_problem_statuses(solver):
    out = solve_qp_problem(small_qp(), solver)
    assert out.status is ao.Status.OK and out.solution.found
    np.testing.assert_allclose(out.solution.x, [0.5, 0.5], atol=1e-6)
    infeasible = qpsolvers.Problem(
        np.eye(2), np.zeros(2), np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0])
    )
    bad = solve_qp_problem(infeasible, solver)
    assert bad.status in (ao.Status.INFEASIBLE, ao.Status.ITERATION_LIMIT)
    assert not bad.solution.found and bad.message


def test_solve_qp_problem_failures_are_statuses():
    err = solve_qp_problem(small_qp(), "proxqp", settings={"no_such_setting": 1})
    assert err.status is ao.Status.SOLVER_ERROR and "proxqp failed" in err.message
    few = solve_qp_problem(
        small_qp(), "proxqp", settings={"max_iter": 1, "primal_infeasibility_solving": False}
    )
    assert few.status is ao.Status.ITERATION_LIMIT and not few.solution.found
    if "osqp" in BACKENDS:  # a loose "solved" point is caught by our feasibility check
        loose = solve_qp_problem(
            small_qp(0.2),
            "osqp",
            settings={"eps_abs": 0.5, "eps_rel": 0.5, "polishing": False, "max_iter": 2},
            feasibility_tol=1e-12,
        )
        assert loose.status is ao.Status.SOLVER_ERROR and "violating" in loose.message
    with pytest.raises(UnknownName):
        solve_qp_problem(small_qp(), "cplex-9000")


# ---------------------------------------------------------------------------------------------
# issue 14: the same status on every backend; bad input a typed error
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("solver", BACKENDS)
def test_torque_limited_stance_has_the_same_status_on_every_backend(robot, spread_far, solver):
    fr = contact_forces(robot, spread_far, solver=solver)
    assert fr.status is ao.Status.TORQUE_LIMIT
    check_equilibrium(robot, spread_far, fr)


def _vertical_tripod_forces(stance, legs):
    """Independent: vertical forces of three feet holding the CoM (a 3x3 linear solve)."""
    xy = stance.feet[list(legs), :2]
    a = np.vstack([np.ones(3), xy.T])  # sum f = W, sum f x = W c_x, sum f y = W c_y
    w = stance.robot.mass * G
    return np.linalg.solve(a, w * np.array([1.0, stance.com[0], stance.com[1]]))


@pytest.mark.parametrize("solver", BACKENDS)
def test_frictionless_tripod_is_held_by_vertical_forces_on_every_backend(robot, nominal, solver):
    legs = (0, 2, 4)
    tripod = nominal.with_contacts([i in legs for i in range(6)])
    fz = _vertical_tripod_forces(tripod, legs)
    assert np.all(fz > 50.0)  # vertical forces alone hold it: never UNSTABLE
    statuses = {contact_forces(robot, tripod, mu=0.0, solver=solver).status for _ in range(3)}
    assert len(statuses) == 1 and statuses.pop() in (ao.Status.OK, ao.Status.TORQUE_LIMIT)


def test_cantilevered_stance_is_unstable_on_every_backend(robot, nominal):
    # two neighbouring feet: the CoM is off their segment, no forces can hold it
    two = nominal.with_contacts([i in (0, 1) for i in range(6)])
    for solver in BACKENDS:
        assert contact_forces(robot, two, solver=solver).status is ao.Status.UNSTABLE


@pytest.mark.parametrize(
    "kwargs",
    [
        {"facets": 5000},
        {"facets": 2},
        {"facets": 4.5},
        {"facets": "4"},
        {"min_normal": math.nan},
        {"min_normal": "50"},
        {"regularization": -1.0},
        {"mu": math.nan},
        {"q": np.zeros(3)},
    ],
)
def test_contact_forces_rejects_bad_numbers(robot, nominal, kwargs):
    with pytest.raises(InvalidInput):
        contact_forces(robot, nominal, **kwargs)


@pytest.mark.parametrize("dz", [0.5, -0.4, 0.25])
def test_contact_forces_rejects_feet_off_the_terrain(robot, flat, nominal, dz):
    feet = nominal.feet.copy()
    feet[2, 2] += dz
    off = ao.Stance(
        nominal.chassis, feet, nominal.contacts, nominal.q, nominal.com, nominal.normals, robot
    )
    with pytest.raises(InvalidInput, match="above|below"):
        contact_forces(robot, off, terrain=flat)
    # the same stance without the terrain (no surface to compare with) is solved
    assert contact_forces(robot, off, mu=0.5).status is not None
    # and a foot in the air that is not flagged in contact is fine
    air = off.with_contacts([i != 2 for i in range(6)])
    assert contact_forces(robot, air, terrain=flat).success


def _same(u: float, v: float) -> bool:
    return u == v or (math.isnan(u) and math.isnan(v))


@pytest.mark.parametrize("seed", [0, 1])
def test_grid_lookup_is_bitwise_the_terrains_point_queries(seed):
    """GridLookup (plain floats) gives exactly Terrain.height_at / normal_at / friction_at."""
    from athlete_opt.stability.lookup import GridLookup

    rng = np.random.default_rng(seed)
    base = ao.Terrain.ledge(0.4, 2.85, angle=0.4)
    unknown = np.zeros(base.shape, bool)
    unknown[40:55, 60:80] = True
    friction = rng.uniform(0.2, 0.9, base.shape)
    terrains = [
        base,
        ao.Terrain.ramp(math.radians(12.0), start=1.0),
        base.with_unknown(unknown).with_layers(friction=friction),
    ]
    for t in terrains:
        grid = GridLookup(t)
        xmin, xmax, ymin, ymax = t.bounds
        n = 600
        xy = np.column_stack(
            [rng.uniform(xmin - 0.3, xmax + 0.3, n), rng.uniform(ymin - 0.3, ymax + 0.3, n)]
        )
        r = t.resolution
        xy[:40] = np.round(xy[:40] / r) * r  # on cell centres
        xy[40:80] = (np.floor(xy[40:80] / r) + 0.5) * r  # half-way (rounding ties)
        xy[80:90, 0], xy[90:100, 0], xy[100:110, 1] = xmin, xmax, ymax  # on the border
        h = t.height_at(xy, outside="nan")
        nrm = t.normal_at(xy, outside="nan")
        mu = t.friction_at(xy, outside="nan")
        assert np.isnan(h).any() and np.isfinite(h).any()
        for k, (x, y) in enumerate(xy.tolist()):
            assert _same(grid.height(x, y), h[k])
            assert all(_same(a, b) for a, b in zip(grid.normal(x, y), nrm[k], strict=True))
            assert _same(grid.friction(x, y), mu[k])
