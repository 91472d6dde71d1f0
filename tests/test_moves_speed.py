"""The move planner's exact speed-ups give the answers of the straightforward computations.

Per-target wheel headings in one IK call are bitwise the rows of one call per heading; the
batched swing timing equals the per-heading timing; a step's lift height, set only when the
step is verified, is the one :func:`step_lift_height` gives for its swing.
"""

from __future__ import annotations

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput
from athlete_opt.moves import feasibility as feas
from athlete_opt.moves.feasibility import STEP_HEADINGS, step_lift_height


@pytest.fixture(scope="module")
def robot() -> ao.AthleteModel:
    return ao.AthleteModel.load()


@pytest.fixture(scope="module")
def ledge_stance(robot: ao.AthleteModel) -> tuple[ao.Terrain, ao.Stance]:
    terrain = ao.Terrain.ledge(height=0.3, distance=2.6, angle=0.4, size=(20.0, 20.0))
    return terrain, robot.nominal_stance(ao.Pose2(0.1, -0.2, 0.15), terrain)


def test_per_target_headings_are_the_rows_of_one_call_per_heading(robot, ledge_stance) -> None:
    _, st = ledge_stance
    rng = np.random.default_rng(3)
    for leg in range(6):
        pts = st.feet[leg] + rng.uniform([-0.4, -0.4, 0.0], [1.0, 0.4, 0.5], size=(9, 3))
        heads = rng.uniform(-2.0, 2.0, size=3)
        q, miss, ok = robot.leg_ik_batch(
            leg, st.chassis, np.tile(pts, (3, 1)), heading=np.repeat(heads, len(pts))
        )
        for k, h in enumerate(heads):
            q1, m1, ok1 = robot.leg_ik_batch(leg, st.chassis, pts, heading=float(h))
            rows = slice(k * len(pts), (k + 1) * len(pts))
            assert np.array_equal(q[rows], q1)
            assert np.array_equal(miss[rows], m1)
            assert np.array_equal(ok[rows], ok1)


def test_per_target_headings_are_checked(robot, ledge_stance) -> None:
    _, st = ledge_stance
    pts = np.tile(st.feet[0], (4, 1))
    with pytest.raises(InvalidInput, match="headings"):
        robot.leg_ik_batch(0, st.chassis, pts, heading=np.zeros(3))
    with pytest.raises(InvalidInput, match="finite"):
        robot.leg_ik_batch(0, st.chassis, pts, heading=np.array([0.0, np.nan, 0.0, 0.0]))


def test_batched_swing_timing_equals_one_timing_per_heading(robot, ledge_stance) -> None:
    _, st = ledge_stance
    yaw = st.pose2.yaw
    heads = [yaw + a for a in STEP_HEADINGS]
    for leg in range(6):
        for lifted in (False, True):
            s = st.lifted(leg, 0.2) if lifted else st
            target = st.feet[leg] + np.array([0.8, 0.1, 0.3])
            _, swing = feas._step_lines(s, leg, target, 0.3)
            times = feas._path_times(robot, s, leg, swing, heads, 0.5)
            assert times == [feas._path_time(robot, s, leg, swing, h, 0.5) for h in heads]
            # and the bound is the slowest of them, radial included, over the lift's timing
            t_up = feas._path_time(
                robot, s, leg, feas._step_lines(s, leg, target, 0.3)[0], None, 1.0
            )
            radial = feas._path_time(robot, s, leg, swing, None, 0.5)
            feas._BOUNDS.clear()
            bound = feas.step_duration_bound(robot, s, leg, target, 0.3)
            assert bound == 3.0 * t_up + max(radial, *times) + 2.5


def test_verified_steps_lift_by_the_height_their_swing_fits(robot) -> None:
    # a ledge at 15 deg is rolled over, each leg lifted over the edge in turn and put down
    # by a step; every step of the plan lifts by step_lift_height's answer for its swing
    terrain = ao.Terrain.ledge(
        height=0.4, distance=3.4, angle=np.radians(15.0), size=(30.0, 24.0), center=(6.0, 0.0)
    )
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    x_goal = (3.4 + 3.5) / np.cos(np.radians(15.0))
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, x_goal, 16)]
    plan = ao.MovePlanner(robot, terrain).plan(stance, poses, max_moves=40, max_nodes=150)
    assert plan.status is ao.Status.OK
    before = [plan.start, *plan.stances]
    steps = 0
    for k, c in enumerate(plan.commands):
        if isinstance(c, ao.commands.Step):
            steps += 1
            assert c.lift_height == step_lift_height(robot, before[k], c.leg, c.target) > 0.0
    assert steps > 0
