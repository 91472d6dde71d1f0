"""Chassis goals (athlete_opt.chassis.goals): distances and acceptance checked by hand geometry.

The arc distance is checked against a dense sampling of the arc (the brute-force minimum over
its points), the yaw tests against angles written out in degrees, the heading against atan2 of
the displacement written out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from athlete_opt.chassis.goals import (
    HorizonGoal,
    PoseGoal,
    goal_point,
    lattice_heading,
)
from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2


def test_a_pose_goal_is_a_disc_around_the_pose():
    g = PoseGoal(Pose2(2.0, -1.0, 0.0), tolerance=0.5)
    # (5, 3) is 5 m from (2, -1) (a 3-4-5 triangle): 4.5 m from the disc
    assert g.distance_xy(5.0, 3.0) == pytest.approx(4.5, abs=1e-12)
    assert g.distance_xy(2.3, -1.4) == 0.0  # 0.5 m away: on the rim
    assert bool(g.contains_xy(2.3, -1.4))
    assert not bool(g.contains_xy(2.31, -1.41))
    assert g.bbox() == (1.5, 2.5, -1.5, -0.5)


def test_pose_goal_yaw_is_compared_modulo_60_deg_only_when_symmetric():
    pose = Pose2(0.0, 0.0, math.radians(10.0))
    plain = PoseGoal(pose, yaw_tolerance=math.radians(5.0))
    sym = PoseGoal(pose, yaw_tolerance=math.radians(5.0), symmetric=True)
    for deg, ok_plain, ok_sym in [
        (10.0, True, True),
        (14.0, True, True),
        (16.0, False, False),
        (70.0, False, True),  # one hexagon sector on: the same six foot spots
        (-50.0, False, True),
        (10.0 + 360.0, True, True),
        (40.0, False, False),
    ]:
        yaw = math.radians(deg)
        assert bool(plain.accepts_yaw(yaw)) is ok_plain, deg
        assert bool(sym.accepts_yaw(yaw)) is ok_sym, deg
    free = PoseGoal(pose, yaw_tolerance=math.pi)
    assert free.yaw_free and bool(np.all(free.accepts_yaw(np.linspace(-4.0, 4.0, 9))))
    assert plain.contains(Pose2(0.1, 0.0, math.radians(12.0)))
    assert not plain.contains(Pose2(0.1, 0.0, math.radians(30.0)))


def _arc_distance_brute(goal: HorizonGoal, x: float, y: float) -> float:
    phi = goal.heading + np.linspace(-goal.half_angle, goal.half_angle, 100_001)
    cx, cy = goal.center_xy
    px, py = cx + goal.radius * np.cos(phi), cy + goal.radius * np.sin(phi)
    return float(np.min(np.hypot(px - x, py - y)))


def test_the_horizon_distance_is_the_distance_to_the_arc():
    g = HorizonGoal(center_xy=(1.0, 2.0), radius=10.0, heading=0.4, half_angle=0.6, tolerance=0.3)
    rng = np.random.default_rng(3)
    pts = rng.uniform(-15.0, 17.0, (60, 2))
    got = g.distance_xy(pts[:, 0], pts[:, 1])
    for (x, y), d in zip(pts, got, strict=True):
        want = max(_arc_distance_brute(g, x, y) - g.tolerance, 0.0)
        assert d == pytest.approx(want, abs=2e-4), (x, y)
    # the centre is a radius away from every arc point; a point on the arc is on it
    assert g.distance_xy(1.0, 2.0) == pytest.approx(10.0 - 0.3, abs=1e-12)
    on = (1.0 + 10.0 * math.cos(0.7), 2.0 + 10.0 * math.sin(0.7))
    assert g.distance_xy(*on) == 0.0 and bool(g.contains_xy(*on))
    # beyond the arc's end (heading + half_angle = 1.0 rad) the nearest point is that end
    end = np.array([1.0 + 10.0 * math.cos(1.0), 2.0 + 10.0 * math.sin(1.0)])
    far = (1.0 + 10.0 * math.cos(1.5), 2.0 + 10.0 * math.sin(1.5))
    assert g.distance_xy(*far) == pytest.approx(np.hypot(*(end - far)) - 0.3, abs=1e-9)
    assert not bool(g.contains_xy(*far))


def test_the_horizon_arc_and_its_box():
    g = HorizonGoal(center_xy=(0.0, 0.0), radius=4.0, heading=math.pi / 2, half_angle=math.pi / 4)
    arc = g.arc(9)
    assert np.allclose(np.hypot(arc[:, 0], arc[:, 1]), 4.0)
    assert np.allclose(
        arc[[0, -1]],
        [
            [4.0 * math.cos(math.pi / 4), 4.0 * math.sin(math.pi / 4)],
            [-4.0 * math.cos(math.pi / 4), 4.0 * math.sin(math.pi / 4)],
        ],
    )
    xmin, xmax, ymin, ymax = g.bbox()
    h = 4.0 * math.sqrt(0.5)
    assert (xmin, xmax) == pytest.approx((-h - 0.25, h + 0.25), abs=1e-9)
    assert (ymin, ymax) == pytest.approx((h - 0.25, 4.0 + 0.25), abs=1e-9)
    # any yaw unless one is asked for; then the plain (or hexagon) comparison
    assert g.yaw_free and bool(g.accepts_yaw(2.5))
    y = HorizonGoal((0.0, 0.0), 4.0, 0.0, 0.5, yaw=0.2, yaw_tolerance=0.1)
    assert not y.yaw_free
    assert bool(y.accepts_yaw(0.25)) and not bool(y.accepts_yaw(0.35))
    assert y.contains(Pose2(4.0, 0.0, 0.2)) and not y.contains(Pose2(4.0, 0.0, 1.0))


def test_goal_point_and_lattice_heading():
    pose = PoseGoal(Pose2(3.0, 4.0, 0.0))
    assert goal_point(pose) == (3.0, 4.0)
    horizon = HorizonGoal((1.0, 1.0), 2.0, math.pi, 0.3)
    assert goal_point(horizon) == pytest.approx((-1.0, 1.0), abs=1e-12)
    assert lattice_heading(Pose2(0.0, 0.0, 1.0), pose) == pytest.approx(math.atan2(4.0, 3.0))
    assert lattice_heading(Pose2(1.0, 1.0, 0.0), horizon) == pytest.approx(math.pi)
    assert lattice_heading(Pose2(3.0, 4.0, 2.0), pose) == 0.0  # already on the goal


@pytest.mark.parametrize(
    "kwargs",
    [
        {"center_xy": (0.0, math.nan), "radius": 1.0, "heading": 0.0, "half_angle": 0.5},
        {"center_xy": (0.0, 0.0, 0.0), "radius": 1.0, "heading": 0.0, "half_angle": 0.5},
        {"center_xy": (0.0, 0.0), "radius": -1.0, "heading": 0.0, "half_angle": 0.5},
        {"center_xy": (0.0, 0.0), "radius": 1.0, "heading": 0.0, "half_angle": 3.5},
        {"center_xy": (0.0, 0.0), "radius": 1.0, "heading": "north", "half_angle": 0.5},
        {"center_xy": (0.0, 0.0), "radius": 1.0, "heading": math.inf, "half_angle": 0.5},
    ],
)
def test_bad_horizon_goals_are_refused(kwargs):
    with pytest.raises(InvalidInput):
        HorizonGoal(**kwargs)


def test_bad_pose_goals_are_refused():
    with pytest.raises(InvalidInput, match="Pose2"):
        PoseGoal((0.0, 0.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(InvalidInput):
        PoseGoal(Pose2(0.0, 0.0, 0.0), tolerance=0.0)
    with pytest.raises(InvalidInput):
        PoseGoal(Pose2(0.0, 0.0, 0.0), yaw_tolerance=-0.1)
