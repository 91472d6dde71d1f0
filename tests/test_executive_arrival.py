"""Executive: OK means at the goal with every foot settled and the stance supported.

The scene: the demo's 0.5 m ledge (edge at x = 3 m) and goal (6.1, 0); the robot stands with
its chassis at the goal and leg 3 (the rear leg, at 180 deg) left below the edge, 0.75 m
behind its place on top (the move planner's settle tolerance is 0.6 m). Every fact the tests
assert is read from the simulator's state or computed here from the hexagon's geometry.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive import Action, Decision, Executive, ScriptedOperator, TokenStatus
from athlete_opt.executive.arrival import SETTLE_TOLERANCE, check_arrival, settle_poses

GOAL = (6.1, 0.0)
EDGE, TOP = 3.0, 0.5
LOW_FOOT = np.array([2.85, 0.0, 0.0])  # leg 3 below the edge


@pytest.fixture(scope="module")
def ledge():
    return ao.Terrain.ledge(height=TOP, distance=EDGE, size=(16.0, 12.0), center=(4.0, 0.0))


@pytest.fixture(scope="module")
def stretched(robot, ledge):
    st = robot.nominal_stance(ao.Pose2(*GOAL, 0.0), ledge)
    return st.with_foot(3, LOW_FOOT, contact=True, normal=np.array([0.0, 0.0, 1.0]))


def hexagon_lag(feet: np.ndarray, pose: ao.Pose2, direction: np.ndarray) -> np.ndarray:
    """How far [m] each foot is behind its hexagon place along ``direction`` (independent)."""
    a = pose.yaw + np.arange(6) * math.pi / 3.0
    place = np.column_stack([pose.x + 2.5 * np.cos(a), pose.y + 2.5 * np.sin(a)])
    return (place - feet[:, :2]) @ direction


def test_the_arrival_check_on_a_real_stance(robot, ledge, stretched):
    settled = robot.nominal_stance(ao.Pose2(*GOAL, 0.0), ledge)
    ok = check_arrival(robot, settled, GOAL, 0.5, 0.1, direction=(1.0, 0.0), terrain=ledge)
    assert ok.ok and ok.near and ok.settled and ok.stable and not ok.unsettled_legs
    assert np.all(np.abs(ok.drops) < 0.02)  # every foot on the ground at its place
    bad = check_arrival(robot, stretched, GOAL, 0.5, 0.1, direction=(1.0, 0.0), terrain=ledge)
    lag = hexagon_lag(stretched.feet, stretched.pose2, np.array([1.0, 0.0]))
    assert lag[3] == pytest.approx(GOAL[0] - 2.5 - LOW_FOOT[0], abs=1e-6)  # 0.75 m
    assert lag[3] > SETTLE_TOLERANCE and np.all(np.delete(lag, 3) < SETTLE_TOLERANCE)
    np.testing.assert_allclose(bad.lags, lag, atol=1e-9)
    assert bad.near and bad.stable and not bad.settled and not bad.ok
    assert bad.unsettled_legs == [3]
    assert bad.drops[3] == pytest.approx(TOP - LOW_FOOT[2], abs=0.02)
    msg = bad.describe()
    assert "leg 3 0.75 m behind its place, 0.50 m below it" in msg, msg
    # a margin the stance does not have, a chassis 1 m short: not OK either, and said so
    strict = check_arrival(robot, settled, GOAL, 0.5, 5.0, direction=(1.0, 0.0))
    assert strict.settled and not strict.stable and not strict.ok
    assert "support margin" in strict.describe()
    far = check_arrival(robot, settled, (GOAL[0] + 1.0, 0.0), 0.5, 0.1, direction=(1.0, 0.0))
    assert not far.near and "1.00 m from the goal" in far.describe()
    # no direction: behind the chassis heading (the one-pose chassis path's rule)
    assert settle_poses(stretched.pose2, None) == [stretched.pose2]
    heading = check_arrival(robot, stretched, GOAL, 0.5, 0.1)
    np.testing.assert_allclose(heading.lags, lag, atol=1e-9)


def _run(robot, ledge, stance, operator, tmp_path, **kw):
    sim = ao.sim.Simulator(robot, ledge, seed=0)
    sim.reset(stance)
    ex = Executive(
        robot,
        sim,
        operator=operator,
        log_path=tmp_path / "plan.json",
        plan_trajectories=False,
        **kw,
    )
    return sim, ex.run(GOAL)


def test_a_foot_left_below_the_ledge_is_settled_before_ok(robot, ledge, stretched, tmp_path):
    sim, out = _run(robot, ledge, stretched, ScriptedOperator([]), tmp_path)
    assert out.status is ao.Status.OK, out.message
    st = sim.state()
    assert st.contacts.all()
    # all six feet on top of the ledge now, each within the settle tolerance of its place
    assert np.all(st.feet[:, 0] > EDGE + 0.5 * robot.leg.wheel_radius), st.feet
    np.testing.assert_allclose(st.feet[:, 2], TOP, atol=0.03)
    pose = ao.Pose2(float(st.q[0]), float(st.q[1]), 0.0)
    assert math.hypot(pose.x - GOAL[0], pose.y - GOAL[1]) <= 0.5
    assert np.all(hexagon_lag(st.feet, pose, np.array([1.0, 0.0])) <= SETTLE_TOLERANCE)
    # it was a step of leg 3, planned because the feet were not settled
    assert any(isinstance(c, cmd.JointMove | cmd.Step) for c in out.commands)
    assert any(r.cause == "unsettled" and "leg 3" in r.detail for r in out.replans)
    settle = out.db.tokens(timeline="frame", predicate="settle")
    assert len(settle) == 1 and settle[0].status is TokenStatus.ACHIEVED
    assert "six feet settled" in out.message


def test_feet_the_executive_cannot_settle_are_not_reported_ok(robot, ledge, stretched, tmp_path):
    # the operator rejects every suggestion: the foot stays below, and the run says so
    no = [Decision(Action.REJECT, reason="not now") for _ in range(10)]
    sim, out = _run(robot, ledge, stretched, ScriptedOperator(no), tmp_path, max_retries=1)
    assert out.status is ao.Status.PARTIAL, out.message
    assert not out.success
    assert sim.state().feet[3, 2] < 0.05  # still below the edge
    # it names the leg and how far off it is: 0.75 m behind its place, 0.5 m below it
    m = re.search(r"leg 3 (\d+\.\d+) m behind its place, (\d+\.\d+) m below it", out.message)
    assert m, out.message
    assert float(m.group(1)) == pytest.approx(GOAL[0] - 2.5 - LOW_FOOT[0], abs=0.03)
    assert float(m.group(2)) == pytest.approx(TOP - LOW_FOOT[2], abs=0.03)
    assert "operator rejected" in out.message  # and why it could not settle it
    goto = out.db.tokens(timeline="route", predicate="goto")[0]
    assert goto.status is TokenStatus.FAILED
    assert not out.commands  # nothing ran
