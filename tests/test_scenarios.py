"""Reference scenarios: the facts their docstrings promise."""

from __future__ import annotations

import math

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import scenarios


@pytest.mark.parametrize("angle", [0.0, math.radians(30)])
def test_ledge_goal_puts_all_feet_on_top(robot, angle):
    sc = scenarios.ledge(height=0.4, distance=3.0, angle=angle)
    goal = ao.Pose2(*sc.goal_xy, angle)
    feet = robot.nominal_foot_xy(goal)
    np.testing.assert_allclose(sc.terrain.height_at(feet), 0.4)
    st = robot.nominal_stance(sc.start, sc.terrain)
    assert np.all(np.abs(st.feet[:, 2]) < 1e-9)  # the start: six feet below


def test_boulder_field_keeps_start_and_goal_clear(robot):
    sc = scenarios.boulder_field(seed=2, density=0.05, length=10.0)
    for pose in (sc.start, ao.Pose2(*sc.goal_xy, 0.0)):
        feet = robot.nominal_foot_xy(pose)
        assert np.all(sc.terrain.height_at(feet) == 0.0)
    assert sc.info["rocks"] > 0


def test_base_camp_satellite_misses_the_ridge():
    sc = scenarios.base_camp(seed=0, distance=60.0)
    x, gap = sc.info["ridge_x"], sc.info["ridge_gap_y"]
    y = gap + (8.0 if gap < 0 else -8.0)  # on the ridge, away from its gap
    truth = sc.terrain.height_at(np.array([x, y]))
    sat = sc.satellite.height_at(np.array([x, y]))
    around = sc.terrain.height_at(np.array([x - 3.0, y]))
    assert truth - around > 0.6  # the ridge is there
    assert abs(sat - around) < 0.5  # the satellite map does not show it
    assert sc.satellite.resolution == pytest.approx(2.0)
    with pytest.raises(ao.errors.InvalidInput):
        scenarios.ledge(height=float("nan"))
