"""Where the moves failed: the chassis planner keeps away, the move planner sees the ground."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.executive import Executive
from athlete_opt.executive.reactors import chassis as chassis_reactor
from athlete_opt.executive.reactors import move as move_reactor
from athlete_opt.executive.reactors.handoff import Outcome


def test_a_failed_frame_goal_masks_the_chassis_terrain_only(robot, monkeypatch):
    field = ao.Terrain.flat(size=(30.0, 20.0), center=(5.0, 0.0), resolution=0.05)
    sim = ao.sim.Simulator(robot, field, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), field))
    ex = Executive(robot, sim, plan_trajectories=False)
    spot = np.array([3.0, 0.0])  # where the first frame goal "failed": 3 m ahead
    seen = {"chassis": [], "move": []}
    real_move, real_chassis = move_reactor.achieve, chassis_reactor.plan_chassis

    def move(ctx, goal):
        seen["move"].append(goal.terrain)
        if len(seen["move"]) == 1:
            return Outcome.failed("injected: no move here", where=spot)
        return real_move(ctx, goal)

    def plan_chassis(ctx, local, *a, **kw):
        seen["chassis"].append(local)
        return real_chassis(ctx, local, *a, **kw)

    monkeypatch.setattr(chassis_reactor.move, "achieve", move)
    monkeypatch.setattr(chassis_reactor, "plan_chassis", plan_chassis)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    assert len(seen["move"]) >= 2 and len(seen["chassis"]) >= 2
    # after the failure the chassis planner's terrain is unknown within 1 m of the spot ...
    after = seen["chassis"][1]
    assert np.isnan(after.height_at(spot[None], outside="nan")[0])
    # ... and the move planner's is the flat ground the cameras saw (z = 0 there)
    for t in seen["move"][1:]:
        z = t.height_at(np.array([spot, spot + [0.5, 0.3], spot - [0.6, 0.2]]), outside="nan")
        assert np.all(np.isfinite(z))
        assert z == pytest.approx(0.0, abs=0.02)


def test_stuck_where_it_stands_the_robot_backs_off_once_per_place(robot, monkeypatch):
    field = ao.Terrain.flat(size=(30.0, 20.0), center=(5.0, 0.0), resolution=0.05)
    sim = ao.sim.Simulator(robot, field, seed=0)
    sim.reset(robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), field))
    ex = Executive(robot, sim, plan_trajectories=False)
    real = move_reactor.plan_moves
    calls = []

    def plan_moves(ctx, goal, stance, poses):
        mplan = real(ctx, goal, stance, poses)
        calls.append((stance.pose2, list(poses)))
        if len(calls) <= 2 and poses[-1].x > stance.pose2.x:  # forward: "no move" twice
            return dataclasses.replace(
                mplan,
                commands=[],
                stances=[],
                rationale=[],
                progress=[],
                margins=[],
                status=ao.Status.NO_PATH,
                failed_goal="injected: no move makes progress",
            )
        return mplan

    monkeypatch.setattr(move_reactor, "plan_moves", plan_moves)
    out = ex.run((4.0, 0.0))
    assert out.status is ao.Status.OK, out.message
    # the second plan was the back-off: 1 m straight back from the start, heading kept
    start, back = calls[1]
    assert start.x == pytest.approx(0.0, abs=0.05)
    assert back[-1].x == pytest.approx(start.x - move_reactor.BACK_OFF, abs=0.05)
    assert back[-1].y == pytest.approx(start.y, abs=0.05)
    backs = [r for r in out.replans if "back off" in r.detail]
    assert len(backs) == 1  # once per place: the second "no move" from there did not
    # the robot did roll back first (the first executed command goes in -x)
    first = out.results[0].state.q[:2]
    assert first[0] < -0.8
