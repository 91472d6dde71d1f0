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
from athlete_opt.errors import InvalidInput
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
