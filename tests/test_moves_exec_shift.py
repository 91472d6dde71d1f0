"""Chassis shifts the robot flies: the planner's shift check against the robot's controller.

Two shifts an open-loop atlas plan made (captured by ``tests/data/make_exec_fixtures.py`` on
main af2ede0, the planner before these checks), each with the stance the planner planned it
from and the stance the simulator had measured when it came to it:

* the 0.5 m ledge square, command 9 (0.78 m): a planted front wheel's wrist passes near its
  singularity, so the shift controller slows the whole shift to that joint's speed limit (467
  s on the robot; a wheel crept 0.068 m). The planner now times the path with the
  controller's law (``moves.shift_path.shift_duration``) and refuses a shift longer than
  ``MAX_SHIFT_DURATION``.
* the 0.1 m ledge at 30 deg, command 14 (1.09 m): it ends with leg 5's hip yaw 0.020 rad
  inside its limit; from the chassis the robot had reached (2 cm off the plan after 14
  open-loop commands) the controller refuses it (the hip yaw past its limit at 100 % of the
  path). The planner now keeps ``SHIFT_JOINT_MARGIN`` on the hip yaws at a shift's end.

What is asserted about the robot comes from the simulator's own shift controller (its
duration and its refusal), not from the planner's functions.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import ShiftChassis
from athlete_opt.moves.shift_path import (
    MAX_SHIFT_DURATION,
    SHIFT_JOINT_MARGIN,
    check_shift_path,
    shift_duration,
)
from athlete_opt.sim.controllers import ShiftController

DATA = Path(__file__).resolve().parent / "data"
sys.path.insert(0, str(DATA))

from make_recentre_fixtures import stance_of  # noqa: E402  (the fixtures' stance reader)


def load(name: str, robot):
    """(terrain, delta, planned stance, measured stance) of a fixture."""
    d = json.loads((DATA / name).read_text())
    h, dist, a = d["case"]
    terrain = ao.Terrain.ledge(
        height=h, distance=dist, angle=np.radians(a), size=(30.0, 24.0), center=(6.0, 0.0)
    )
    return (
        terrain,
        np.array(d["delta"]),
        stance_of(d["planned"], robot),
        stance_of(d["measured"], robot),
    )


def controller_start(robot, terrain, stance, delta):
    """The robot's shift controller planned from ``stance`` (reset there): (ctrl, refusal)."""
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(stance)
    lim = sim.limits
    ctrl = ShiftController(np.asarray(delta), 0.0, lim.settle, lim.touch_force)
    return ctrl, ctrl.start(sim)  # the simulator is the onboard computer


def test_shift_duration_is_the_controllers(robot):
    """The planner's timing of a shift is the one the robot's controller gives it."""
    terrain, delta, planned, _ = load("exec_shift_ledge0.5_square.json", robot)
    path = check_shift_path(robot, planned, delta, joint_margin=0.0)
    ctrl, why = controller_start(robot, terrain, planned, delta)
    assert why is None, why
    assert path.duration == pytest.approx(ctrl.T, rel=0.05), (path.duration, ctrl.T)
    assert shift_duration(robot, path.q) == path.duration


def test_planner_refuses_the_singular_wrist_shift(robot):
    """The 0.78 m shift takes minutes on the robot: the planner refuses it, saying why.

    (Its end also comes within the hip-yaw margin: ``joint_margin=0`` checks the timing alone.)
    """
    terrain, delta, planned, measured = load("exec_shift_ledge0.5_square.json", robot)
    path = check_shift_path(robot, planned, delta, joint_margin=0.0)
    assert not path.ok
    assert path.duration > MAX_SHIFT_DURATION
    assert "takes" in path.message and "singularity" in path.message
    # the robot's controller, from where it really stood, takes longer still
    ctrl, why = controller_start(robot, terrain, measured, delta)
    assert why is None, why
    assert ctrl.T > MAX_SHIFT_DURATION, ctrl.T
    # a shorter shift the same way is fast and accepted
    short = check_shift_path(robot, planned, 0.3 * delta, joint_margin=0.0)
    assert short.ok and short.duration < MAX_SHIFT_DURATION, short.message


def test_planner_keeps_a_hip_yaw_margin_the_robot_needs(robot):
    """The shift planned to 0.020 rad of a hip-yaw limit is refused by the robot off-plan."""
    terrain, delta, planned, measured = load("exec_shift_ledge0.1_30deg.json", robot)
    assert check_shift_path(robot, planned, delta, joint_margin=0.0).ok  # the old check
    path = check_shift_path(robot, planned, delta)
    assert not path.ok and "hip yaw" in path.message, path.message
    # the robot, from the chassis it reached, refuses the same shift
    off = np.linalg.norm(measured.chassis.translation[:2] - planned.chassis.translation[:2])
    assert 0.005 < off < 0.05, off
    _, why = controller_start(robot, terrain, measured, delta)
    assert why is not None and "leg 5" in why, why
    # the shift cut back so the hip yaw keeps the margin: the robot flies it from there
    for f in (0.9, 0.8, 0.7, 0.6, 0.5):
        if check_shift_path(robot, planned, f * delta).ok:
            break
    else:
        pytest.fail("no shorter shift keeps the margin")
    _, why = controller_start(robot, terrain, measured, f * delta)
    assert why is None, why
    assert SHIFT_JOINT_MARGIN > 0.026  # what the executed chassis took the hip yaw past


def test_the_shift_command_is_flown_by_the_robot_when_refused_by_its_path(robot):
    """A ShiftChassis the controller refuses returns at once without moving (UNREACHABLE)."""
    terrain, delta, _, measured = load("exec_shift_ledge0.1_30deg.json", robot)
    sim = ao.sim.Simulator(robot, terrain, seed=0)
    sim.reset(measured)
    res = sim.execute(ShiftChassis(*delta))
    assert res.status is ao.Status.UNREACHABLE, res.message
    assert res.duration == 0.0
