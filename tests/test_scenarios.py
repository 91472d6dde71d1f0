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
    for bad in (12.0, float("nan")):  # craters are kept 15 m from the start and the goal
        with pytest.raises(ao.errors.InvalidInput, match="30 m"):
            scenarios.base_camp(distance=bad)


@pytest.mark.slow
@pytest.mark.parametrize(
    "seed",
    [
        1,  # reaches the camp since session 7 (the recentring steps)
        4,  # session 8: reaches it again (drift recalibrated before the refusal)
    ],
)
def test_base_camp_seeds_that_used_to_fail_reach_the_camp(robot, seed):
    """Seed 1: the ridge's 7 m gap straddles two route cells; seed 4: it is entered off-centre.

    The closed loop (satellite route, camera refinement, chassis and move planners, the
    simulator) reaches the camp with six feet down, and the last route crosses the ridge
    through its gap (a footprint's half-width of the gap's centre), not over the rocks.
    Minutes of wall time per seed (``benchmarks/bench_basecamp.py`` runs seeds 0-9).
    """
    from athlete_opt.executive import AutoApprove, Executive

    sc = scenarios.base_camp(seed=seed)
    sim = ao.sim.Simulator(robot, sc.terrain, seed=seed)
    sim.reset(robot.nominal_stance(sc.start, sc.terrain))
    ex = Executive(robot, sim, operator=AutoApprove(), plan_trajectories=False)
    result = ex.run(sc.goal_xy, satellite=sc.satellite)
    assert result.success, result.message
    state = sim.state()
    assert np.linalg.norm(state.q[:2] - np.asarray(sc.goal_xy)) < 1.0 and all(state.contacts)
    # the last route that crosses the ridge line (the satellite's first routes may cross it
    # anywhere, before the cameras see it; replans made past the ridge do not cross it)
    # crosses it through the gap
    routes = [t for t in ex.db.tokens(timeline="route") if "xy" in (t.params or {})]
    x = sc.info["ridge_x"]
    crossings = []
    for r in routes:
        xy = np.asarray(r.params["xy"], dtype=float)
        ks = np.flatnonzero(np.diff(np.sign(xy[:, 0] - x)) != 0)
        if ks.size:
            a, b = xy[ks[0]], xy[ks[0] + 1]
            crossings.append(a[1] + (x - a[0]) / (b[0] - a[0]) * (b[1] - a[1]))
    assert crossings, "no route crosses the ridge"
    assert abs(crossings[-1] - sc.info["ridge_gap_y"]) < 3.5
