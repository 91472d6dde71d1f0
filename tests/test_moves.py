"""Move planner: every stance re-verified independently; commands match stance changes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull, Delaunay

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.moves import ChassisPath, MovePlanner


def straight(x0, x1, y=0.0, step=0.5, yaw=0.0):
    n = int(round((x1 - x0) / step))
    return [ao.Pose2(x0 + k * (x1 - x0) / n, y, yaw) for k in range(n + 1)]


def margin_scipy(stance):
    pts = stance.feet[stance.contacts, :2]
    hull = ConvexHull(pts)
    inside = Delaunay(pts[hull.vertices]).find_simplex(stance.com[:2]) >= 0
    # distance to the hull's edges: max over facet equations (n . x + c <= 0 inside)
    d = -(hull.equations[:, :2] @ stance.com[:2] + hull.equations[:, 2])
    return float(d.min()) if inside else -float(np.abs(d).min())


def verify_stance(robot, terrain, stance, margin):
    # feet in contact on the terrain, the configuration matches the feet
    np.testing.assert_allclose(robot.foot_positions(stance.q), stance.feet, atol=2e-3)
    z = terrain.height_at(stance.feet[stance.contacts, :2])
    assert np.all(np.abs(stance.feet[stance.contacts, 2] - z) < 0.01)
    lifted = ~stance.contacts
    if lifted.any():
        zl = terrain.height_at(stance.feet[lifted, :2])
        assert np.all(stance.feet[lifted, 2] > zl + 0.05)
    assert margin_scipy(stance) >= margin - 1e-6
    fr = ao.stability.contact_forces(robot, stance)
    assert fr.status is ao.Status.OK, fr
    np.testing.assert_allclose(robot.com(stance.q), stance.com, atol=1e-9)


def verify_transition(prev, command, nxt):
    if isinstance(command, cmd.Step):
        moved = np.flatnonzero(np.linalg.norm(nxt.feet - prev.feet, axis=1) > 1e-6)
        assert moved.tolist() == [command.leg]
        np.testing.assert_allclose(nxt.feet[command.leg], command.target, atol=1e-6)
        np.testing.assert_allclose(nxt.chassis.translation, prev.chassis.translation, atol=1e-9)
    elif isinstance(command, cmd.ShiftChassis):
        np.testing.assert_allclose(nxt.feet, prev.feet, atol=1e-9)
        np.testing.assert_allclose(
            nxt.chassis.translation - prev.chassis.translation, command.delta, atol=1e-6
        )
    elif isinstance(command, (cmd.Roll, cmd.Rotate)):
        dist = command.distance if isinstance(command, cmd.Roll) else 0.0
        heading = command.heading if isinstance(command, cmd.Roll) else 0.0
        dyaw = command.dyaw
        d = nxt.chassis.translation[:2] - prev.chassis.translation[:2]
        np.testing.assert_allclose(
            d, dist * np.array([math.cos(heading), math.sin(heading)]), atol=1e-6
        )
        assert ao.geometry.wrap_angle(nxt.pose2.yaw - prev.pose2.yaw) == pytest.approx(
            dyaw, abs=1e-6
        )
        # feet keep their place relative to the chassis in the ground plane
        rel0 = prev.pose2.inverse_transform(prev.feet[:, :2])
        rel1 = nxt.pose2.inverse_transform(nxt.feet[:, :2])
        np.testing.assert_allclose(rel0, rel1, atol=1e-6)
    else:  # pragma: no cover
        raise AssertionError(f"unexpected command {command}")


def verify_plan(robot, terrain, plan, margin):
    assert len(plan.commands) == len(plan.stances) == len(plan.rationale) == len(plan.margins)
    assert all(m >= margin - 1e-6 for m in plan.margins)
    prev = plan.start
    for c, st in zip(plan.commands, plan.stances, strict=True):
        verify_transition(prev, c, st)
        verify_stance(robot, terrain, st, margin)
        prev = st


@pytest.mark.parametrize("height", [0.5, 0.35])
def test_ledge_climb_ends_with_six_feet_on_top(robot, height):
    ledge = ao.Terrain.ledge(height=height, distance=3.0)
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    mp = ao.MovePlanner(robot, ledge)
    plan = mp.plan(st, straight(0.0, 6.0), max_moves=14, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    final = plan.final_stance
    assert final.contacts.all()
    assert np.all(final.feet[:, 0] > 3.0 + 0.05)
    np.testing.assert_allclose(final.feet[:, 2], height, atol=0.01)
    assert plan.rolled_distance > 3.0  # rolls wherever they work
    # the front leg is lifted first, as in the paper
    first = plan.commands[0]
    assert isinstance(first, cmd.Roll) and first.schedule[0].leg == 0
    assert first.schedule[0].action == "lift"
    verify_plan(robot, ledge, plan, mp.margin)
    # legs were lifted on the way: the margin dipped below the six-foot hexagon's 2.165 m
    assert mp.margin <= plan.min_margin() < 2.0


def test_roll_never_lifts_when_unstable(robot, ledge):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    # lifting any leg of the nominal hexagon leaves a margin of 1.25 m: ask for more
    mp = MovePlanner(robot, ledge, margin=1.3)
    path = ChassisPath(straight(0.0, 6.0))
    roll = mp.max_roll(st, path, 0.0, path.length)
    assert roll.lifted_events == []
    assert 0.0 < roll.distance < 0.5  # stopped in front of the ledge
    assert "leg 0" in roll.blocked and "margin" in roll.blocked
    for s in roll.stances:
        assert s.contacts.all()
    # with a feasible margin it lifts, and every lifted stance keeps the margin
    mp2 = MovePlanner(robot, ledge, margin=0.3)
    roll2 = mp2.max_roll(st, path, 0.0, path.length)
    assert any(a == "lift" for _, a, _ in roll2.lifted_events)


def test_chassis_path_progress():
    poses = [ao.Pose2(0, 0, 0), ao.Pose2(1, 0, 0), ao.Pose2(1, 0, 0.5), ao.Pose2(1, 1, 0.5)]
    p = ChassisPath(poses)
    assert p.length == pytest.approx(1 + 2.5 * 0.5 + 1)
    assert p.pose_at(0.5).x == pytest.approx(0.5)
    assert p.pose_at(1.0 + 1.25 / 2).yaw == pytest.approx(0.25)
    assert p.project(ao.Pose2(1.0, 0.5, 0.5)) == pytest.approx(1 + 1.25 + 0.5)
    assert list(p.segment_bounds) == pytest.approx([0.0, 1.0, 2.25, 3.25])
    np.testing.assert_allclose(p.direction_at(1.5), [0.0, 1.0])


def test_rotation_in_the_plan_becomes_rotate(robot, flat):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat)
    poses = [ao.Pose2(0, 0, 0), ao.Pose2(0, 0, 0.3), ao.Pose2(1.0, 0, 0.3)]
    plan = MovePlanner(robot, flat).plan(st, poses)
    assert plan.status is ao.Status.OK, plan.failed_goal
    assert isinstance(plan.commands[0], cmd.Rotate)
    assert plan.commands[0].dyaw == pytest.approx(0.3)
    assert isinstance(plan.commands[1], cmd.Roll)
    verify_plan(robot, flat, plan, 0.1)


def test_wall_fails_naming_the_goal(robot):
    pytest.importorskip("athlete_opt.footholds")
    z = np.zeros((201, 301))
    t = ao.Terrain.from_array(z, resolution=0.05, origin=(-5.0, -5.0))
    zz = np.array(t.elevation)
    zz[:, t.x > 3.0] = 2.5  # a 2.5 m wall: neither rolled, stepped nor climbed
    wall = t.with_elevation(zz)
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), wall)
    plan = MovePlanner(robot, wall).plan(st, straight(0.0, 6.0), max_moves=4, max_nodes=10)
    assert plan.status is not ao.Status.OK
    assert plan.failed_goal and "chassis plan" in plan.failed_goal
    assert "stuck at progress" in plan.failed_goal
    verify_plan(robot, wall, plan, 0.1)


def test_bad_input(robot, flat, nominal):
    with pytest.raises(ao.errors.InvalidInput):
        MovePlanner(robot, flat, margin=float("nan"))
    with pytest.raises(ao.errors.InvalidInput):
        MovePlanner(robot, flat).plan(nominal, [])
    tipped = nominal.with_contacts([True, True, False, False, False, False])
    with pytest.raises(ao.errors.InvalidInput, match="not statically stable"):
        MovePlanner(robot, flat).plan(tipped, straight(0, 1))


def test_backtracking_solves_what_greedy_cannot(robot):
    # Rocks too tall to roll over on the tracks of legs 1, 4 and 5: the greedy first choices
    # (the roll, then the most progress) lead to a dead end within seven moves.
    rocks = [(3.82, 1.92, 0.52, 1.11), (1.48, -2.19, 0.58, 0.6), (3.47, -1.99, 0.75, 0.77)]
    t = ao.Terrain.boulders(density=0.0, rocks=rocks, size=(16, 12), center=(3, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    poses = [ao.Pose2(x, 0.0, 0.0) for x in np.linspace(0.0, 3.0, 7)]
    mp = MovePlanner(robot, t)
    greedy = mp.plan(st, poses, max_moves=7, backtrack=False, max_nodes=60)
    assert greedy.status is not ao.Status.OK
    full = mp.plan(st, poses, max_moves=7, max_nodes=60)
    assert full.status is ao.Status.OK, full.failed_goal
    assert full.nodes_expanded > len(full.commands)  # it did back up
    verify_plan(robot, t, full, mp.margin)
    assert full.final_stance.contacts.all()


@pytest.mark.parametrize("density", [0.03, 0.08])
def test_boulder_field_mostly_rolled(robot, density):
    # random rocks plus three placed on the feet's straight-line tracks (y = 0, +-2.17 m); the
    # chassis planner's zig-zags let most of them pass between the feet
    rocks = [(4.0, 0.0, 0.5, 0.25), (5.0, 2.17, 0.5, 0.3), (3.0, -2.17, 0.6, 0.3)]
    t = ao.Terrain.boulders(
        density=density,
        seed=3,
        rocks=rocks,
        size=(20, 14),
        center=(5, 0),
        clear=[(0.0, 0.0, 3.2), (8.0, 0.0, 3.2)],
    )
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    cplan = ao.ChassisPlanner(robot, t).plan(
        st.pose2, ao.Pose2(8.0, 0.0, 0.0), yaw_tolerance=math.pi
    )
    assert cplan.status is ao.Status.OK
    mp = MovePlanner(robot, t)
    plan = mp.plan(st, cplan, max_moves=10, max_nodes=60)
    assert plan.status is ao.Status.OK, plan.failed_goal
    verify_plan(robot, t, plan, mp.margin)
    assert plan.rolled_distance >= 0.8 * plan.goal_progress
    assert plan.final_stance.contacts.all()


# ---------------------------------------------------------------- the search's shortcuts
def test_skipped_smallest_shifts_would_have_failed(robot, monkeypatch):
    # The generator skips the smallest-shift QP of a leg when the forward shift's solve
    # already backed off to that shift and found it failing the torque check. Solving each
    # skipped QP here (independently of the planner) must give no usable shift.
    from athlete_opt import footholds
    from athlete_opt.moves import feasibility, generate

    seen = []
    real = feasibility.Feasibility.shift

    def spy(self, stance, leg, **kw):
        out = real(self, stance, leg, **kw)
        if kw.get("direction") is not None and generate._smallest_failed(out):
            seen.append((stance, leg, kw["max_torque"]))
        return out

    monkeypatch.setattr(feasibility.Feasibility, "shift", spy)
    t = ao.Terrain.ledge(height=0.3, distance=4.1, size=(30, 24), center=(6, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    mp = MovePlanner(robot, t)
    plan = mp.plan(st, straight(0.0, 7.6), max_moves=40, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    assert seen  # the shortcut was taken on this ledge
    for stance, leg, max_torque in seen[:8]:
        sh = footholds.solve_shift(
            robot, stance, lift_leg=leg, terrain=t, direction=None, margin=mp.margin,
            solver=mp.solver, mu=mp.mu, max_shift=mp.max_shift, max_torque=max_torque,
        )  # fmt: skip
        assert sh.status is not ao.Status.OK, (leg, sh.shift)


def test_roll_signature_names_rolls_only(robot, ledge):
    from athlete_opt.moves.search import ROLL_BIN, roll_signature

    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    mp = MovePlanner(robot, ledge)
    path = ChassisPath(straight(0.0, 6.0))
    moves = mp.select_good_moves(st, path)
    rolls = [m for m in moves if isinstance(m.commands[0], cmd.Roll)]
    assert rolls and roll_signature(st, rolls[0]) is not None
    sig = roll_signature(st, rolls[0])
    assert sig[3] == round(rolls[0].s_after / ROLL_BIN)  # where it ends
    assert sig[-1] == rolls[0].stances[-1].contacts.tobytes()  # the feet it ends lifted
    assert all(roll_signature(st, m) is None for m in moves if m not in rolls)


def test_terrain_slopes_are_central_differences_of_heights():
    # the terrain's slope / normal queries (rewritten for speed) against their definition:
    # central differences of height_at at +-resolution/2, computed here point by point
    t = ao.Terrain.ledge(height=0.4, distance=2.0, angle=0.5, size=(8, 6), center=(2, 0))
    rng = np.random.default_rng(3)
    xmin, xmax, ymin, ymax = t.bounds
    pts = np.column_stack([rng.uniform(xmin + 0.1, xmax - 0.1, 200), rng.uniform(-2, 2, 200)])
    h = 0.5 * t.resolution
    gx = np.array([(t.height_at((x + h, y)) - t.height_at((x - h, y))) / (2 * h) for x, y in pts])
    gy = np.array([(t.height_at((x, y + h)) - t.height_at((x, y - h))) / (2 * h) for x, y in pts])
    np.testing.assert_allclose(t.slope_at(pts), np.arctan(np.hypot(gx, gy)), atol=1e-12)
    n = np.column_stack([-gx, -gy, np.ones_like(gx)])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(t.normal_at(pts), n, atol=1e-12)
    off = np.array([[xmax + 1.0, 0.0], [0.0, ymin - 1.0]])
    assert np.isnan(t.height_at(off, outside="nan")).all()
    assert np.isnan(t.slope_at(off, outside="nan")).all()


def test_hull_of_grid_cells_is_the_hull_of_each_rows_ends():
    # the region decomposition hulls each row's two end cells only: the same polygon
    from athlete_opt.geometry import convex_hull

    rng = np.random.default_rng(5)
    for _ in range(50):
        rr, cc = np.nonzero(rng.random((12, 15)) < rng.uniform(0.2, 0.9))
        if rr.size < 3:
            continue
        x, y = 0.05 * cc - 1.3, 0.05 * rr + 0.7
        ends = np.zeros(rr.size, bool)
        for r in np.unique(rr):
            k = np.flatnonzero(rr == r)
            ends[k[np.argmin(cc[k])]] = ends[k[np.argmax(cc[k])]] = True
        full = convex_hull(np.column_stack([x, y]))
        assert np.array_equal(full, convex_hull(np.column_stack([x[ends], y[ends]])))


def _first_impeded(robot, terrain, mp, stance, s_end):
    """Per leg, the first increment s <= ``s_end`` [m] its wheel cannot roll on from (scalar).

    One ``terrain.height_at`` / ``slope_at`` / ``slippery_at`` call per point, the wheel's
    ground ahead (0, 0.5, 1 radius) and its front edge and corners (radius + 3 cm, +-half
    width) along the straight +x chassis path: a rise or drop over ``max_step`` or terrain
    off the map, slippery or steeper than ``max_slope``.
    """
    r, w = mp.r_wheel, mp.ground.wheel_half_width
    rel = stance.pose2.inverse_transform(stance.feet[:, :2])
    first: dict[int, float] = {}
    for k in range(int(round(s_end / mp.ds)) + 1):
        s0, s1 = k * mp.ds, (k + 1) * mp.ds
        for i in range(6):
            if i in first:
                continue
            a, b = rel[i] + [s0, 0.0], rel[i] + [s1, 0.0]
            d = (b - a) / np.linalg.norm(b - a)
            side = np.array([-d[1], d[0]])
            z_ref = terrain.height_at(a)
            ahead = [b + f * r * d for f in (0.0, 0.5, 1.0)]
            front = [b + (r + 0.03) * d + o * side for o in (-w, 0.0, w)]
            ok = all(
                terrain.contains(p)
                and not terrain.slippery_at(p)
                and terrain.slope_at(p) <= mp.max_slope
                for p in ahead
            )
            za = [terrain.height_at(p) for p in ahead]
            zf = [terrain.height_at(p) for p in front if terrain.contains(p)]
            rise = max(za + zf) - z_ref
            drop = z_ref - min(za)
            if rise > mp.max_step or drop > mp.max_step or not ok:
                first[i] = s0
    return first


@pytest.mark.parametrize("height", [0.3, -0.3])
def test_batched_roll_matches_a_scalar_reference(robot, monkeypatch, height):
    """The roll that queries the terrain of 8 increments at once is the one-at-a-time roll.

    Bit for bit against the same roll queried one increment at a time, and against a scalar
    reference: each leg is first lifted at the first increment its wheel is impeded (the
    roll starts with every foot down), the end stance's contact feet stand on
    ``terrain.height_at`` and each leg's joints are ``robot.leg_ik`` of its foot.
    """
    from athlete_opt.moves import roll as roll_mod

    terrain = ao.Terrain.ledge(
        height=height, distance=1.2, angle=math.radians(15.0), size=(12.0, 10.0), center=(3.0, 0)
    )
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    path = ChassisPath(straight(0.0, 4.0))
    batched = MovePlanner(robot, terrain).max_roll(st, path, 0.0, path.length)
    monkeypatch.setattr(roll_mod, "_WINDOW", 1)
    mp = MovePlanner(robot, terrain)
    single = mp.max_roll(st, path, 0.0, path.length)
    assert batched.lifted_events, "the roll should meet the ledge"
    assert batched.lifted_events == single.lifted_events
    assert (batched.s_end, batched.blocked, batched.margins) == (
        single.s_end,
        single.blocked,
        single.margins,
    )
    assert [c.describe() for c in batched.commands] == [c.describe() for c in single.commands]
    for a, b in zip(batched.stances, single.stances, strict=True):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.feet, b.feet)
        assert np.array_equal(a.contacts, b.contacts)
    # the scalar reference: where each wheel is first impeded
    first = _first_impeded(robot, terrain, mp, st, batched.s_end)
    lifts: dict[int, float] = {}
    for leg, action, s in batched.lifted_events:
        if action == "lift":
            lifts.setdefault(leg, s)
    assert lifts and batched.impeded_legs  # the roll stops at a wheel it cannot lift
    for leg in range(6):
        if leg in lifts:
            assert abs(first[leg] - lifts[leg]) < 1e-6, (leg, first[leg], lifts[leg])
        elif leg in batched.impeded_legs:
            assert abs(first[leg] - batched.s_end) < 1e-6, (leg, first[leg], batched.s_end)
        else:
            assert leg not in first, (leg, first[leg])
    end = batched.stances[-1]
    c = end.contacts
    z = np.array([terrain.height_at(p) for p in end.feet[c, :2]])
    np.testing.assert_allclose(end.feet[c, 2], z, atol=1e-12)
    for i in range(6):
        q_i = robot.leg_ik(i, end.chassis, end.feet[i])
        np.testing.assert_allclose(end.leg_q(i), q_i, atol=1e-9)
        lo, hi = robot.leg_limits(i)
        assert np.all(q_i >= lo - 1e-9) and np.all(q_i <= hi + 1e-9)
