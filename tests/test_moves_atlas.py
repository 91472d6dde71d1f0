"""Move planner: a subset of the ledge atlas (benchmarks/bench_moves.py), checked independently.

Every stance of each plan: the support margin from scipy's convex hull, the contact feet on
``terrain.height_at``, the contact-force QP within the torque limits; every foot ends on the far
level. Ledges up and down, at angles to the travel direction, edges at several distances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt.moves import MovePlanner


def problem(robot, height, distance, angle_deg, past=3.5):
    a = math.radians(angle_deg)
    t = ao.Terrain.ledge(height=height, distance=distance, angle=a, size=(30, 24), center=(6, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    x_goal = (distance + past) / math.cos(a)
    n = int(math.ceil(x_goal / 0.5))
    return t, st, [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, n + 1)]


def hull_margin(stance):
    pts = stance.feet[stance.contacts, :2]
    hull = ConvexHull(pts)
    return float((-(hull.equations[:, :2] @ stance.com[:2] + hull.equations[:, 2])).min())


def check(robot, terrain, plan, height, distance, angle_deg, margin):
    assert plan.status is ao.Status.OK, plan.failed_goal
    n = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    final = plan.final_stance
    assert final.contacts.all()
    assert np.all(final.feet[:, :2] @ n > distance + 0.05)  # past the edge
    np.testing.assert_allclose(final.feet[:, 2], height, atol=0.01)  # on the far level
    for st in plan.stances:
        assert hull_margin(st) >= margin - 1e-6
        z = terrain.height_at(st.feet[st.contacts, :2])
        np.testing.assert_allclose(st.feet[st.contacts, 2], z, atol=0.01)
        fr = ao.stability.contact_forces(robot, st)
        assert fr.status is ao.Status.OK, fr.message
        assert fr.max_utilization <= 1.0


@pytest.mark.parametrize(
    "case",
    [
        (0.2, 3.4, 15.0),
        (-0.3, 4.1, 0.0),
        pytest.param((0.5, 4.9, 30.0), marks=pytest.mark.slow),
        pytest.param((0.6, 2.8, 45.0), marks=pytest.mark.slow),
        pytest.param((-0.5, 6.5, 45.0), marks=pytest.mark.slow),
        pytest.param((0.4, 5.7, 0.0), marks=pytest.mark.slow),
    ],
)
def test_atlas_case(robot, case):
    h, d, a = case
    t, st, poses = problem(robot, h, d, a)
    mp = MovePlanner(robot, t)
    plan = mp.plan(st, poses, max_moves=40, max_nodes=150)
    check(robot, t, plan, h, d, a, mp.margin)


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 45.0])
def test_a_blocked_wheel_stops_clear_of_the_face(robot, angle_deg):
    # Where a roll stops at a ledge it cannot roll up, every wheel in contact stays clear of
    # the edge: the wheel (a cylinder of radius r and half-width w, axle across the travel
    # direction) reaches r cos(a) + w sin(a) towards an edge at angle a, so it can be lifted
    # straight up without touching the face (the C-space planner's lift-off check).
    a = math.radians(angle_deg)
    t = ao.Terrain.ledge(height=0.5, distance=3.4, angle=a, size=(30, 24), center=(6, 0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, 8.0, 17)]
    mp = MovePlanner(robot, t)
    path = ao.moves.ChassisPath(poses)
    out = mp.max_roll(st, path, 0.0, path.length)
    assert out.blocked and "rise" in out.blocked
    wheel = next(
        go.geometry
        for go in robot.collision_model.geometryObjects
        if go.name.startswith("leg0_wheel")
    )
    reach = wheel.radius * math.cos(a) + wheel.halfLength * math.sin(a)
    end = out.stances[-1] if out.stances else st
    n = np.array([math.cos(a), math.sin(a)])
    low = end.contacts & (end.feet[:, 2] < 0.25)  # wheels on the ground below the ledge
    gap = 3.4 - end.feet[low, :2] @ n
    assert low.any()
    assert np.all(gap >= reach), (gap.round(3), round(reach, 3))
