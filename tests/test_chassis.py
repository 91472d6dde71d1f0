"""Chassis planner: Figure 7, boulder fields, constraints checked independently, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.chassis import (
    ChassisCostModel,
    ChassisPlanner,
    HorizonGoal,
    PoseGoal,
    reach_limits,
)
from athlete_opt.chassis.cost import face_cells
from athlete_opt.chassis.uniform import lateral_deviation, uniform_case
from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.geometry import se3_from_pose2

DEG = math.pi / 180.0


# ------------------------------------------------------------------------------ scenarios
def ridge_corridor(res: float = 0.1, wall: float = 3.0) -> ao.Terrain:
    """Figure 7: a 0.4 m ridge 1 m thick across a corridor walled by 3 m cliffs at |y| = 3 m.

    The ridge is at full height for |y| <= 1.6 m and tapers to nothing at |y| = 1.85 m. The
    hexagon is 4.33 m (yaw 0) to 5 m (yaw 30 deg) wide, so it cannot go around the ridge
    between the walls, and the ridge (3.7 m) is wider than any gap between the feet. At yaw 0
    the feet are at lateral offsets 0, 0, +-2.17 m: only the front and back legs cross it. At
    yaw 30 deg they are at +-1.25 (two each) and +-2.5 m: four legs cross it, whatever the
    lateral position the walls leave (|y_c| <= 0.3 m).
    """
    xs = np.arange(-8.0, 8.0 + 1e-9, res)
    ys = np.arange(-4.0, 4.0 + 1e-9, res)
    xx, yy = np.meshgrid(xs, ys)
    across = np.clip((1.85 - np.abs(yy)) / 0.25, 0.0, 1.0)
    z = 0.4 * np.sqrt(np.maximum(1.0 - (xx / 0.5) ** 2, 0.0)) * across
    z[np.abs(yy) >= wall - 1e-9] = 3.0
    return ao.Terrain.from_array(z, res, (xs[0], ys[0]), name="ridge corridor")


def boulder_field(seed: int = 2, density: float = 0.25) -> ao.Terrain:
    """20 x 12 m at 0.1 m: random half-ellipsoid rocks 0.4-1.0 m across, 0.2-0.5 m high.

    Only the feet's spots at the start (-6, 0) and the goal (6, 0) and the chassis areas there
    are kept clear.
    """
    clear = [(x, 0.0, 1.3) for x in (-6.0, 6.0)]
    for x in (-6.0, 6.0):
        for a in range(6):
            clear.append(
                (x + 2.5 * math.cos(a * math.pi / 3), 2.5 * math.sin(a * math.pi / 3), 0.6)
            )
    return ao.Terrain.boulders(
        density=density, sizes=(0.4, 1.0), seed=seed, size=(20, 12), resolution=0.1, clear=clear
    )


def tall_rocks() -> ao.Terrain:
    """Flat 20 x 14 m with three 1.3 m rocks near the straight line from (-6, 0) to (6, 0).

    A 1.3 m rock can neither pass under the chassis (belly) nor under a foot (reach).
    """
    rocks = [(-1.5, 0.3, 1.2, 1.3), (1.5, -1.6, 1.2, 1.3), (2.5, 2.0, 1.0, 1.3)]
    return ao.Terrain.boulders(density=0.0, size=(20, 14), resolution=0.1, rocks=rocks)


def wall_across() -> ao.Terrain:
    """A 2.5 m wall across the whole map at x = 0 (no way through)."""
    t = ao.Terrain.ledge(height=2.5, distance=0.0, size=(16, 12), resolution=0.1)
    z = np.array(t.elevation)
    z[:, t.x > 0.6] = 0.0  # a 0.6 m thick wall, flat ground beyond
    return ao.Terrain.from_array(z, 0.1, t.origin, name="wall")


@pytest.fixture(scope="module")
def ridge() -> ao.Terrain:
    return ridge_corridor()


@pytest.fixture(scope="module")
def field() -> ao.Terrain:
    return boulder_field()


@pytest.fixture(scope="module")
def cp_ridge(robot, ridge) -> ChassisPlanner:
    return ChassisPlanner(robot, ridge)


@pytest.fixture(scope="module")
def fig7(cp_ridge):
    start = ao.Pose2(-5.0, 0.0, 30 * DEG)
    goal = ao.Pose2(5.0, 0.0, 0.0)
    free = cp_ridge.plan(start, goal, yaw_tolerance=math.pi)
    fixed = cp_ridge.plan(start, goal, yaw_tolerance=math.pi, allow_rotation=False)
    return free, fixed


@pytest.fixture(scope="module")
def field_plan(robot, field):
    cp = ChassisPlanner(robot, field)
    return cp, cp.plan(ao.Pose2(-6.0, 0.0, 0.0), ao.Pose2(6.0, 0.0, 0.0), yaw_tolerance=math.pi)


# ------------------------------------------------------------------------------ independent checks
def dense_poses(poses, ds: float = 0.02, radius: float = 2.5) -> list:
    """Poses every ~ds [m] of foot travel, interpolating each translation / rotation."""
    out = [poses[0]]
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        travel = max(math.hypot(b.x - a.x, b.y - a.y), radius * abs(b.yaw - a.yaw))
        n = max(1, math.ceil(travel / ds))
        for k in range(1, n + 1):
            t = k / n
            out.append(
                ao.Pose2(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.yaw + t * (b.yaw - a.yaw))
            )
    return out


def foot_events(robot, terrain, poses, *, height=0.125, window=0.5, roll=25 * DEG, merge=1.0):
    """Per leg, the stretches of the foot's track the wheel cannot roll over.

    A sample pair (i, j) within ``window`` of track length is steep when the height
    difference exceeds ``height + (s_j - s_i) tan(roll)``; steep samples form runs, and runs
    closer than ``merge`` along the track are one event. Sampled every 2 cm with
    Terrain.height_at, independently of the planner's own sampling.
    """
    dp = dense_poses(poses)
    feet = np.stack([robot.nominal_foot_xy(p) for p in dp], axis=1)  # (6, N, 2)
    events = []
    tan = math.tan(roll)
    for leg in range(6):
        xy = feet[leg]
        h = terrain.height_at(xy, outside="nan")
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        steep = np.zeros(len(h), dtype=bool)
        lag = 1
        while lag < len(h):
            ds = s[lag:] - s[:-lag]
            ok = (ds <= window + 1e-9) | (lag == 1)
            if not ok.any():
                break
            hit = ok & (np.abs(h[lag:] - h[:-lag]) - ds * tan > height)
            for i in np.flatnonzero(hit):
                steep[i : i + lag + 1] = True
            lag += 1
        runs: list[list[int]] = []
        for k in np.flatnonzero(steep):
            if runs and s[k] - s[runs[-1][1]] < merge:
                runs[-1][1] = k
            else:
                runs.append([k, k])
        events.append(runs)
    return events


def constraint_violations(planner, terrain, poses, per_primitive: int = 11) -> list[str]:
    """Check reach, spread and belly clearance at poses sampled along every primitive."""
    lim = planner.limits
    robot_r = planner.chassis_radius
    rr = np.linspace(0.0, robot_r, 12)
    aa = np.linspace(0.0, 2 * math.pi, 48, endpoint=False)
    disk = np.concatenate(
        [[[0.0, 0.0]], [(r * math.cos(a), r * math.sin(a)) for r in rr[1:] for a in aa]]
    )
    bad = []
    samples = [poses[0]]
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        for t in np.linspace(0.0, 1.0, per_primitive)[1:]:
            samples.append(
                ao.Pose2(a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), a.yaw + t * (b.yaw - a.yaw))
            )
    for p in samples:
        feet = planner.foot_xy(p)
        z = terrain.height_at(feet, outside="nan")
        if not np.all(np.isfinite(z)):
            bad.append(f"{p}: foot off the map or on unknown ground")
            continue
        mean = z.mean()
        if z.max() - z.min() > lim.spread + 1e-9:
            bad.append(f"{p}: spread {z.max() - z.min():.3f} m")
        if np.any(z - mean > lim.rise + 1e-9) or np.any(z - mean < lim.drop - 1e-9):
            bad.append(f"{p}: a foot {np.round(z - mean, 3)} m from the mean")
        under = terrain.height_at(disk + p.xy, outside="nan")
        if np.nanmax(under) - mean > planner.belly_limit + 1e-9:
            bad.append(f"{p}: belly clearance {np.nanmax(under) - mean:.3f} m")
    return bad


def assert_lattice_path(planner, plan) -> None:
    """Start first; consecutive poses one primitive apart (lattice translation or rotation)."""
    s = planner.step
    moves = {(a, b) for a in range(-2, 3) for b in range(-2, 3) if 0 < a * a + b * b <= 5}
    c, sn = math.cos(plan.lattice_heading), math.sin(plan.lattice_heading)
    for a, b in zip(plan.poses[:-1], plan.poses[1:], strict=True):
        if a.yaw == b.yaw:
            dx, dy = b.x - a.x, b.y - a.y  # in the lattice frame (u towards the goal)
            key = (round((c * dx + sn * dy) / s, 9), round((-sn * dx + c * dy) / s, 9))
            assert key in {(float(m), float(n)) for m, n in moves}, (a, b)
        else:
            assert a.x == pytest.approx(b.x, abs=1e-12) and a.y == pytest.approx(b.y, abs=1e-12)
            assert abs(b.yaw - a.yaw) == pytest.approx(planner.yaw_step, abs=1e-12)


# ------------------------------------------------------------------------------ reach limits
def test_reach_limits_from_the_leg_geometry_and_ik(robot):
    lim = reach_limits(robot)
    g = robot.leg
    assert lim.source == "ik"
    assert lim.rise == pytest.approx(robot.NOMINAL_HIP_HEIGHT - g.ankle_to_ground)  # 0.75 m
    chassis = se3_from_pose2(ao.Pose2(0.0, 0.0, 0.0), lim.hip_height)
    below = np.array([[2.5, 0.0, lim.drop + 0.005], [2.5, 0.0, lim.drop - 0.005]])
    _, _, ok = robot.leg_ik_batch(0, chassis, below, extension_margin=lim.extension_margin)
    assert ok.tolist() == [True, False]  # the drop is where the leg runs out of reach
    assert lim.spread == pytest.approx(lim.rise - lim.drop)
    assert lim.climb == pytest.approx(1.2 * lim.rise)
    assert 0.8 <= lim.climb <= 1.0
    assert lim.roll_height == pytest.approx(0.5 * g.wheel_radius)
    geom = reach_limits(None)
    assert geom.source == "geometry"
    for name in ("rise", "drop", "spread", "climb", "roll_height"):
        assert getattr(geom, name) == pytest.approx(getattr(lim, name), abs=2e-3), name
    with pytest.raises(InvalidInput, match="beyond the legs' reach"):
        reach_limits(robot, foot_radius=6.0)
    with pytest.raises(InvalidInput, match="ankles above the hips"):
        reach_limits(None, hip_height=0.4)
    with pytest.raises(InvalidInput):
        reach_limits(None, extension_margin=-0.1)


# ------------------------------------------------------------------------------ basics
def test_flat_ground_straight_plan_costs_six_times_the_distance(robot, flat):
    cp = ChassisPlanner(robot, flat)
    plan = cp.plan(ao.Pose2(-3.0, 0.1, 0.3), ao.Pose2(3.0, 0.1, 0.3), tolerance=0.1)
    assert plan.status is ao.Status.OK and plan.success
    assert plan.poses[0] == ao.Pose2(-3.0, 0.1, 0.3)
    assert plan.poses[-1].x == pytest.approx(3.0) and plan.poses[-1].y == pytest.approx(0.1)
    assert plan.cost == pytest.approx(6 * 6.0)  # six feet, 6 m each, nothing else
    assert plan.cost_terms["distance"] == pytest.approx(36.0)
    assert plan.n_events == 0 and plan.legs_with_events == ()
    assert all(p.yaw == 0.3 for p in plan.poses)
    assert_lattice_path(cp, plan)
    assert plan.expansions <= 100  # the heuristic is nearly exact on flat ground
    assert plan.foot_tracks.shape[0] == 6 and plan.foot_tracks.shape[2] == 3
    assert np.allclose(plan.foot_tracks[:, 0, :2], robot.nominal_foot_xy(plan.poses[0]))


def test_goal_yaw_is_the_actual_yaw_unless_symmetric(robot, flat):
    cp = ChassisPlanner(robot, flat)
    start, goal = ao.Pose2(-2.0, 0.0, 0.0), ao.Pose2(2.0, 0.0, 60 * DEG)
    turn = cp.plan(start, goal, tolerance=0.1)
    rot = 6 * 2.5 * 15 * DEG  # six feet on 15 deg arcs of radius 2.5 m
    assert turn.status is ao.Status.OK
    assert turn.poses[-1].yaw == pytest.approx(60 * DEG)
    assert sum(p.kind == "rotate" for p in turn.primitives) == 4
    assert turn.cost == pytest.approx(6 * 4.0 + 4 * rot)
    sym = cp.plan(
        start, goal, tolerance=0.1, symmetric=True
    )  # same six foot spots: no need to turn
    assert sym.cost == pytest.approx(24.0)
    assert sym.poses[-1].yaw == 0.0
    anyyaw = cp.plan(start, goal, tolerance=0.1, yaw_tolerance=math.pi)
    assert anyyaw.cost == pytest.approx(24.0) and anyyaw.yaw_symmetric
    # yaws stay continuous (not wrapped): a 195 deg turn from 170 deg ends at 365 deg
    wrap = cp.plan(
        ao.Pose2(0.0, 0.0, 170 * DEG), ao.Pose2(0.0, 0.0, 5 * DEG), yaw_tolerance=1 * DEG
    )
    yaws = np.array([p.yaw for p in wrap.poses])
    assert np.allclose(np.abs(np.diff(yaws)), 15 * DEG)
    assert math.cos(yaws[-1] - 5 * DEG) == pytest.approx(1.0)


def test_start_already_at_the_goal(robot, flat):
    cp = ChassisPlanner(robot, flat)
    plan = cp.plan(ao.Pose2(1.0, 1.0, 0.2), ao.Pose2(1.1, 1.0, 0.2))
    assert plan.status is ao.Status.OK
    assert plan.poses == [ao.Pose2(1.0, 1.0, 0.2)] and plan.primitives == []
    assert plan.cost == 0.0 and plan.nodes_expanded == 1


def test_planner_without_a_robot_uses_the_shipped_numbers(robot, flat):
    a = ChassisPlanner(flat)
    b = ChassisPlanner(robot, flat)
    assert a.limits.rise == pytest.approx(b.limits.rise)
    assert a.limits.drop == pytest.approx(b.limits.drop, abs=2e-3)
    assert a.chassis_radius == pytest.approx(b.chassis_radius)
    assert a.belly_limit == pytest.approx(b.belly_limit)
    pa = a.plan(ao.Pose2(0, 0, 0), ao.Pose2(2, 1, 0))
    pb = b.plan(ao.Pose2(0, 0, 0), ao.Pose2(2, 1, 0))
    assert pa.cost == pytest.approx(pb.cost)
    assert [p.as_array().tolist() for p in pa.poses] == [p.as_array().tolist() for p in pb.poses]


# ------------------------------------------------------------------------------ Figure 7
def test_figure7_turning_puts_only_the_front_and_back_legs_over_the_ridge(robot, ridge, fig7):
    free, fixed = fig7
    assert free.status is ao.Status.OK and fixed.status is ao.Status.OK
    ev_free = foot_events(robot, ridge, free.poses)
    ev_fixed = foot_events(robot, ridge, fixed.poses)
    legs_free = [leg for leg in range(6) if ev_free[leg]]
    legs_fixed = [leg for leg in range(6) if ev_fixed[leg]]
    assert legs_fixed == [0, 2, 3, 5]  # yaw 30 deg: four legs step over the ridge
    assert len(legs_free) == 2  # turned: only two legs step over it...
    assert (legs_free[1] - legs_free[0]) == 3  # ...opposite ones: the front and the back leg
    # the planner's own accounting agrees with the independent sampler
    assert list(free.legs_with_events) == legs_free
    assert list(fixed.legs_with_events) == legs_fixed
    assert all(p.yaw == 30 * DEG for p in fixed.poses)
    assert free.cost < fixed.cost
    # when the stepping legs cross the ridge they are on the travel line (front and back)
    for leg in legs_free:
        for e in free.events[leg]:
            pose = free.poses[e.first_primitive]
            foot = robot.nominal_foot_xy(pose)[leg]
            assert abs(foot[1] - pose.y) < 0.8
    # the ridge is unavoidable: the free plan still steps with two legs
    assert free.n_events >= 2


def test_figure7_plans_respect_the_constraints(cp_ridge, ridge, fig7):
    for plan in fig7:
        assert_lattice_path(cp_ridge, plan)
        assert constraint_violations(cp_ridge, ridge, plan.poses) == []
        assert max(abs(p.y) for p in plan.poses) <= 0.5  # the walls hold the robot in


# ------------------------------------------------------------------------------ straight
@pytest.mark.parametrize(
    ("height", "angle_deg", "yaw_deg"),
    [(0.5, 30.0, 41.0), (-0.6, 90.0, 90.0), (0.7, -50.0, -50.0)],
)
def test_terrain_uniform_across_the_travel_direction_gives_a_straight_plan(
    robot, height, angle_deg, yaw_deg
):
    """A ledge (up or down) crossed head-on: nothing says turn aside, so the plan does not.

    The ledge is the same all along its edge; the goal lies straight across it. Every pose
    stays within 5 cm of the start-goal line (the grid's staircase along an edge at an angle
    is no reason to weave), each foot meets the edge once (sampled independently) and the
    plan keeps the reach and belly constraints.
    """
    a = angle_deg * DEG
    t = ao.Terrain.ledge(height=height, distance=3.0, angle=a, size=(22, 22), resolution=0.1)
    cp = ChassisPlanner(robot, t)
    start = ao.Pose2(0.0, 0.0, yaw_deg * DEG)
    goal = ao.Pose2(6.1 * math.cos(a), 6.1 * math.sin(a), 0.0)
    plan = cp.plan(start, goal, yaw_tolerance=math.pi)
    assert plan.status is ao.Status.OK
    across = np.array([-math.sin(a), math.cos(a)])
    lateral = [abs(float(np.dot(p.xy, across))) for p in plan.poses]
    assert max(lateral) <= 0.05
    assert plan.poses[-1].distance(goal) <= cp.step + 1e-9
    assert [len(e) for e in foot_events(robot, t, plan.poses)] == [1] * 6
    assert constraint_violations(cp, t, plan.poses) == []
    assert_lattice_path(cp, plan)


# (kind, size, edge angle [deg], resolution [m], start yaw [deg], yaw free): the cases that
# wove before faces became a terrain property (a 0.15 m face at 0.05 m is just above the event
# threshold 0.125 + 0.05 tan 25 deg = 0.148 m head-on and below it for a track at 26.6 deg;
# adjacent feet abreast of a 30 deg face), and neighbours of each
ATLAS_FAST = [
    ("ledge", 0.15, 0.0, 0.05, 0.0, False),
    ("ledge", -0.15, 90.0, 0.05, 0.0, False),
    ("trench", 0.15, 0.0, 0.05, 0.0, False),
    ("steps", 0.15, 60.0, 0.05, 0.0, True),
    ("ledge", 0.2, 30.0, 0.05, 0.0, False),
    ("ledge", 0.2, 0.0, 0.1, 0.0, False),
    ("ledge", -0.3, 30.0, 0.1, 0.0, True),
    ("ramp", 10.0, 30.0, 0.1, 0.0, False),
]


@pytest.mark.parametrize(("kind", "size", "angle_deg", "res", "yaw_deg", "free"), ATLAS_FAST)
def test_uniform_atlas_cases_give_straight_plans(robot, kind, size, angle_deg, res, yaw_deg, free):
    """Terrain uniform across the travel direction (ledges near the event threshold, a
    trench, two steps, a ramp; edges at 0-90 deg to the grid): every pose within 5 cm of the
    start-goal line, the goal reached, the constraints kept (checked independently)."""
    case = uniform_case(kind, size, angle_deg, res, distance=3.3, yaw_deg=yaw_deg, yaw_free=free)
    cp = ChassisPlanner(robot, case.terrain)
    plan = cp.plan(case.start, case.goal, yaw_tolerance=math.pi if free else None)
    assert plan.status is ao.Status.OK
    lateral = [abs(-math.sin(case.angle) * p.x + math.cos(case.angle) * p.y) for p in plan.poses]
    assert max(lateral) <= 0.05, plan.poses
    assert lateral_deviation(plan.poses, case.start, case.goal) == pytest.approx(max(lateral))
    assert plan.poses[-1].distance(case.goal) <= cp.step + 1e-9
    assert constraint_violations(cp, case.terrain, plan.poses) == []


def test_a_face_costs_one_event_whatever_the_direction_it_is_crossed_in(robot):
    """A 0.15 m step at 0.05 m: its one-cell face rises 0.15 m over 0.05 m, more than the
    event threshold 0.125 + 0.05 tan 25 deg = 0.148 m, so it is a face; a foot track crossing
    it head-on or at 26.6 or 45 deg pays one event (the terrain says it is a face, not the
    track's sampling). At 0.1 m the same step rises over 0.1 m (threshold 0.172 m): no face."""
    t = ao.Terrain.ledge(height=0.15, distance=3.0, size=(22, 22), resolution=0.05)
    cp = ChassisPlanner(robot, t)
    pen = cp.cost_model.event_penalty
    for dy in (0.0, 0.125, 0.25):  # per 0.25 m along x
        line = [ao.Pose2(0.25 * k, dy * k - 1.5, 0.0) for k in range(25)]
        ev = cp.evaluate(line)
        assert ev.status is ao.Status.OK
        assert ev.cost_terms["events"] == pytest.approx(6 * pen, rel=1e-6), dy
    face = face_cells(np.asarray(t.elevation), 0.05, 0.125, 0.5, math.tan(25 * DEG))
    cols = np.flatnonzero(face.any(axis=0))
    assert np.allclose(t.x[cols], [3.0, 3.05])  # the last ground and the first plateau cell
    assert face[:, cols].all()
    coarse = ao.Terrain.ledge(height=0.15, distance=3.0, size=(22, 22), resolution=0.1)
    assert not face_cells(np.asarray(coarse.elevation), 0.1, 0.125, 0.5, 0.4663).any()
    line = [ao.Pose2(0.25 * k, 0.0, 0.0) for k in range(25)]
    assert ChassisPlanner(robot, coarse).evaluate(line).cost_terms["events"] == 0.0


# (depth [m], edge angle [deg], resolution [m], distance [m], yaw free): 0.6 m trenches whose
# two faces' bands meet across the floor; each wove 0.25-0.75 m before a face run split where
# the track's height turns
TRENCHES = [
    (0.3, 30.0, 0.1, 3.3, False),
    (0.3, 15.0, 0.1, 2.0, True),
    (0.3, 15.0, 0.05, 2.0, True),
]


@pytest.mark.parametrize(("depth", "angle_deg", "res", "distance", "free"), TRENCHES)
def test_a_trench_at_an_angle_to_the_grid_gives_a_straight_plan(
    robot, depth, angle_deg, res, distance, free
):
    """A 0.6 m trench crossed at 15 or 30 deg to the grid: every pose within 5 cm of the
    start-goal line, the goal reached, the constraints kept (checked independently)."""
    case = uniform_case("trench", depth, angle_deg, res, distance=distance, yaw_free=free)
    cp = ChassisPlanner(robot, case.terrain)
    plan = cp.plan(case.start, case.goal, yaw_tolerance=math.pi if free else None)
    assert plan.status is ao.Status.OK
    assert lateral_deviation(plan.poses, case.start, case.goal) <= 0.05, plan.poses
    assert plan.poses[-1].distance(case.goal) <= cp.step + 1e-9
    assert constraint_violations(cp, case.terrain, plan.poses) == []


@pytest.mark.parametrize("angle_deg", [15.0, 30.0])
def test_a_trench_costs_a_descent_and_a_climb_per_foot_on_every_parallel_line(robot, angle_deg):
    """Each foot crossing a 0.3 m deep, 0.6 m wide trench goes down one face and up another:
    two events per foot, 12 in all, on every line parallel to the travel direction and however
    the line is cut (0.25 m moves or one 6.5 m move). A face run that spanned both faces and
    was seen only in part by a primitive's look-ahead counted 12.8-13.4 on 0.25 m moves before."""
    case = uniform_case("trench", 0.3, angle_deg, 0.1, distance=3.3)
    cp = ChassisPlanner(robot, case.terrain)
    pen = cp.cost_model.event_penalty
    c, s = math.cos(case.angle), math.sin(case.angle)
    for off in (0.0, -0.125, 0.25, 0.4):
        for step in (0.25, 6.5):
            n = int(round(6.5 / step))
            line = [
                ao.Pose2(step * k * c - off * s, step * k * s + off * c, 0.0) for k in range(n + 1)
            ]
            ev = cp.evaluate(line)
            assert ev.status is ao.Status.OK
            assert ev.cost_terms["events"] == pytest.approx(12 * pen, rel=1e-6), (off, step)


def test_a_straight_run_pays_once_per_face_however_it_is_cut(robot):
    """King moves (0.25 m) or long moves, up to one 6 m move: the same cost, events and all.

    Along a lattice line the six feet cross a sharp 0.5 m ledge once each; the planner's
    event term is one event_penalty per foot crossing, whether the line is cut into 0.25 m
    translations or into translations of four times that (evaluated pose sequences).
    """
    t = ao.Terrain.ledge(height=0.5, distance=3.0, size=(22, 22), resolution=0.05)
    cp = ChassisPlanner(robot, t)
    pen = cp.cost_model.event_penalty
    costs = []
    for step in (0.25, 0.5, 1.0, 6.0):
        n = int(round(6.0 / step))
        line = [ao.Pose2(step * k, 0.3, 0.2) for k in range(n + 1)]
        ev = cp.evaluate(line)
        assert ev.status is ao.Status.OK
        assert ev.cost_terms["events"] == pytest.approx(6 * pen, rel=1e-6), step
        assert ev.n_events == 6
        costs.append(ev.cost)
    assert costs == pytest.approx([costs[0]] * len(costs), rel=1e-9)  # one move or 24


# ------------------------------------------------------------------------------ boulder field
def test_boulder_field_needs_fewer_events_than_the_straight_baseline(robot, field, field_plan):
    cp, plan = field_plan
    assert plan.status is ao.Status.OK
    baseline = [ao.Pose2(-6.0 + 0.25 * k, 0.0, 0.0) for k in range(49)]
    n_plan = sum(len(r) for r in foot_events(robot, field, plan.poses))
    n_base = sum(len(r) for r in foot_events(robot, field, baseline))
    assert n_base >= 4
    assert n_plan < n_base
    assert plan.n_events <= n_plan  # the planner's own events, at its coarser sampling
    ev = cp.evaluate(baseline)
    assert ev.n_events > plan.n_events and ev.cost > plan.cost
    assert_lattice_path(cp, plan)
    # zig-zags / turns: the plan is not the straight line at fixed yaw
    assert len({round(p.y, 6) for p in plan.poses}) > 1 or len({p.yaw for p in plan.poses}) > 1


def test_boulder_field_plan_respects_the_constraints(field, field_plan):
    cp, plan = field_plan
    assert constraint_violations(cp, field, plan.poses) == []


def test_tall_rocks_are_passed_between_or_around_not_over(robot):
    t = tall_rocks()
    cp = ChassisPlanner(robot, t)
    straight = [ao.Pose2(-6.0 + 0.25 * k, 0.0, 0.0) for k in range(49)]
    assert constraint_violations(cp, t, straight), "the straight line must violate a constraint"
    assert cp.evaluate(straight).status is ao.Status.INFEASIBLE
    plan = cp.plan(ao.Pose2(-6.0, 0.0, 0.0), ao.Pose2(6.0, 0.0, 0.0), yaw_tolerance=math.pi)
    assert plan.status is ao.Status.OK
    assert constraint_violations(cp, t, plan.poses) == []
    assert_lattice_path(cp, plan)


def test_cost_is_the_sum_of_primitive_costs_and_at_least_the_heuristic(field_plan):
    cp, plan = field_plan
    assert plan.cost == pytest.approx(sum(p.cost for p in plan.primitives))
    assert plan.cost == pytest.approx(sum(plan.cost_terms.values()))
    assert plan.cost >= 6 * (12.0 - 0.25) - 1e-9  # admissible heuristic at the start
    again = cp.evaluate(plan.poses)
    assert again.cost == pytest.approx(plan.cost, rel=1e-9)
    assert [len(e) for e in again.events] == [len(e) for e in plan.events]
    for prim in plan.primitives:
        assert prim.distance == pytest.approx(
            6 * math.hypot(prim.dx, prim.dy) + 6 * 2.5 * abs(prim.dyaw)
        )
        assert prim.cost >= prim.distance - 1e-9


def test_optimal_against_fixed_orientation_on_the_same_lattice(cp_ridge, fig7):
    free, fixed = fig7
    # the fixed-yaw plan is a feasible plan of the free search: the free optimum is no dearer
    assert free.cost <= fixed.cost + 1e-9
    again = cp_ridge.evaluate(fixed.poses)
    assert again.cost == pytest.approx(fixed.cost, rel=1e-9)


# ------------------------------------------------------------------------------ goals
def test_horizon_goal_is_reached_on_the_arc(robot, field):
    cp = ChassisPlanner(robot, field)
    start = ao.Pose2(-6.0, 0.0, 0.0)
    goal = HorizonGoal(center_xy=(-6.0, 0.0), radius=8.0, heading=5 * DEG, half_angle=20 * DEG)
    plan = cp.plan(start, goal)
    assert plan.status is ao.Status.OK
    end = plan.poses[-1]
    d = math.hypot(end.x + 6.0, end.y)
    bearing = math.atan2(end.y, end.x + 6.0)
    assert abs(d - 8.0) <= 0.25 + 1e-9
    assert abs(bearing - 5 * DEG) <= 20 * DEG + 1e-9
    assert goal.contains(end)
    assert plan.cost >= 6 * (8.0 - 0.25) - 1e-9
    assert constraint_violations(cp, field, plan.poses) == []


def test_goal_distance_bounds_are_lower_bounds():
    rng = np.random.default_rng(0)
    hg = HorizonGoal(center_xy=(1.0, -2.0), radius=5.0, heading=1.0, half_angle=0.4, tolerance=0.3)
    pg = PoseGoal(ao.Pose2(2.0, 1.0, 0.0), tolerance=0.4)
    pts = rng.uniform(-10, 10, size=(500, 2))
    arc = hg.arc(2000)
    for goal, accepted in ((hg, arc), (pg, pg.pose.xy[None, :])):
        lb = goal.distance_xy(pts[:, 0], pts[:, 1])
        true = np.min(
            np.hypot(
                pts[:, None, 0] - accepted[None, :, 0], pts[:, None, 1] - accepted[None, :, 1]
            ),
            axis=1,
        )
        assert np.all(lb <= np.maximum(true - goal.tolerance, 0.0) + 1e-6)
        assert np.all(goal.contains_xy(accepted[:, 0], accepted[:, 1]))
    assert not hg.contains_xy(1.0, -2.0)  # the centre is not on the horizon
    x0, x1, y0, y1 = hg.bbox()
    assert x0 <= arc[:, 0].min() and arc[:, 0].max() <= x1 and y0 <= arc[:, 1].min()
    assert pg.accepts_yaw(pg.pose.yaw + 60 * DEG) is not None
    assert not bool(pg.accepts_yaw(60 * DEG))
    assert bool(PoseGoal(pg.pose, symmetric=True).accepts_yaw(60 * DEG))
    assert bool(PoseGoal(pg.pose, yaw_tolerance=math.pi).accepts_yaw(2.0))


# ------------------------------------------------------------------------------ failures
def test_wall_gives_no_path_not_a_hang(robot):
    t = wall_across()
    cp = ChassisPlanner(robot, t)
    start, goal = ao.Pose2(-4.0, 0.0, 0.0), ao.Pose2(4.0, 0.0, 0.0)
    plan = cp.plan(start, goal, yaw_tolerance=math.pi)
    assert plan.status is ao.Status.NO_PATH and not plan.success
    assert math.isinf(plan.cost) and plan.poses == [start]
    assert 0 < plan.expansions < 20_000
    limited = cp.plan(start, goal, yaw_tolerance=math.pi, max_expansions=50)
    assert limited.status is ao.Status.NODE_LIMIT
    assert limited.expansions == 51
    assert limited.poses[0] == start and "budget" in limited.message
    timed = cp.plan(start, goal, max_expansions=10**7, time_limit=1e-3)
    assert timed.status is ao.Status.TIMEOUT


def test_infeasible_start_and_empty_goal_are_no_path(robot):
    t = tall_rocks()
    cp = ChassisPlanner(robot, t)
    on_rock = ao.Pose2(-1.5, 0.3, 0.0)  # the chassis over a 1.3 m rock
    assert not cp.check_pose(on_rock)["feasible"]
    assert any("belly" in v for v in cp.check_pose(on_rock)["violations"])
    plan = cp.plan(on_rock, ao.Pose2(5.0, 0.0, 0.0))
    assert plan.status is ao.Status.NO_PATH and "start" in plan.message
    off_map_arc = HorizonGoal(center_xy=(0.0, 0.0), radius=30.0, heading=0.0, half_angle=0.2)
    empty = cp.plan(ao.Pose2(-6.0, 0.0, 0.0), off_map_arc)
    assert empty.status is ao.Status.NO_PATH and "no lattice pose" in empty.message


def test_bad_input_raises(robot, flat):
    cp = ChassisPlanner(robot, flat)
    with pytest.raises(InvalidInput):
        cp.plan((0.0, 0.0, 0.0), ao.Pose2(1, 0, 0))
    with pytest.raises(InvalidInput):
        cp.plan(ao.Pose2(0, 0, 0), (1.0, 0.0))
    with pytest.raises(InvalidInput, match="set them on the goal"):
        cp.plan(ao.Pose2(0, 0, 0), PoseGoal(ao.Pose2(1, 0, 0)), tolerance=0.5)
    with pytest.raises(OffMap):
        cp.plan(ao.Pose2(8.5, 0, 0), ao.Pose2(0, 0, 0))
    with pytest.raises(OffMap):
        cp.plan(ao.Pose2(0, 0, 0), ao.Pose2(30, 0, 0))
    with pytest.raises(InvalidInput):
        cp.plan(ao.Pose2(0, 0, 0), ao.Pose2(1, 0, 0), max_expansions=0)
    with pytest.raises(InvalidInput):
        cp.plan(ao.Pose2(0, 0, 0), ao.Pose2(1, 0, 0), time_limit=0.0)
    with pytest.raises(InvalidInput):
        cp.plan(ao.Pose2(0, 0, 0), ao.Pose2(1, 0, 0), terrain="flat")
    with pytest.raises(InvalidInput, match="neither a translation"):
        cp.evaluate([ao.Pose2(0, 0, 0), ao.Pose2(1, 0, 0.5)])
    with pytest.raises(InvalidInput):
        cp.evaluate([])
    with pytest.raises(OffMap):
        cp.evaluate([ao.Pose2(0, 0, 0), ao.Pose2(50, 0, 0)])
    with pytest.raises(InvalidInput):
        cp.check_pose((0, 0, 0))
    with pytest.raises(InvalidInput, match="multiple of 6"):
        ChassisPlanner(robot, flat, n_yaw=20)
    with pytest.raises(InvalidInput, match="8 or 16"):
        ChassisPlanner(robot, flat, directions=12)
    with pytest.raises(InvalidInput):
        ChassisPlanner(robot, flat, step=0.0)
    with pytest.raises(InvalidInput):
        ChassisPlanner(robot, "terrain")
    with pytest.raises(InvalidInput):
        ChassisPlanner("robot", flat)
    with pytest.raises(InvalidInput):
        ChassisPlanner(robot, flat, cost_model={"event_penalty": 1})
    with pytest.raises(InvalidInput):
        ChassisPlanner(robot, flat, limits=(0.7, -1.2))
    with pytest.raises(InvalidInput):
        ChassisCostModel(event_penalty=-1.0)
    with pytest.raises(InvalidInput):
        ChassisCostModel(undesirable_slope=2.0)
    with pytest.raises(InvalidInput):
        PoseGoal((1.0, 2.0))
    with pytest.raises(InvalidInput):
        PoseGoal(ao.Pose2(0, 0, 0), tolerance=0.0)
    with pytest.raises(InvalidInput):
        HorizonGoal((0.0, 0.0), radius=5.0, heading=0.0, half_angle=4.0)
    with pytest.raises(InvalidInput):
        HorizonGoal((0.0, 0.0, 1.0), radius=5.0, heading=0.0, half_angle=0.5)
    with pytest.raises(InvalidInput):
        HorizonGoal((0.0, 0.0), radius=-5.0, heading=0.0, half_angle=0.5)
    with pytest.raises(InvalidInput):
        cp.with_terrain(None)


def test_damaged_input_raises_typed_errors_saying_what_to_change(robot, flat):
    """NaN poses, a goal off the map, a NaN / negative / infinite / non-numeric yaw tolerance,
    a non-positive position tolerance and non-bool flags raise InvalidInput or OffMap (never a
    raw error), and each message names the argument and the range it must be in."""
    cp = ChassisPlanner(robot, flat)
    start, goal = ao.Pose2(0, 0, 0), ao.Pose2(1, 0, 0)
    with pytest.raises(InvalidInput, match="Pose2.x must be a finite number"):
        ao.Pose2(float("nan"), 0.0, 0.0)
    damaged = object.__new__(ao.Pose2)  # a pose that skipped its own check
    for name, value in (("x", float("nan")), ("y", 0.0), ("yaw", 0.0)):
        object.__setattr__(damaged, name, value)
    with pytest.raises(InvalidInput, match="start must be a Pose2 of finite x, y"):
        cp.plan(damaged, goal)
    with pytest.raises(InvalidInput, match="goal must be a Pose2 of finite x, y"):
        cp.plan(start, damaged)
    with pytest.raises(OffMap, match=r"off the terrain map .*give a goal on the map"):
        cp.plan(start, ao.Pose2(30.0, 0.0, 0.0))
    with pytest.raises(OffMap, match=r"feet \[.*\] are off the terrain map .*start with"):
        cp.plan(ao.Pose2(9.0, 0.0, 0.0), goal)
    for bad in (float("nan"), -0.1, float("inf"), "0.1", True):
        with pytest.raises(InvalidInput, match=r"yaw_tolerance must be a finite angle >= 0.*pi"):
            cp.plan(start, goal, yaw_tolerance=bad)
    for bad in (float("nan"), -1.0, 0.0):
        with pytest.raises(InvalidInput, match="tolerance must be a finite distance > 0"):
            cp.plan(start, goal, tolerance=bad)
    with pytest.raises(InvalidInput, match="symmetric must be True or False"):
        cp.plan(start, goal, symmetric="yes")
    with pytest.raises(InvalidInput, match="allow_rotation must be True or False"):
        cp.plan(start, goal, allow_rotation=None)
    with pytest.raises(InvalidInput, match="time_limit"):
        cp.plan(start, goal, time_limit=float("nan"))
    # the accepted extremes still plan
    assert cp.plan(start, goal, yaw_tolerance=0.0).status is ao.Status.OK
    assert cp.plan(start, goal, yaw_tolerance=math.pi).status is ao.Status.OK


# ------------------------------------------------------------------------------ replanning
def test_replanning_on_new_terrain(robot, flat, field):
    cp = ChassisPlanner(robot, flat)
    start, goal = ao.Pose2(-6.0, 0.0, 0.0), ao.Pose2(6.0, 0.0, 0.0)
    on_flat = cp.plan(start, goal, yaw_tolerance=math.pi)
    a = cp.plan(start, goal, yaw_tolerance=math.pi, terrain=field)
    b = cp.with_terrain(field).plan(start, goal, yaw_tolerance=math.pi)
    assert a.status is ao.Status.OK and b.status is ao.Status.OK
    assert a.cost == pytest.approx(b.cost)
    assert [p.as_array().tolist() for p in a.poses] == [p.as_array().tolist() for p in b.poses]
    assert a.cost > on_flat.cost
    assert a.terrain is field and cp.terrain is flat
    # from a new pose on the new terrain (the executive's cycle)
    later = cp.plan(a.poses[len(a.poses) // 2], goal, yaw_tolerance=math.pi, terrain=field)
    assert later.status is ao.Status.OK
    assert later.poses[0] == a.poses[len(a.poses) // 2]


def test_unknown_and_steep_terrain_is_penalised_not_forbidden(robot, flat):
    mask = np.zeros(flat.shape, dtype=bool)
    mask[(np.abs(flat.y) < 4.0)[:, None] & (np.abs(flat.x - 1.0) < 0.5)[None, :]] = True
    t = flat.with_unknown(mask)
    cp = ChassisPlanner(robot, t)
    plan = cp.plan(ao.Pose2(-4.0, 0.0, 0.0), ao.Pose2(5.0, 0.0, 0.0), yaw_tolerance=math.pi)
    assert plan.status is ao.Status.OK  # the unknown band (8 m wide) cannot be avoided
    assert plan.cost_terms["terrain"] > 0.0
    assert any(p.undesirable_legs for p in plan.primitives)


def test_plot_chassis_plan(fig7):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from athlete_opt.viz.chassis import plot_chassis_plan

    free, _ = fig7
    ax = plot_chassis_plan(free)
    assert "elevation events" in ax.get_title()
    assert len(ax.lines) >= 7  # centre + six foot tracks (+ hexagons and events)
    plt.close("all")


@pytest.mark.parametrize("height, wall", [(2.0, True), (0.5, False)])
def test_a_wheel_keeps_clear_of_a_face_the_robot_cannot_climb(robot, height, wall):
    """A foot within wheel radius + wall_clearance of a 2 m face is infeasible; 0.5 m is not.

    The face runs along y = 0 beyond the front foot's reach, the robot stands beside it
    (yaw 0, so foot 0 is at x + 2.5 m). ``height`` above ReachLimits.climb (0.9 m) is a wall.
    """
    t = ao.Terrain.flat(size=(16.0, 16.0), resolution=0.05)
    xx, _ = np.meshgrid(t.x, t.y)
    terrain = t.with_elevation(np.where(xx > 3.0, height, 0.0))
    cp = ChassisPlanner(robot, terrain)
    reach = robot.leg.wheel_radius + cp.cost_model.wall_clearance
    near = cp.check_pose(ao.Pose2(3.0 - 2.5 - reach + 0.1, 0.0, 0.0))  # foot 0 inside it
    far = cp.check_pose(ao.Pose2(3.0 - 2.5 - reach - 0.1, 0.0, 0.0))
    assert far["feasible"]
    assert near["feasible"] is (not wall)
    assert any("wall_clearance" in v for v in near["violations"]) is wall
