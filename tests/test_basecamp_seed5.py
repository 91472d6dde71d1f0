"""Base camp seed 5: stuck where a roll just aborted, the robot backs off instead of stopping.

The fixture (``tests/data/basecamp_seed5_stuck.json`` and its terrain, captured on main
33b9b76 from the run's move-plan call 55 at (60.5, -11.5) m) is the move planner's call right
after a 0.56 m roll at -8.4 deg aborted there (leg 3's ankle roll at its torque limit), leg 3
left in the air. With that roll excluded no move makes progress: the chassis planner's next
plans start from the same stance and the route has nothing to reroute around at the robot's
own position. ``exclude_from`` holds where each excluded command was planned (the run's calls
8, 38, 53 and 55). Facts are checked on the fixture's arrays and a hull computed here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive.context import failures_near
from athlete_opt.executive.reactors.move import BACK_OFF, back_off_poses
from athlete_opt.moves import MovePlanner

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def stuck(robot):
    d = json.loads((DATA / "basecamp_seed5_stuck.json").read_text())
    st = ao.Stance(
        chassis=pin.SE3(np.array(d["chassis"])),
        feet=np.array(d["feet"]),
        contacts=np.array(d["contacts"]),
        q=np.array(d["q"]),
        com=np.array(d["com"]),
        normals=np.array(d["normals"]),
        robot=robot,
    )
    terrain = ao.Terrain.load(DATA / "basecamp_seed5_stuck_terrain.npz")
    poses = [ao.Pose2(*p) for p in d["poses"]]
    failed = cmd.from_json(json.dumps(d["exclude"]))
    starts = [tuple(p) for p in d["exclude_from"]]
    near = failures_near(failed, starts, st.pose2)
    return st, poses, terrain, near, d["margin"]


def hull_margin(stance) -> float:
    """Distance [m] of the CoM's xy inside the convex hull of the feet in contact."""
    hull = ConvexHull(stance.feet[stance.contacts, :2])
    return float(-np.max(hull.equations[:, :2] @ stance.com[:2] + hull.equations[:, 2]))


def test_only_the_roll_that_aborted_here_is_excluded_and_nothing_else_moves(robot, stuck):
    st, poses, terrain, near, margin = stuck
    assert len(near) == 1 and isinstance(near[0], cmd.Roll)
    assert near[0].distance == pytest.approx(0.56, abs=0.01)
    assert math.degrees(near[0].heading) == pytest.approx(-8.4, abs=0.1)
    assert list(st.contacts) == [True, True, True, False, True, True]  # leg 3 in the air
    out = MovePlanner(robot, terrain, margin=margin).plan(
        st, poses, max_moves=10, max_nodes=150, exclude=near
    )
    assert not out.commands


def test_the_back_off_rolls_away_onto_six_feet(robot, stuck):
    st, poses, terrain, near, margin = stuck
    back = back_off_poses(st, poses)
    here, end = np.asarray(st.pose2.xy), np.asarray(poses[-1].xy)
    # a straight line of BACK_OFF metres, directly away from the plan's end, heading kept
    assert np.linalg.norm(np.asarray(back[-1].xy) - here) == pytest.approx(BACK_OFF, abs=1e-9)
    away = (np.asarray(back[-1].xy) - here) @ (end - here) / np.linalg.norm(end - here)
    assert away == pytest.approx(-BACK_OFF, abs=1e-6)
    assert all(p.yaw == pytest.approx(st.pose2.yaw) for p in back)
    out = MovePlanner(robot, terrain, margin=margin).plan(
        st, back, max_moves=10, max_nodes=150, exclude=near
    )
    assert out.status is ao.Status.OK, out.failed_goal
    last = out.stances[-1]
    moved = np.asarray(last.pose2.xy) - here
    assert np.linalg.norm(moved) > 0.9 and moved @ (end - here) < 0.0
    assert last.contacts.all()  # leg 3 is put down on the way
    for s in out.stances:
        z = terrain.height_at(s.feet[s.contacts, :2])
        assert np.all(np.abs(s.feet[s.contacts, 2] - z) < 0.05)
        assert hull_margin(s) >= margin - 1e-6
