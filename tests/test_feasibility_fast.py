"""The fast paths of the feasibility core (issue 14) against independent computations.

- the lazy foothold solve (regions examined in the order of a bound of their QP objective,
  only as far as the verification needs) gives the candidates of examining every region;
- the support margin on plain floats equals a signed distance built on scipy's convex hull;
- the cached reach polygons of a height band equal the intersection of the two uncached ones;
- a trusted contact-force problem (``ContactForceProblem.from_checked``) is the validated one;
- the warm solvers' held contact-force QPs give the cold answers;
- the per-map region arrays hold each region's data.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.footholds.reach import reach_polygon_range
from athlete_opt.geometry import hull_signed_distance, se3_from_pose2
from athlete_opt.stability import ContactForceProblem, contact_forces, solve_contact_forces
from athlete_opt.stability.problem import feet_friction

D = (1.0, 0.0)
TERRAINS = {
    "up": ao.Terrain.ledge(0.45, 2.85),
    "down": ao.Terrain.ledge(-0.4, 2.85),
    "angle": ao.Terrain.ledge(0.4, 2.85, angle=0.4),
}
POSES = [ao.Pose2(0.0, 0.0, 0.0), ao.Pose2(0.3, -0.2, 0.15), ao.Pose2(0.5, 0.2, -0.3)]


def _tie_order(items: list[tuple[float, int]], tol: float = 1e-6) -> list[int]:
    """Indices by objective, lowest first; within ``tol`` of a group's best: by index."""
    items = sorted(items)
    out: list[int] = []
    n = 0
    while n < len(items):
        m = n
        while m + 1 < len(items) and items[m + 1][0] - items[n][0] <= tol:
            m += 1
        out.extend(sorted(k for _, k in items[n : m + 1]))
        n = m + 1
    return out


@pytest.mark.parametrize("tname", sorted(TERRAINS))
@pytest.mark.parametrize("pose", range(len(POSES)))
def test_lazy_foothold_equals_examining_every_region(robot, tname, pose):
    terrain = TERRAINS[tname]
    st = robot.nominal_stance(POSES[pose], terrain)
    lazy = ao.footholds.solve_foothold(robot, st, 0, terrain, D, solver="daqp")
    full = ao.footholds.solve_foothold(robot, st, 0, terrain, D, p=1000, solver="daqp")
    assert "skipped" not in full.counts  # p=1000: every region was examined
    assert lazy.status is full.status
    # the first p accepted, in objective order, among all regions (independent ranking)
    solved = [(a.objective, a.region_index) for a in full.attempts if math.isfinite(a.objective)]
    accepted = [k for k in _tie_order(solved) if full.attempts[k].stage == "candidate"]
    want = set(accepted[:3])
    assert {c.region_index for c in lazy.candidates} == want
    by_region = {c.region_index: c for c in full.candidates}
    for c in lazy.candidates:
        ref = by_region[c.region_index]
        np.testing.assert_allclose(c.position, ref.position, atol=1e-9)
        assert abs(c.margin - ref.margin) < 1e-9
        assert abs(c.torque_utilization - ref.torque_utilization) < 1e-9
    # a region left unexamined could not have been needed: its objective is no better than
    # that of every optimum the lazy solve handed to the verification
    verified = [
        a.objective
        for a in lazy.attempts
        if a.stage in ("candidate", "ik", "terrain", "margin", "torque")
    ]
    for a in lazy.attempts:
        if a.stage == "skipped":
            obj = full.attempts[a.region_index].objective
            if math.isfinite(obj):
                assert obj >= max(verified) - 1e-6
    assert sum(lazy.counts.values()) == len(lazy.regions) == len(full.regions)


def _scipy_margin(points: np.ndarray, x: np.ndarray) -> float:
    """Signed distance to the hull from scipy's facets (inside) or a segment search (outside)."""
    hull = ConvexHull(points)
    eq = hull.equations  # a x + b y + c <= 0 inside, (a, b) unit
    dist = -(eq[:, :2] @ x + eq[:, 2])
    if np.all(dist >= 0.0):
        return float(dist.min())
    best = math.inf
    for i, j in hull.simplices:
        a, b = points[i], points[j]
        t = np.clip(np.dot(x - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(x - (a + t * (b - a)))))
    return -best


def test_plain_float_margin_equals_scipy_hull_distance():
    rng = np.random.default_rng(14)
    for _ in range(300):
        pts = rng.normal(size=(int(rng.integers(3, 8)), 2))
        x = rng.normal(size=2) * 1.5
        assert hull_signed_distance(pts, x) == pytest.approx(_scipy_margin(pts, x), abs=1e-9)


def test_support_margin_of_stances_equals_scipy(robot):
    for terrain in TERRAINS.values():
        for pose in POSES:
            st = robot.nominal_stance(pose, terrain).lifted(2)
            feet = st.feet[st.contacts, :2]
            want = _scipy_margin(feet, st.com[:2])
            assert ao.stability.support_margin(st) == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_cached_reach_band_is_the_intersection_of_its_two_polygons(robot, yaw):
    chassis = se3_from_pose2(ao.Pose2(0.4, -0.3, yaw), 1.3)
    rng = np.random.default_rng(3)
    for z_lo, z_hi in ((0.0, 0.45), (-0.4, 0.1), (0.2, 0.2005)):
        band = reach_polygon_range(robot, 1, chassis, z_lo, z_hi)
        lo = robot.reach_polygon(1, chassis, z_lo)
        hi = robot.reach_polygon(1, chassis, z_hi)
        hip = robot.hip_position(1, chassis)[:2]
        pts = hip + rng.uniform(-2.5, 2.5, size=(400, 2))
        for p in pts:
            d_band = ao.geometry.signed_distance(band, p)
            d_both = min(ao.geometry.signed_distance(lo, p), ao.geometry.signed_distance(hi, p))
            if abs(d_both) > 5e-3:  # away from the boundary (1 mm height quantization)
                assert (d_band > 0) == (d_both > 0)
        # the same band from another chassis placement is the same polygon, moved rigidly
        moved = se3_from_pose2(ao.Pose2(-1.0, 2.0, yaw + 0.5), 1.3)
        again = reach_polygon_range(robot, 1, moved, z_lo, z_hi)
        r = moved.rotation[:2, :2] @ chassis.rotation[:2, :2].T
        expect = (band - chassis.translation[:2]) @ r.T + moved.translation[:2]
        np.testing.assert_allclose(again, expect, atol=1e-9)


def test_trusted_force_problem_is_the_validated_one(robot):
    terrain = TERRAINS["up"]
    st = robot.nominal_stance(POSES[1], terrain).lifted(4)
    mu = feet_friction(st, terrain)
    trusted = ContactForceProblem.from_checked(robot, st, mu)
    full = ContactForceProblem(robot, st, mu)
    assert trusted.legs == full.legs == (0, 1, 2, 3, 5)
    np.testing.assert_array_equal(trusted.mus, full.mus)
    for name in ("min_normal", "facets", "objective", "regularization", "surface_tol"):
        assert getattr(trusted, name) == getattr(full, name)
    a = solve_contact_forces(trusted, "daqp")
    b = contact_forces(robot, st, mu, solver="daqp")
    assert a.status is b.status
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-9)
    # a friction it cannot vouch for goes through the full validation
    with pytest.raises(InvalidInput, match="mu"):
        ContactForceProblem.from_checked(robot, st, np.full(6, np.nan))
    with pytest.raises(InvalidInput, match="mu"):
        ContactForceProblem.from_checked(robot, st, -0.1)


@pytest.mark.parametrize("solver", ["proxqp", "daqp"])
def test_warm_solvers_give_the_cold_answers(robot, solver):
    terrain = TERRAINS["angle"]
    fs = ao.footholds.FootholdSolver(robot, terrain, solver=solver)
    ss = ao.footholds.ShiftSolver(robot, terrain, solver=solver)
    for pose in POSES + POSES:  # twice: the held QPs are warm the second time
        st = robot.nominal_stance(pose, terrain)
        cold = ao.footholds.solve_foothold(robot, st, 0, terrain, D, solver=solver)
        warm = fs.solve(st, 0, D)
        assert warm.status is cold.status
        assert [c.region_index for c in warm.candidates] == [
            c.region_index for c in cold.candidates
        ]
        for c, w in zip(cold.candidates, warm.candidates, strict=True):
            np.testing.assert_allclose(w.position, c.position, atol=1e-6)
            assert abs(w.torque_utilization - c.torque_utilization) < 1e-5
        a = ao.footholds.solve_shift(robot, st, 0, terrain, D, solver=solver)
        b = ss.solve(st, 0, D)
        assert a.status is b.status
        np.testing.assert_allclose(b.shift, a.shift, atol=1e-5)
    held = fs._forces[solver]._by_shape  # one held QP per force-problem shape
    assert 1 <= len(held) <= 2


def test_region_arrays_hold_each_regions_data():
    rmap = ao.footholds.acceptable_regions(TERRAINS["angle"])
    rmap.regions_near((1.5, 0.0), 2.0)
    arr = rmap.arrays()
    regs = rmap.regions
    assert arr.count == len(regs) > 0
    for r in regs:
        np.testing.assert_array_equal(arr.bbox[r.index], r.bbox)
        np.testing.assert_array_equal(arr.z_range[r.index], r.z_range)
        np.testing.assert_array_equal(arr.plane[r.index], r.plane)
        v = arr.vertices[r.index]
        np.testing.assert_array_equal(v[: r.polygon.shape[0]], r.polygon)
        assert np.all(v[r.polygon.shape[0] :] == r.polygon[0])
    assert not arr.bbox.flags.writeable
    rmap.regions_near((-3.0, 2.0), 1.0)  # more regions: the arrays follow
    assert rmap.arrays().count == len(rmap.regions)


# ------------------------------------------------------------------ issue 14, second round


def _force_qp_rows(robot, stance, terrain):
    """The stacked min-max rows of a stance's contact-force QP (as the direct path builds)."""
    from athlete_opt.stability.forces import _ForceQP

    pb = ContactForceProblem(robot, stance, terrain=terrain)
    built = _ForceQP(
        robot, stance, pb.config, pb.legs, pb.mus, pb.min_normal, pb.facets, pb.regularization
    )
    return built.min_max_stacked()


@pytest.mark.parametrize("tname", sorted(TERRAINS))
def test_proxqp_started_at_the_daqp_optimum_gives_the_cold_proxqp_answer(robot, tname):
    import athlete_opt.qp as aoqp

    terrain = TERRAINS[tname]
    st = robot.nominal_stance(POSES[1], terrain)
    fh = ao.footholds.solve_foothold(robot, st, 0, terrain, D, solver="daqp", p=1000)
    problems = fh.problems[:6]
    stances = [st, st.lifted(0), st.lifted(3)]
    assert problems
    seeded = [aoqp.solve_qp_problem(p, "proxqp") for p in problems]
    forces_seeded = [
        aoqp.solve_stacked("proxqp", *_force_qp_rows(robot, s, terrain)) for s in stances
    ]
    old = aoqp.SEED_PROXQP
    aoqp.SEED_PROXQP = False
    try:
        cold = [aoqp.solve_qp_problem(p, "proxqp") for p in problems]
        forces_cold = [
            aoqp.solve_stacked("proxqp", *_force_qp_rows(robot, s, terrain)) for s in stances
        ]
    finally:
        aoqp.SEED_PROXQP = old
    for a, b, p in zip(seeded, cold, problems, strict=True):
        assert a.status is b.status
        if b.status is ao.Status.OK:
            np.testing.assert_allclose(a.solution.x, b.solution.x, atol=1e-7)
            assert aoqp.constraint_violation(p, a.solution.x) <= 1e-7
    for a, b in zip(forces_seeded, forces_cold, strict=True):
        assert a is not None and b is not None
        np.testing.assert_allclose(a.x, b.x, atol=1e-7)
    # a proxqp result, not daqp's: proxqp's own info record comes back
    assert "info" in forces_seeded[0].extras


def test_seeded_proxqp_still_reports_an_infeasible_qp():
    import qpsolvers

    from athlete_opt.qp import solve_qp_problem

    bad = qpsolvers.Problem(
        np.eye(2),
        np.zeros(2),
        np.array([[1.0, 0.0], [-1.0, 0.0]]),
        np.array([-1.0, -1.0]),
        np.array([[0.0, 1.0]]),
        np.array([0.5]),
    )
    out = solve_qp_problem(bad, "proxqp")
    assert out.status in (ao.Status.INFEASIBLE, ao.Status.ITERATION_LIMIT)
    assert not out.solution.found


def test_warm_started_daqp_gives_the_cold_optima(robot):
    from athlete_opt.qp import StackedWarmStart, solve_stacked

    terrain = TERRAINS["angle"]
    warm = StackedWarmStart()
    for pose in POSES:
        st = robot.nominal_stance(pose, terrain)
        for s in (st, st.lifted(1), st.lifted(4)):
            rows = _force_qp_rows(robot, s, terrain)
            cold = solve_stacked("daqp", *rows)
            hot = solve_stacked("daqp", *rows, warm=warm)
            np.testing.assert_allclose(hot.x, cold.x, atol=1e-8)
            # the optimum satisfies the rows (checked here, not by the solver)
            _, _, M, bound, n_ineq = rows
            r = M @ hot.x - bound
            assert r[:n_ineq].max() <= 1e-8 and np.abs(r[n_ineq:]).max() <= 1e-8
    assert warm.solves == 9 and warm.warm >= 7  # two shapes: 5 and 6 feet in contact


def test_grouped_clipping_is_successive_clipping():
    from athlete_opt.footholds.reach import clip_polygon, clip_polygon_groups

    rng = np.random.default_rng(21)
    for _ in range(300):
        ang = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 9))))
        poly = np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.5, 2.0)
        groups = []
        for _ in range(int(rng.integers(1, 4))):
            k = int(rng.integers(0, 5))
            a = rng.normal(size=(k, 2))
            groups.append((a, rng.uniform(-0.5, 1.5, k)))
        want, stage = poly, -1
        for g, (a, b) in enumerate(groups):
            want = clip_polygon(want, a, b)
            if want.shape[0] < 3:
                stage = g
                break
        got, cut = clip_polygon_groups(poly, groups)
        assert cut == stage
        np.testing.assert_array_equal(got, want if stage < 0 else np.zeros((0, 2)))


def test_region_lookup_is_the_brute_force_box_test():
    rmap = ao.footholds.acceptable_regions(TERRAINS["up"])
    rmap.compute_all()
    rng = np.random.default_rng(4)
    for _ in range(40):
        c = rng.uniform(-1.0, 5.0, 2)
        r = float(rng.uniform(0.2, 2.0))
        got = [g.index for g in rmap.regions_near(c, r)]
        want = [
            g.index
            for g in rmap.regions
            if g.bbox[1] >= c[0] - r
            and g.bbox[0] <= c[0] + r
            and g.bbox[3] >= c[1] - r
            and g.bbox[2] <= c[1] + r
        ]
        assert sorted(got) == sorted(want) and len(set(got)) == len(got)


@pytest.mark.parametrize("solver", ["proxqp", "daqp"])
def test_warm_solver_memo_reuses_only_the_same_stance_object(robot, solver):
    terrain = TERRAINS["up"]
    fs = ao.footholds.FootholdSolver(robot, terrain, solver=solver)
    ss = ao.footholds.ShiftSolver(robot, terrain, solver=solver)
    st = robot.nominal_stance(POSES[2], terrain)
    twin = robot.nominal_stance(POSES[2], terrain)  # equal, but another object
    first = fs.solve(st, 0, D)
    assert fs.memo.hits == 0 and fs.memo.misses == 1
    again = fs.solve(st, 0, D, margin=0.05)  # same stance and leg: the swing check is reused
    assert fs.memo.hits == 1
    fs.solve(twin, 0, D)
    assert fs.memo.misses == 2
    for res, margin in ((first, 0.1), (again, 0.05)):
        cold = ao.footholds.solve_foothold(robot, st, 0, terrain, D, margin=margin, solver=solver)
        assert res.status is cold.status
        assert res.swing_margin == pytest.approx(cold.swing_margin, abs=1e-12)
        for a, b in zip(res.candidates, cold.candidates, strict=True):
            np.testing.assert_allclose(a.position, b.position, atol=1e-6)
    a = ss.solve(st, 0, D)
    b = ss.solve(st, 0, D, margin=0.12)
    assert ss.memo.hits >= 1
    for res, margin in ((a, 0.1), (b, 0.12)):
        cold = ao.footholds.solve_shift(robot, st, 0, terrain, D, margin=margin, solver=solver)
        assert res.status is cold.status
        np.testing.assert_allclose(res.shift, cold.shift, atol=1e-5)


def test_with_stance_is_the_problem_built_from_scratch(robot, ledge):
    """A problem's settings for another stance equal a full construction; new inputs checked."""
    import dataclasses

    from athlete_opt.footholds import FootholdProblem, ShiftProblem

    st0 = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    st1 = robot.nominal_stance(ao.Pose2(0.15, -0.05, 0.1), ledge)
    cases = [
        (
            FootholdProblem(robot, st0, 0, ledge, (1.0, 0.0), p=2, margin=0.07),
            FootholdProblem,
            dict(p=2, margin=0.07),
        ),
        (
            FootholdProblem(robot, st0, 0, ledge, (1.0, 0.0), nominal=(0.9, 0.1)),
            FootholdProblem,
            dict(nominal=(0.9, 0.1)),
        ),
        (
            ShiftProblem(robot, st0, 0, ledge, (1.0, 0.0), margin=0.12),
            ShiftProblem,
            dict(margin=0.12),
        ),
    ]
    for base, cls, kw in cases:
        got = base.with_stance(st1, "leg3", (0.0, 2.0))
        want = cls(robot, st1, "leg3", ledge, (0.0, 2.0), **kw)
        for f in dataclasses.fields(want):
            a, b = getattr(want, f.name), getattr(got, f.name)
            if isinstance(a, np.ndarray):
                assert np.array_equal(a, b), f.name
            else:
                assert a is b or a == b, f.name
        # the nominal foothold follows the new stance unless the caller fixed it
        if cls is FootholdProblem and "nominal" not in kw:
            assert not np.array_equal(got.nominal, base.nominal)
        with pytest.raises(InvalidInput):
            base.with_stance(st1, 0, (0.0, 0.0))
        with pytest.raises(InvalidInput):
            base.with_stance("not a stance", 0, (1.0, 0.0))
        with pytest.raises(UnknownName):
            base.with_stance(st1, "leg9", (1.0, 0.0))


def test_warm_solver_validates_each_override_set(robot, ledge):
    """Overrides validated once per set still reject a bad value (a bool for a number)."""
    fs = ao.footholds.FootholdSolver(robot, ledge, solver="daqp")
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    a = fs.solve(st, 0, (1.0, 0.0), margin=1)
    assert a.status.name in {s.name for s in ao.Status}
    with pytest.raises(InvalidInput):
        fs.solve(st, 0, (1.0, 0.0), margin=True)
    b = fs.solve(robot.nominal_stance(ao.Pose2(0.05, 0.0, 0.0), ledge), 0, (1.0, 0.0))
    c = ao.footholds.solve_foothold(
        robot,
        robot.nominal_stance(ao.Pose2(0.05, 0.0, 0.0), ledge),
        0,
        ledge,
        (1.0, 0.0),
        solver="daqp",
    )
    assert b.status == c.status
    assert len(b.candidates) == len(c.candidates)
    for x, y in zip(b.candidates, c.candidates, strict=True):
        assert np.max(np.abs(x.position - y.position)) <= 1e-6
        assert abs(x.margin - y.margin) <= 1e-6
