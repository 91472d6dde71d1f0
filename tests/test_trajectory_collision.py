"""Collision checking: height-field orientation, pair selection, margins, agreement with
independent geometric oracles (surface points against the terrain, segment distances)."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput
from athlete_opt.trajectory import (
    CollisionChecker,
    fill_unknown,
    terrain_heightfield,
    verify_configurations,
)


@pytest.fixture(scope="module")
def flat_checker(robot, flat):
    return CollisionChecker(robot, flat)


def _collide(shape, pos, hf, place):
    req, res = coal.CollisionRequest(), coal.CollisionResult()
    tf = coal.Transform3s(place.rotation, place.translation)
    return (
        coal.collide(shape, coal.Transform3s(np.eye(3), np.asarray(pos, float)), hf, tf, req, res)
        > 0
    )


@pytest.mark.parametrize("bv", ["AABB", "OBBRSS"])
def test_heightfield_orientation_and_placement(bv):
    # a 0.5 m block at x in [6, 7], y in [-1, 0] on a map whose origin is far from (0, 0)
    res = 0.05
    x = 4.0 + np.arange(81) * res  # 4 .. 8
    y = -3.0 + np.arange(61) * res  # -3 .. 0
    xx, yy = np.meshgrid(x, y)
    z = np.where((xx >= 6.0) & (xx <= 7.0) & (yy >= -1.0), 0.5, 0.0)
    t = ao.Terrain.from_array(z, resolution=res, origin=(4.0, -3.0))
    assert t.height_at((6.5, -0.5)) == pytest.approx(0.5)
    hf, place = terrain_heightfield(t, bv)
    ball = coal.Sphere(0.05)
    assert _collide(ball, (6.5, -0.5, 0.4), hf, place)  # inside the block
    assert not _collide(ball, (6.5, -0.5, 0.6), hf, place)  # above it
    assert not _collide(ball, (6.5, -2.5, 0.4), hf, place)  # mirror image in y: flat ground
    assert not _collide(ball, (5.0, -0.5, 0.4), hf, place)  # beside it in x
    assert _collide(ball, (5.0, -0.5, 0.02), hf, place)  # touching the ground


def test_fill_unknown_is_conservative():
    z = np.zeros((40, 40))
    z[:, 30:] = 0.4
    z[18:22, 10:14] = np.nan  # hole far from the step
    z[18:22, 27:31] = np.nan  # hole at the foot of the step
    t = ao.Terrain.from_array(z, resolution=0.1)
    h = fill_unknown(t, unknown_window=0.5, unknown_clearance=0.1)
    assert np.all(np.isfinite(h))
    np.testing.assert_allclose(h[t.known], z[t.known])
    assert np.allclose(h[18:22, 10:14], 0.1)  # max known nearby (0) + 0.1
    assert np.allclose(h[18:22, 27:31], 0.5)  # the step is within 0.5 m: 0.4 + 0.1


def test_stance_is_valid_and_only_wheels_touch(robot, flat_checker, nominal):
    assert flat_checker.is_valid(nominal.q)
    assert flat_checker.collisions(nominal.q) == []
    hits = flat_checker.collisions(nominal.q, lifted=range(6))
    assert sorted(p.first for p in hits) == [f"leg{i}_wheel_link_0" for i in range(6)]
    assert {p.kind for p in hits} == {"wheel"}
    # each leg alone: its own wheel touches the ground, nothing else does
    for i in range(6):
        assert not flat_checker.is_valid(nominal.q, leg=i, wheel=True)
        assert flat_checker.is_valid(nominal.q, leg=i, wheel=False)


def test_security_margin_measures_the_lift(robot, flat_checker, nominal):
    lifted = nominal.lifted(0, 0.3)
    assert flat_checker.is_valid(lifted.q, leg=0)
    assert flat_checker.clearance_ok(lifted.q, 0.25, leg=0)
    assert not flat_checker.clearance_ok(lifted.q, 0.35, leg=0)
    assert flat_checker.is_valid(lifted.q, leg=0)  # margins reset for the fast query


def test_rock_under_a_lifted_wheel(robot):
    rock = ao.Terrain.boulders(density=0.0, rocks=[(2.5, 0.0, 0.8, 0.4)], size=(12, 12))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ao.Terrain.flat(size=(12, 12)))
    lifted = st.lifted(0, 0.3)  # wheel bottom 0.3 m up, the rock 0.4 m high under it
    checker = CollisionChecker(robot, rock)
    assert not checker.is_valid(lifted.q, leg=0)
    names = {(p.first, p.second) for p in checker.collisions(lifted.q, leg=0)}
    assert ("leg0_wheel_link_0", "terrain") in names
    assert checker.is_valid(lifted.q, leg=1, wheel=False)  # leg 1's pairs don't see it
    rep = verify_configurations(robot, rock, lifted.q[None], [0], np.ones((1, 6), bool))
    assert not rep.ok and rep.first_pair == ("leg0_wheel_link_0", "terrain")


def test_unknown_terrain_is_an_obstacle(robot, flat, nominal):
    lifted = nominal.lifted(0, 0.05)
    mask = np.zeros(flat.shape, bool)
    r, c = flat.cell_of(nominal.feet[0, :2])
    mask[r - 10 : r + 10, c - 10 : c + 10] = True
    unknown = flat.with_unknown(mask)
    assert CollisionChecker(robot, flat).is_valid(lifted.q, leg=0)
    assert not CollisionChecker(robot, unknown).is_valid(lifted.q, leg=0)


def _segment_distance(p0, p1, q0, q1):
    """Closest distance between segments [p0, p1] and [q0, q1] (dense sampling oracle)."""
    s = np.linspace(0.0, 1.0, 201)
    a = p0[None] + s[:, None] * (p1 - p0)[None]
    b = q0[None] + s[:, None] * (q1 - q0)[None]
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2)))


def _capsule_axis(robot, q, name):
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    pin.updateGeometryPlacements(robot.model, robot.model.createData(), gm, gd, q)
    k = gm.getGeometryId(name)
    m, g = gd.oMg[k], gm.geometryObjects[k].geometry
    ax = m.rotation[:, 2] * g.halfLength
    return m.translation - ax, m.translation + ax, g.radius


def test_neighbouring_legs_collide_when_yawed_together(robot, nominal):
    checker = CollisionChecker(robot, None)
    rng = np.random.default_rng(0)
    agree = 0
    for _ in range(40):
        q = np.array(nominal.q)
        q[robot.q_indices(0)[0]] = rng.uniform(0.6, 1.05)  # leg 0 towards leg 1
        q[robot.q_indices(1)[0]] = rng.uniform(-1.05, -0.6)  # leg 1 towards leg 0
        q[robot.q_indices(0)[1]] = rng.uniform(-0.6, 0.3)
        q[robot.q_indices(1)[1]] = rng.uniform(-0.6, 0.3)
        a0, a1, ra = _capsule_axis(robot, q, "leg0_thigh_0")
        b0, b1, rb = _capsule_axis(robot, q, "leg1_thigh_0")
        gap = _segment_distance(a0, a1, b0, b1) - ra - rb
        hit = ("leg0_thigh_0", "leg1_thigh_0") in {
            (p.first, p.second) for p in checker.collisions(q, leg=0)
        }
        if abs(gap) > 0.01:
            assert hit == (gap < 0), gap
            agree += 1
        # the dense verifier (another code path) sees the same
        rep = verify_configurations(robot, None, q[None], [0])
        assert rep.ok == checker.is_valid(q, leg=0)
    assert agree > 30


def _surface_points(geom, m):
    """Points on the surface of a coal capsule / cylinder placed at ``m`` (world)."""
    ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1)
    pts = []
    if isinstance(geom, coal.Capsule):
        r, hl = geom.radius, geom.halfLength
        for zc in np.linspace(-hl, hl, 12):
            pts.append(r * ring + [0, 0, zc])
        for el in np.linspace(0.15, np.pi / 2, 6):
            for sgn in (-1.0, 1.0):
                pts.append(r * np.cos(el) * ring + [0, 0, sgn * (hl + r * np.sin(el))])
    else:  # cylinder
        r, hl = geom.radius, geom.halfLength
        for zc in np.linspace(-hl, hl, 5):
            pts.append(r * ring + [0, 0, zc])
        for rr in np.linspace(0.0, r, 5):
            for sgn in (-1.0, 1.0):
                pts.append(rr * ring + [0, 0, sgn * hl])
    local = np.concatenate(pts)
    return local @ m.rotation.T + m.translation


def test_terrain_collisions_agree_with_surface_points(robot):
    """A leg link collides with the terrain iff some point of its surface is below the terrain
    (checked where the answer is clear by more than 2 cm)."""
    terrain = ao.Terrain.boulders(
        density=0.0,
        rocks=[(2.7, 0.0, 0.8, 0.45), (2.2, 0.5, 0.6, 0.3), (3.0, -0.5, 0.7, 0.35)],
        size=(12, 12),
    )
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ao.Terrain.flat(size=(12, 12)))
    checker = CollisionChecker(robot, terrain)
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    data = robot.model.createData()
    rng = np.random.default_rng(1)
    lo, hi = robot.leg_limits(0)
    decided = 0
    for _ in range(150):
        q = np.array(st.q)
        q[robot.q_indices(0)] = rng.uniform(lo, hi) * np.array([0.5, 0.6, 1.0, 0.3, 0.6, 0.3])
        pin.updateGeometryPlacements(robot.model, data, gm, gd, q)
        gaps = []
        for link in ("thigh", "shin", "fork", "wheel_link"):
            k = gm.getGeometryId(f"leg0_{link}_0")
            p = _surface_points(gm.geometryObjects[k].geometry, gd.oMg[k])
            inside = (np.abs(p[:, 0]) < 6) & (np.abs(p[:, 1]) < 6)
            p = p[inside]
            gaps.append(np.min(p[:, 2] - terrain.height_at(p[:, :2])))
        gap = min(gaps)
        hits = checker.collisions(q, leg=0, wheel=True)
        valid = not [h for h in hits if h.second == "terrain"]
        if gap < -0.02:
            assert not valid
            decided += 1
        elif gap > 0.02:
            assert valid
            decided += 1
    assert decided > 100


def test_verify_clearance_is_the_lift_height(robot, flat, nominal):
    for h in (0.1, 0.3):
        lifted = nominal.lifted(0, h)
        wc = np.zeros((1, 6), bool)
        wc[0, 0] = True
        rep = verify_configurations(robot, flat, lifted.q[None], [0], wc)
        assert rep.ok
        assert rep.min_clearance == pytest.approx(h, abs=2e-3)  # the wheel's bottom
        rep = verify_configurations(robot, flat, lifted.q[None], [0])  # wheel not checked
        # the fork capsule ends 0.15 m below the ankle with a 0.06 m radius: 0.34 m up
        assert rep.min_clearance == pytest.approx(h + 0.34, abs=2e-3)


def test_leg_validity_guards_singularities(robot, flat, nominal):
    checker = CollisionChecker(robot, flat)
    lifted = nominal.lifted(0, 0.3)
    f = checker.leg_validity(0, nominal.q, min_manipulability=0.05)
    assert f(lifted.leg_q(0)) is True
    straight = lifted.leg_q(0)
    straight[2] = 0.0  # knee straight: singular
    assert f(straight) is False
    assert checker.leg_validity(0, nominal.q)(straight) in (True, False)


def test_errors(robot, flat, nominal):
    with pytest.raises(InvalidInput):
        terrain_heightfield(flat, "KDOP")
    with pytest.raises(InvalidInput):
        terrain_heightfield(flat, heights=np.zeros((3, 3)))
    with pytest.raises(InvalidInput):
        verify_configurations(robot, flat, np.zeros((2, 5)), [0])
    with pytest.raises(InvalidInput):
        verify_configurations(robot, flat, nominal.q[None], [0], np.ones((2, 6), bool))
    with pytest.raises(ao.errors.UnknownName):
        CollisionChecker(robot, flat).is_valid(nominal.q, leg=9)


def test_verify_clearance_exact_below_threshold(robot):
    # a leg swinging low over a boulder field: the bounded clearance equals the exact one where
    # that is below the threshold, and is the threshold elsewhere
    field = ao.Terrain.boulders(density=0.3, sizes=(0.2, 0.5), seed=3, clear=[(0.0, 0.0, 2.0)])
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), field)
    iq = robot.q_indices(0)
    qs = np.repeat(st.q[None], 40, axis=0)
    lo, hi = robot.leg_limits(0)
    rng = np.random.default_rng(0)
    qs[:, iq] += rng.uniform(-0.4, 0.4, (40, 6))
    qs[:, iq] = np.clip(qs[:, iq], lo, hi)
    wc = np.zeros((40, 6), bool)
    wc[:, 0] = True
    exact = verify_configurations(robot, field, qs, [0], wc).clearance
    bounded = verify_configurations(robot, field, qs, [0], wc, exact_below=0.1).clearance
    near = (exact >= 0.0) & (exact < 0.1)
    inside = exact < 0.0  # a link in a boulder: a penetration depth, crop-dependent
    assert near.any() and (exact >= 0.1).any()
    np.testing.assert_allclose(bounded[near], exact[near], atol=1e-12)
    assert np.all(bounded[inside] < 0.0)
    near |= inside
    np.testing.assert_array_equal(bounded[~near], 0.1)  # a lower bound there


def test_range_maximum_table_is_exact():
    # the verification's footprint bound reads rectangle maxima from a sparse table: every
    # rectangle of random grids (one row, one column, odd sizes) against numpy's own max
    from athlete_opt.trajectory.collision import _range_max

    rng = np.random.default_rng(2)
    for shape in [(1, 1), (1, 9), (6, 1), (37, 53), (64, 64)]:
        h = rng.normal(size=shape)
        rows, cols = shape
        a = rng.integers(0, cols, 400)
        b = np.minimum(a + rng.integers(0, cols, 400), cols - 1)
        c = rng.integers(0, rows, 400)
        d = np.minimum(c + rng.integers(0, rows, 400), rows - 1)
        want = [h[c[q] : d[q] + 1, a[q] : b[q] + 1].max() for q in range(400)]
        np.testing.assert_array_equal(_range_max(h, a, b, c, d), want)
