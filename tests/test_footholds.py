"""Footholds and chassis shifts: every answer re-checked independently.

Independent checks: footholds on the terrain (height_at), reachable (leg_ik and forward
kinematics), the stance after touch-down's margin recomputed with scipy's convex hull and a
CoM from Pinocchio, torque feasibility with contact_forces, regions against a per-cell
recomputation of slope, roughness and plane residuals.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import qpsolvers
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt.errors import Infeasible, InvalidInput, UnknownName
from athlete_opt.footholds import (
    FootholdSolver,
    HeldQP,
    Region,
    RegionMap,
    ShiftSolver,
    acceptable_regions,
    build_foothold_qp,
    build_shift_qp,
    clip_polygon,
    solve_foothold,
    solve_shift,
    stable_set,
)
from athlete_opt.stability import contact_forces, solve_qp_problem

BACKENDS = [s for s in ("proxqp", "daqp", "osqp", "clarabel") if s in qpsolvers.available_solvers]
D = (1.0, 0.0)


def scipy_margin(points_xy, c_xy):
    hull = ConvexHull(np.asarray(points_xy))
    eq = hull.equations
    dist = -(eq[:, :2] @ np.asarray(c_xy) + eq[:, 2])
    return float(dist.min())  # negative if outside (a lower bound of the true distance)


def pin_com(robot, q):
    return pin.centerOfMass(robot.model, robot.model.createData(), q).copy()


def stance_margin(stance):
    """Margin of a stance's support polygon with an independently computed CoM."""
    return scipy_margin(stance.feet[stance.contacts, :2], pin_com(stance.robot, stance.q)[:2])


@pytest.fixture(scope="module")
def start(robot, ledge):
    return robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)


@pytest.fixture(scope="module")
def fh(robot, start, ledge):
    return solve_foothold(robot, start, leg=0, terrain=ledge, direction=D)


@pytest.fixture(scope="module")
def sh(robot, start, ledge):
    return solve_shift(robot, start, lift_leg=0, terrain=ledge, direction=D, margin=0.1)


# ------------------------------------------------------------------------- regions


def independent_acceptable(terrain, max_slope_deg=20.0, max_rough=0.03):
    slope = terrain.slope_grid()
    rough = terrain.roughness(0.5)
    max_slope = math.radians(max_slope_deg)
    with np.errstate(invalid="ignore"):  # NaN roughness (unknown cells) is not acceptable
        return terrain.known & (slope <= max_slope) & (rough <= max_rough) & ~terrain.slippery


def cells_inside(terrain, poly):
    a, b = ao.geometry.halfspaces(poly)
    xx, yy = np.meshgrid(terrain.x, terrain.y)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    inside = np.all(pts @ a.T <= b + 1e-9, axis=1).reshape(xx.shape)
    return inside


def test_regions_are_convex_acceptable_and_planar(ledge):
    rm = RegionMap(ledge)
    regs = rm.regions_near((2.5, 0.0), 2.5)
    assert len(regs) > 10
    ok = independent_acceptable(ledge)
    for r in regs:
        assert isinstance(r, Region)
        p = r.polygon
        e = np.roll(p, -1, axis=0) - p
        cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert np.all(cross > -1e-12)  # convex, counter-clockwise
        inside = cells_inside(ledge, p)
        assert inside.sum() == r.cells
        assert np.all(ok[inside])  # every cell centre of the region is acceptable
        z = ledge.elevation[inside]
        xx, yy = np.meshgrid(ledge.x, ledge.y)
        plane = r.plane[0] * xx[inside] + r.plane[1] * yy[inside] + r.plane[2]
        assert np.max(np.abs(z - plane)) <= 0.02 + 1e-12
        # on the ledge: nothing within the rough band around the edge at x = 3
        assert p[:, 0].max() <= 2.8 or p[:, 0].min() >= 3.25


def test_acceptable_mask_matches_an_independent_recomputation(ledge):
    rm = RegionMap(ledge)
    box = (1.0, 4.5, -1.5, 1.5)
    mask, x, y = rm.acceptable_grid(box)
    cols = np.flatnonzero((ledge.x >= box[0] - 1e-9) & (ledge.x <= box[1] + 1e-9))
    rows = np.flatnonzero((ledge.y >= box[2] - 1e-9) & (ledge.y <= box[3] + 1e-9))
    np.testing.assert_array_equal(x, ledge.x[cols])
    ref = independent_acceptable(ledge)[np.ix_(rows, cols)]
    np.testing.assert_array_equal(mask, ref)
    assert rm.acceptable(np.array([2.0, 0.0])) and not rm.acceptable(np.array([3.0, 0.0]))
    np.testing.assert_array_equal(rm.acceptable(np.array([[2.0, 0.0], [3.5, 0.0]])), [1, 1])


def test_region_map_is_cached_and_lazy(ledge):
    a = acceptable_regions(ledge)
    assert acceptable_regions(ledge) is a
    assert acceptable_regions(ledge, max_slope=0.2) is not a
    first = a.regions_near((0.0, 0.0), 1.0)
    again = a.regions_near((0.0, 0.0), 1.0)
    assert [r.index for r in first] == [r.index for r in again]
    assert all(x is y for x, y in zip(first, again, strict=True))
    assert "RegionMap" in repr(a)


def test_unknown_slippery_and_steep_cells_are_not_acceptable(flat):
    mask = np.zeros(flat.shape, bool)
    mask[:, :200] = True
    gap = flat.with_unknown(mask)
    rm = RegionMap(gap)
    for r in rm.regions_near((0.0, 0.0), 3.0):
        assert r.polygon[:, 0].min() > gap.x[199]
    icy = flat.with_layers(slippery=True)
    assert RegionMap(icy).regions_near((0.0, 0.0), 3.0) == []
    assert not RegionMap(icy).acceptable(np.array([0.0, 0.0]))
    steep = ao.Terrain.ramp(math.radians(30.0), start=-20.0)
    assert RegionMap(steep).regions_near((0.0, 0.0), 2.0) == []
    assert RegionMap(steep, max_slope=math.radians(35)).regions_near((0.0, 0.0), 2.0)


def test_region_map_rejects_bad_parameters(flat):
    with pytest.raises(InvalidInput):
        RegionMap(flat, max_slope=2.0)
    with pytest.raises(InvalidInput):
        RegionMap(flat, tile=-1.0)
    with pytest.raises(InvalidInput):
        RegionMap(flat, max_roughness=float("nan"))
    with pytest.raises(InvalidInput):
        RegionMap("flat")  # type: ignore[arg-type]


# ------------------------------------------------------------------------- geometry helpers


def test_clip_polygon_matches_point_tests():
    rng = np.random.default_rng(3)
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    for _ in range(20):
        a = rng.normal(size=(3, 2))
        a /= np.linalg.norm(a, axis=1, keepdims=True)
        b = rng.uniform(-0.5, 2.0, 3)
        clipped = clip_polygon(square, a, b)
        pts = rng.uniform(-0.5, 2.5, (500, 2))
        truth = np.all(pts @ a.T <= b, axis=1) & np.all((pts >= 0) & (pts <= 2), axis=1)
        if clipped.shape[0] < 3:
            assert truth.sum() <= 2  # empty (or a sliver)
            continue
        ca, cb = ao.geometry.halfspaces(clipped)
        got = np.all(pts @ ca.T <= cb + 1e-9, axis=1)
        assert np.mean(got == truth) > 0.995


def test_stable_set_is_sound():
    rng = np.random.default_rng(0)
    admitted = 0
    for _ in range(60):
        ang = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 6)))
        others = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(1.5, 3.0, (len(ang), 1))
        c = rng.uniform(-1.0, 1.0, 2)
        m = rng.uniform(0.0, 0.6)
        s = stable_set(others, c, m)
        for p in rng.uniform(-4, 4, (100, 2)):
            if s.active and not (s.feasible and np.all(s.A @ p <= s.b + 1e-12)):
                continue
            admitted += 1
            assert scipy_margin(np.vstack([others, p]), c) >= m - 1e-9
    assert admitted > 1000
    with pytest.raises(InvalidInput):
        stable_set(np.zeros((3, 2)), np.zeros(2), -0.1)


# ------------------------------------------------------------------------- footholds


def test_foothold_on_the_ledge_contract(robot, start, ledge, fh):
    assert fh.status is ao.Status.OK and fh.success
    assert 1 <= len(fh.candidates) <= 3
    progress = [c.progress for c in fh.candidates]
    assert progress == sorted(progress, reverse=True)
    for c in fh.candidates:
        p = c.position
        assert p.shape == (3,)
        assert abs(p[2] - ledge.height_at(p[:2])) < 0.01  # on the terrain
        assert p[0] > 3.0 and p[2] == pytest.approx(0.5)  # on top of the ledge
        q = robot.leg_ik(0, start.chassis, p)  # reachable (raises Unreachable otherwise)
        assert q.shape == (6,)
        np.testing.assert_allclose(robot.foot_position(c.stance.q, 0), p, atol=1e-9)
        assert c.stance.contacts.all()
        np.testing.assert_allclose(c.stance.feet[1:], start.feet[1:])
        assert c.margin >= 0.1
        assert stance_margin(c.stance) >= 0.1 - 1e-9
        assert c.margin == pytest.approx(stance_margin(c.stance), abs=1e-6)
        assert c.progress == pytest.approx(p[0] - start.feet[0, 0], abs=1e-9)
        fr = contact_forces(robot, c.stance, terrain=ledge)
        assert fr.success and c.torque_utilization <= 1.0
        reg = fh.regions[c.region_index]
        assert reg.contains(p[:2], margin=-1e-6)
        reach = robot.reach_polygon(0, start.chassis, float(p[2]))
        assert ao.geometry.signed_distance(reach, p[:2]) >= -5e-3


def test_foothold_result_keeps_the_qp(robot, start, ledge, fh):
    assert fh.problem is fh.candidates[0].problem
    assert isinstance(fh.problem, qpsolvers.Problem)
    assert fh.problem.P.shape == (3, 3) and fh.problem.A.shape == (1, 3)
    assert len(fh.problems) >= len(fh.candidates)
    assert fh.candidates[0].solution.x.shape == (3,)
    assert fh.total_time >= fh.solve_time > 0.0 and fh.build_time > 0.0
    assert fh.reach_polygon.shape[0] >= 3
    assert sum(fh.counts.values()) == len(fh.regions)
    assert "OK" in fh.summary()
    assert fh.swing_margin == pytest.approx(stance_margin(start.lifted(0)), abs=1e-6)


def test_build_foothold_qp_solves_by_hand(robot, start, fh):
    reg = fh.regions[fh.candidates[0].region_index]
    prob = build_foothold_qp(robot, start, 0, reg, D, margin=0.1)
    for solver in BACKENDS:
        out = solve_qp_problem(prob, solver)  # our settings (see athlete_opt.stability.qp)
        assert out.status is ao.Status.OK
        x = out.solution.x
        assert abs(prob.A @ x - prob.b)[0] < 1e-7  # on the region's plane
        assert reg.contains(x[:2], margin=-1e-6)
        np.testing.assert_allclose(x, fh.candidates[0].position, atol=1e-5)


def test_S_binds_when_the_other_feet_lack_the_margin(robot, flat):
    st = robot.nominal_stance(ao.Pose2(0, 0, 0), flat)
    res = solve_foothold(robot, st, 0, flat, (0.0, 1.0), margin=1.9)
    assert res.status is ao.Status.OK
    assert res.stable.active and res.stable.others_margin < 1.9
    assert res.counts.get("stable", 0) > 0
    for c in res.candidates:
        assert stance_margin(c.stance) >= 1.9 - 1e-9


def test_needs_shift(robot, flat, start, ledge):
    spread = robot.nominal_stance(ao.Pose2(0, 0, 0), flat, hip_height=0.8, radius=3.5)
    res = solve_foothold(robot, spread, 0, flat, D)
    assert res.status is ao.Status.NEEDS_SHIFT and not res.candidates
    assert "shift" in res.message and res.swing_forces is not None
    res = solve_foothold(robot, start, 0, ledge, D, swing_margin=1.5)
    assert res.status is ao.Status.NEEDS_SHIFT
    assert "inside the polygon" in res.message


def test_foot_over_a_gap_and_no_acceptable_region(robot, ledge, start):
    mask = np.zeros(ledge.shape, bool)
    mask[:, ledge.x > 2.3] = True
    gap = ledge.with_unknown(mask)
    res = solve_foothold(robot, start, 0, gap, D)
    assert res.status is ao.Status.NO_REGION and res.message
    assert not res.candidates
    icy = ledge.with_layers(slippery=True)
    res = solve_foothold(robot, start, 0, icy, D)
    assert res.status is ao.Status.NO_REGION
    assert "no acceptable terrain" in res.message


def test_impossible_margin_and_torque_reserve(robot, start, ledge):
    res = solve_foothold(robot, start, 0, ledge, D, margin=3.0)
    assert res.status is ao.Status.UNSTABLE and "margin" in res.message
    # a torque reserve the swing stance (0.55 of the limits) does not leave
    res = solve_foothold(robot, start, 0, ledge, D, max_torque=0.45)
    assert res.status is ao.Status.NEEDS_SHIFT and "0.55" in res.message


def test_failure_statuses_name_the_stage():
    """Adding a foot never raises the min-max torque of the swing stance by more than its
    50 N minimum load, so the per-candidate torque rejection is defence in depth: check how
    each verification failure is reported."""
    from athlete_opt.footholds.foothold import FootholdAttempt, _failure

    empty = np.zeros((0, 2))

    def status(*stages, msg=""):
        atts = [FootholdAttempt(k, s, empty, empty, message=msg) for k, s in enumerate(stages)]
        return _failure(atts, [None] * len(atts), 0.1)

    assert status()[0] is ao.Status.NO_REGION
    assert status("reach", "progress")[0] is ao.Status.NO_REGION
    assert status("reach", "torque")[0] is ao.Status.TORQUE_LIMIT
    assert status("ik", "reach")[0] is ao.Status.UNREACHABLE
    assert status("qp", msg="proxqp found no feasible point")[0] is ao.Status.INFEASIBLE
    assert status("qp", msg="proxqp failed: boom")[0] is ao.Status.SOLVER_ERROR
    st, msg = status("stable", "reach")
    assert st is ao.Status.UNSTABLE and "0.100 m" in msg


def test_foothold_bad_inputs(robot, start, ledge, flat):
    with pytest.raises(UnknownName):
        solve_foothold(robot, start, 7, ledge, D)
    with pytest.raises(UnknownName):
        solve_foothold(robot, start, 0, ledge, D, solver="nope")
    with pytest.raises(InvalidInput):
        solve_foothold(robot, start, 0, ledge, (0.0, 0.0))
    with pytest.raises(InvalidInput):
        solve_foothold(robot, start, 0, ledge, D, p=0)
    with pytest.raises(InvalidInput):
        solve_foothold(robot, start, 0, ledge, D, margin=-0.1)
    with pytest.raises(InvalidInput):
        solve_foothold(robot, start, 0, ledge, D, regions=RegionMap(flat))
    with pytest.raises(InvalidInput):
        solve_foothold(robot, "stance", 0, ledge, D)  # type: ignore[arg-type]
    # a leg by name and an unnormalised direction give the same answer
    a = solve_foothold(robot, start, "leg0", ledge, (3.0, 0.0))
    b = solve_foothold(robot, start, 0, ledge, D)
    np.testing.assert_allclose(a.candidates[0].position, b.candidates[0].position, atol=1e-9)


# ------------------------------------------------------------------------- chassis shift


def check_shift(robot, start, terrain, res, margin, lift_leg=0):
    assert res.status is ao.Status.OK, res.message
    d = res.shift
    assert d.shape == (3,)
    np.testing.assert_allclose(res.stance.feet, start.feet)  # feet fixed
    np.testing.assert_allclose(robot.foot_positions(res.stance.q), start.feet, atol=1e-9)
    np.testing.assert_allclose(
        res.stance.chassis.translation, start.chassis.translation + d, atol=1e-12
    )
    swing = res.stance.lifted(lift_leg, 0.3)  # recomputed here
    others = [j for j in range(6) if j != lift_leg]
    m = scipy_margin(start.feet[others, :2], pin_com(robot, swing.q)[:2])
    assert m >= margin - 1e-9
    assert res.margin == pytest.approx(m, abs=1e-6)
    fr = contact_forces(robot, swing, terrain=terrain)
    assert fr.success
    # chassis (collision cylinder r = 1.15 m, half height 0.175 m) 0.3 m above the terrain
    r = np.sqrt(np.linspace(0, 1, 12))[:, None] * 1.15
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)[None, :]
    xy = res.stance.chassis.translation[:2] + np.stack([r * np.cos(a), r * np.sin(a)], -1)
    ground = np.nanmax(terrain.height_at(xy.reshape(-1, 2)))
    assert res.stance.height - 0.175 - ground >= 0.3 - 1e-9


def test_shift_on_the_ledge_contract(robot, start, ledge, sh):
    check_shift(robot, start, ledge, sh, 0.1)
    assert sh.shift[0] > 0.3  # progress along +x
    assert sh.progress == pytest.approx(sh.shift[0], abs=1e-9)
    assert isinstance(sh.problem, qpsolvers.Problem) and sh.problem.P.shape == (3, 3)
    assert sh.solution is not None and sh.total_time > 0
    assert sh.torque_utilization <= 1.0
    # the most-progress QP optimum would overload a joint: the answer backed off from it
    x = solve_qp_problem(sh.problem, BACKENDS[0]).solution.x
    assert x[0] >= sh.shift[0] - 1e-6


def test_smallest_shift_that_frees_a_leg(robot, start, ledge):
    res = solve_shift(robot, start, 0, ledge, None, margin=1.5)
    check_shift(robot, start, ledge, res, 1.5)
    assert res.shift[0] < -0.1  # moved away from the lifted front leg
    zero = solve_shift(robot, start, 0, ledge, None, margin=0.1)
    check_shift(robot, start, ledge, zero, 0.1)
    np.testing.assert_allclose(zero.shift, 0.0, atol=1e-6)  # already liftable


@pytest.mark.parametrize("leg", [1, 3])
def test_shift_other_legs(robot, start, ledge, leg):
    res = solve_shift(robot, start, leg, ledge, D, margin=0.3)
    check_shift(robot, start, ledge, res, 0.3, lift_leg=leg)


def test_shift_failures(robot, start, ledge, flat):
    res = solve_shift(robot, start, 0, ledge, D, margin=3.0)
    assert res.status is ao.Status.INFEASIBLE and res.message
    np.testing.assert_allclose(res.shift, 0.0)
    spread = robot.nominal_stance(ao.Pose2(0, 0, 0), flat, hip_height=0.8, radius=3.5)
    res = solve_shift(robot, spread, 0, flat, D)
    assert res.status is ao.Status.TORQUE_LIMIT and "effort limit" in res.message
    three = start.with_contacts([1, 1, 1, 0, 0, 0])
    res = solve_shift(robot, three, 0, ledge, D)
    assert res.status is ao.Status.INFEASIBLE and "polygon" in res.message
    with pytest.raises(Infeasible):
        build_shift_qp(robot, three, 0, ledge, D)
    with pytest.raises(InvalidInput):
        solve_shift(robot, start, 0, ledge, D, margin=-1.0)
    with pytest.raises(InvalidInput):
        solve_shift(robot, start, 0, ledge, D, max_iter=0)
    with pytest.raises(UnknownName):
        solve_shift(robot, start, 0, ledge, D, solver="nope")
    with pytest.raises(InvalidInput):
        build_shift_qp(robot, start, 0, ledge, D, about=(0.0, 0.0))


def test_build_shift_qp(robot, start, ledge):
    prob = build_shift_qp(robot, start, 0, ledge, D, margin=0.1)
    assert prob.P.shape == (3, 3) and prob.lb.shape == (3,) and prob.G.shape[1] == 3
    x = solve_qp_problem(prob, BACKENDS[0]).solution.x
    assert np.all(prob.G @ x <= prob.h + 1e-6)


# ------------------------------------------------------------------------- backends, warm path


@pytest.mark.parametrize("solver", BACKENDS)
def test_backend_gives_the_same_answers(robot, start, ledge, fh, sh, solver):
    a = solve_foothold(robot, start, 0, ledge, D, solver=solver)
    assert a.status is fh.status and len(a.candidates) == len(fh.candidates)
    for x, y in zip(a.candidates, fh.candidates, strict=True):
        np.testing.assert_allclose(x.position, y.position, atol=1e-5)
    b = solve_shift(robot, start, 0, ledge, D, margin=0.1, solver=solver)
    assert b.status is sh.status
    np.testing.assert_allclose(b.shift, sh.shift, atol=1e-4)


def test_warm_solvers_match_the_functional_api(robot, ledge):
    fs = FootholdSolver(robot, ledge)
    ss = ShiftSolver(robot, ledge)
    for x in (0.0, 0.15, 0.3):
        st = robot.nominal_stance(ao.Pose2(x, 0.1, 0.0), ledge)
        a, b = fs.solve(st, 0, D), solve_foothold(robot, st, 0, ledge, D)
        assert a.status is b.status
        for u, v in zip(a.candidates, b.candidates, strict=True):
            np.testing.assert_allclose(u.position, v.position, atol=1e-5)
        c, d = ss.solve(st, 0, D), solve_shift(robot, st, 0, ledge, D)
        assert c.status is d.status
        np.testing.assert_allclose(c.shift, d.shift, atol=1e-4)
    # proxqp: the region QPs on the direct path, daqp warm-started from the last multipliers
    # of the same QP shape (the held proxsuite QP stays for the other uses of HeldQP)
    warm = fs._regions_warm
    assert warm.solves > 5 and 0 < warm.warm < warm.solves
    with pytest.raises(InvalidInput):
        FootholdSolver(robot, ledge, bogus=1)
    with pytest.raises(InvalidInput):
        fs.solve(st, 0, D, bogus=1)


def test_held_qp_after_constraint_updates():
    """Regression: proxsuite's warm start after update() of C/u alone must not be stale."""
    rng = np.random.default_rng(5)
    held = HeldQP(3, 0, 6)
    for _ in range(15):
        P = np.diag(rng.uniform(0.5, 2.0, 3))
        q = -np.ones(3)
        G = rng.normal(size=(4, 3))
        h = rng.uniform(0.1, 1.0, 4)
        prob = qpsolvers.Problem(P, q, G, h)
        ref = solve_qp_problem(prob, "daqp" if "daqp" in BACKENDS else BACKENDS[-1]).solution
        out = held.solve(prob)
        assert out.status is ao.Status.OK
        np.testing.assert_allclose(out.solution.x, ref.x, atol=1e-6)
    with pytest.raises(InvalidInput):
        held.solve(qpsolvers.Problem(np.eye(2), np.zeros(2)))


def test_all_names_exist():
    import athlete_opt.footholds as fhm

    assert fhm.__all__ == sorted(fhm.__all__)
    for name in fhm.__all__:
        assert hasattr(fhm, name)


def test_figures(robot, start, ledge, fh, sh):
    import matplotlib

    matplotlib.use("Agg")
    from athlete_opt.viz.footholds import (
        plot_contact_forces,
        plot_foothold,
        plot_shift,
        plot_utilization,
    )

    ax = plot_foothold(fh, terrain=ledge)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(lab.startswith("R") for lab in labels) and any("X" in lab for lab in labels)
    assert plot_shift(sh, terrain=ledge) is not None
    fig = plot_contact_forces(sh.forces, sh.swing_stance)
    assert len(fig.axes) == 2
    assert plot_utilization(contact_forces(robot, start)) is not None
    bad = solve_foothold(robot, start, 0, ledge, D, swing_margin=1.5)
    assert plot_foothold(bad) is not None
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.4])
def test_reach_memo_moves_the_cached_half_planes_with_the_chassis(robot, yaw):
    """The memo's half-planes (cached in the chassis frame, moved rigidly) bound its polygon.

    Checked against the H-representation computed from scratch from the placed polygon
    (:func:`ao.geometry.halfspaces`), and the box against the polygon's own extremes.
    """
    from athlete_opt.footholds.reach import ReachMemo, reach_polygon_range

    chassis = ao.geometry.se3_from_pose2(ao.Pose2(1.3, -0.4, yaw), 0.9)
    memo = ReachMemo(robot, 2, chassis, 0.05)
    for z_lo, z_hi in [(0.0, 0.0), (0.1, 0.25), (-0.3, 0.05), (0.5, 0.5)]:
        poly, a, b, box = memo.get(z_lo, z_hi)
        ref = reach_polygon_range(robot, 2, chassis, z_lo, z_hi, 0.05)
        np.testing.assert_array_equal(poly, ref)
        assert poly.shape[0] >= 3
        a_ref, b_ref = ao.geometry.halfspaces(ref)
        np.testing.assert_allclose(a, a_ref, atol=1e-12)
        np.testing.assert_allclose(b, b_ref, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-12)
        assert box == (ref[:, 0].min(), ref[:, 0].max(), ref[:, 1].min(), ref[:, 1].max())
