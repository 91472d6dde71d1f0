"""Base camp stuck calls replayed: the executive's recoveries, on captured stances.

Seed 3, a failed command excluded where it failed, not for the rest of the run.

The fixture (``tests/data/basecamp_seed3_stuck.json`` and its terrain, captured on main
33b9b76 by ``tests/data/make_basecamp_fixtures.py 3 43``) is the move planner's call at
x = 112.4 m, 7.6 m before the camp: six feet down on known ground, the chassis plan straight
ahead. The executive had excluded a 4.09 m roll at 0 deg that aborted at x = 92.8 m (a torque
limit) and a 0.25 m roll from there; the move planner compares rolls by length and heading,
so the straight roll was forbidden here too and the call ended ``no_path``: the start of the
chain that stopped seed 3 6.7 m short. (Main recorded no starts: ``exclude_from`` holds the
chassis poses of the run's calls 35 and 36, which planned the two rolls.) Facts are checked
from the fixture's arrays and a convex hull computed here, not through the planner's models.

Seed 5, stuck where a roll just aborted: the robot backs off instead of stopping.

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
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.executive.context import EXCLUDE_RADIUS, failures_near
from athlete_opt.executive.reactors.move import BACK_OFF, back_off_poses
from athlete_opt.moves import MovePlanner

DATA = Path(__file__).resolve().parent / "data"
sys.path.insert(0, str(DATA))

from make_recentre_fixtures import stance_of  # noqa: E402


def load(robot, seed: int):
    """(stance, poses, terrain, excluded commands, their starts, margin) of seed's fixture."""
    d = json.loads((DATA / f"basecamp_seed{seed}_stuck.json").read_text())
    st = stance_of(d, robot)
    terrain = ao.Terrain.load(DATA / f"basecamp_seed{seed}_stuck_terrain.npz")
    poses = [ao.Pose2(*p) for p in d["poses"]]
    exclude = cmd.from_json(json.dumps(d["exclude"]))
    starts = [tuple(p) for p in d["exclude_from"]]
    return st, poses, terrain, exclude, starts, d["margin"]


def hull_margin(stance) -> float:
    """Distance [m] of the CoM's xy inside the convex hull of the feet in contact."""
    hull = ConvexHull(stance.feet[stance.contacts, :2])
    return float(-np.max(hull.equations[:, :2] @ stance.com[:2] + hull.equations[:, 2]))


def check_stances(out, terrain, margin: float) -> None:
    """Every planned stance: feet in contact on the terrain, CoM ``margin`` inside the hull."""
    for s in out.stances:
        z = terrain.height_at(s.feet[s.contacts, :2])
        assert np.all(np.abs(s.feet[s.contacts, 2] - z) < 0.05)
        assert hull_margin(s) >= margin - 1e-6


@pytest.fixture(scope="module")
def stuck(robot):
    return load(robot, 3)


@pytest.fixture(scope="module")
def stuck5(robot):
    st, poses, terrain, failed, starts, margin = load(robot, 5)
    return st, poses, terrain, failures_near(failed, starts, st.pose2), margin


def plan(robot, stuck, exclude):
    st, poses, terrain, _, _, margin = stuck
    mp = MovePlanner(robot, terrain, margin=margin)
    return mp.plan(st, poses, max_moves=10, max_nodes=150, exclude=exclude)


def test_seed3_the_failures_were_far_behind_and_the_ground_ahead_is_known(stuck):
    st, poses, terrain, exclude, starts, _ = stuck
    assert all(isinstance(c, cmd.Roll) for c in exclude)
    here = st.pose2
    # both failed rolls started about 20 m behind the robot
    for x, y, _ in starts:
        assert math.hypot(x - here.x, y - here.y) > 19.0
    # the straight roll the plan asks for: the chassis plan's end 4.09 m ahead at ~0 deg
    d = np.asarray(poses[-1].xy) - np.asarray(here.xy)
    assert np.linalg.norm(d) == pytest.approx(4.09, abs=0.05)
    heading = math.atan2(d[1], d[0])
    assert abs(heading - exclude[0].heading) < 0.05  # what the run-wide exclusion matched
    # every foot's ground 4.5 m ahead is known and within 0.25 m of its own height: nothing
    # there a wheel could not roll over (checked on the grid, not through the planner)
    for foot in st.feet:
        xs = foot[0] + np.linspace(0.0, 4.5, 46) * math.cos(heading)
        ys = foot[1] + np.linspace(0.0, 4.5, 46) * math.sin(heading)
        z = terrain.height_at(np.column_stack([xs, ys]), outside="nan")
        assert np.all(np.isfinite(z))
        assert np.max(np.abs(np.diff(z))) < 0.05


def test_seed3_the_run_wide_exclusion_stopped_the_planner(robot, stuck):
    out = plan(robot, stuck, stuck[3])
    assert not out.commands
    assert out.status is ao.Status.NO_PATH


def test_seed3_failures_elsewhere_are_not_excluded_and_the_robot_rolls_on(robot, stuck):
    st, poses, terrain, exclude, starts, margin = stuck
    near = failures_near(exclude, starts, st.pose2)
    assert near == []
    # the same failures recorded from where the robot stands are excluded (and one recorded
    # without a start, anywhere)
    here = (st.pose2.x + 0.5 * EXCLUDE_RADIUS, st.pose2.y, st.pose2.yaw)
    assert failures_near(exclude, [here, None], st.pose2) == exclude
    turned = (here[0], here[1], here[2] + 1.0)
    assert failures_near(exclude, [turned, turned], st.pose2) == []
    out = plan(robot, stuck, near)
    assert out.status is ao.Status.OK, out.failed_goal
    assert isinstance(out.commands[0], cmd.Roll)
    assert out.commands[0].distance > 4.0
    # the end stance: the chassis moved ~4.09 m forward, every foot on the terrain, the CoM
    # at least the required margin inside the feet's hull
    end = out.stances[-1]
    moved = np.asarray(end.pose2.xy) - np.asarray(st.pose2.xy)
    assert np.linalg.norm(moved) == pytest.approx(4.09, abs=0.1)
    check_stances(out, terrain, margin)


def test_seed5_only_the_roll_that_aborted_here_is_excluded_and_nothing_else_moves(robot, stuck5):
    st, poses, terrain, near, margin = stuck5
    assert len(near) == 1 and isinstance(near[0], cmd.Roll)
    assert near[0].distance == pytest.approx(0.56, abs=0.01)
    assert math.degrees(near[0].heading) == pytest.approx(-8.4, abs=0.1)
    assert list(st.contacts) == [True, True, True, False, True, True]  # leg 3 in the air
    out = MovePlanner(robot, terrain, margin=margin).plan(
        st, poses, max_moves=10, max_nodes=150, exclude=near
    )
    assert not out.commands


def test_seed5_the_back_off_rolls_away_onto_six_feet(robot, stuck5):
    st, poses, terrain, near, margin = stuck5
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
    check_stances(out, terrain, margin)
