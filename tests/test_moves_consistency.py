"""Move planner: deterministic plans, and stances that are what the commands produce.

Every plan's commands are replayed geometrically here (a roll carries the feet rigidly with the
chassis along a straight line from the stance's own pose, a step moves one foot, a shift
moves the chassis only) and compared with the planned stances.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.moves import MovePlanner


def line(x0, x1, y=0.0, step=0.5):
    n = max(1, int(round((x1 - x0) / step)))
    return [ao.Pose2(x0 + k * (x1 - x0) / n, y, 0.0) for k in range(n + 1)]


def rounded(x):
    """``x`` (a command's dict) with every number rounded to 1e-6."""
    if isinstance(x, dict):
        return {k: rounded(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [rounded(v) for v in x]
    if isinstance(x, float):
        return round(x, 6) + 0.0
    return x


def replay(robot, terrain, prev, command):
    """(pose, feet xy, contacts) the command produces from ``prev``, computed here."""
    pose = prev.pose2
    feet = prev.feet[:, :2].copy()
    contacts = prev.contacts.copy()
    if isinstance(command, (cmd.Roll, cmd.Rotate)):
        rel = pose.inverse_transform(feet)
        if isinstance(command, cmd.Roll):
            h, d = command.heading, command.distance
            new = ao.Pose2(pose.x + d * math.cos(h), pose.y + d * math.sin(h), pose.yaw)
            for e in command.schedule:
                contacts[e.leg] = e.action == "put_down"
        else:
            new = pose
        new = ao.Pose2(new.x, new.y, float(ao.geometry.wrap_angle(pose.yaw + command.dyaw)))
        return new, new.transform(rel), contacts
    if isinstance(command, cmd.Step):
        feet[command.leg] = command.target[:2]
        contacts[command.leg] = True
        return pose, feet, contacts
    if isinstance(command, cmd.ShiftChassis):
        return ao.Pose2(pose.x + command.dx, pose.y + command.dy, pose.yaw), feet, contacts
    raise AssertionError(f"unexpected command {command}")  # pragma: no cover


def assert_replays(robot, terrain, plan):
    prev = plan.start
    for k, (c, st) in enumerate(zip(plan.commands, plan.stances, strict=True)):
        pose, feet, contacts = replay(robot, terrain, prev, c)
        assert st.pose2.distance(pose) < 1e-6, (k, c.describe(), st.pose2, pose)
        assert abs(ao.geometry.wrap_angle(st.pose2.yaw - pose.yaw)) < 1e-6, k
        np.testing.assert_allclose(st.feet[:, :2], feet, atol=1e-6, err_msg=str(k))
        assert st.contacts.tolist() == contacts.tolist(), (k, c.describe())
        z = terrain.height_at(st.feet[st.contacts, :2])
        np.testing.assert_allclose(st.feet[st.contacts, 2], z, atol=0.01)
        prev = st


def test_roll_from_an_off_path_pose_starts_from_that_pose(robot, flat):
    # the chassis 0.3 m beside the plan and turned 0.1 rad: the roll starts there and rejoins
    st = robot.nominal_stance(ao.Pose2(0.0, 0.3, 0.1), flat)
    plan = MovePlanner(robot, flat).plan(st, line(0.0, 3.0))
    assert plan.status is ao.Status.OK, plan.failed_goal
    assert_replays(robot, flat, plan)
    first = plan.commands[0]
    assert isinstance(first, cmd.Roll)
    # heading towards the plan's end pose from the start pose, not the plan's own heading
    assert first.heading == pytest.approx(math.atan2(-0.3, 3.0), abs=1e-6)
    assert first.dyaw == pytest.approx(-0.1, abs=1e-6)
    end = plan.final_stance.pose2
    assert end.distance(ao.Pose2(3.0, 0.0, 0.0)) < 0.06 and abs(end.yaw) < 1e-6


def test_ledge_plan_replays_geometrically(robot):
    t = ao.Terrain.ledge(height=0.3, distance=3.0, size=(20.0, 14.0), center=(4.0, 0.0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    plan = MovePlanner(robot, t).plan(st, line(0.0, 6.5), max_moves=40, max_nodes=150)
    assert plan.status is ao.Status.OK, plan.failed_goal
    kinds = {c.kind for c in plan.commands}
    assert {"roll", "step"} <= kinds
    assert_replays(robot, t, plan)


def test_same_plan_under_cpu_load(robot):
    t = ao.Terrain.ledge(height=0.3, distance=3.0, size=(16.0, 12.0), center=(3.0, 0.0))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), t)
    poses = line(0.0, 6.5)
    quiet = MovePlanner(robot, t).plan(st, poses, max_moves=5, max_nodes=8)
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        busy = MovePlanner(robot, t).plan(st, poses, max_moves=5, max_nodes=8)
    finally:
        hog.kill()
        hog.wait()
    assert quiet.commands, quiet.failed_goal
    # the same commands, to a micrometre (the QP backends' last bits vary from run to run)
    assert [rounded(c.to_dict()) for c in busy.commands] == [
        rounded(c.to_dict()) for c in quiet.commands
    ]
    assert busy.status is quiet.status and busy.nodes_expanded == quiet.nodes_expanded
    # a wall-clock limit is still there when asked for: a tiny one stops the search
    rushed = MovePlanner(robot, t).plan(st, poses, max_moves=5, max_nodes=8, timeout=1e-6)
    assert rushed.status is ao.Status.TIMEOUT
