"""What the simulated robot refuses: joint limits, absurd values, time caps, leaving the map.

Each refusal must come before anything moves (the robot's configuration is unchanged) and
quickly (no simulation of absurd durations); the bounds come from the URDF and the terrain map,
not from the simulator.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.commands import JointMove, Roll, Rotate, ShiftChassis, Step
from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.sim import Limits, Simulator
from athlete_opt.status import Status

JOINTS = ("hip_yaw", "hip_pitch", "knee_pitch", "knee_roll", "ankle_pitch", "ankle_roll")


@pytest.fixture(scope="module")
def ready(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    sim.reset(nominal)
    return sim


def _move_joint(robot, nominal, leg, joint, value):
    q0 = nominal.q[robot.v_indices(leg) + 1]
    q1 = q0.copy()
    q1[JOINTS.index(joint)] = value
    return JointMove((leg,), [0.0, 2.0], np.stack([q0, q1]))


def _unmoved(sim, q_before):
    return np.array_equal(sim.q, q_before)


@pytest.mark.parametrize(
    ("leg", "joint", "value"),
    [(0, "hip_yaw", 1.40), (2, "ankle_pitch", 2.6), (5, "knee_pitch", 3.2)],
)
def test_joint_targets_past_the_urdf_limits_are_refused(ready, robot, nominal, leg, joint, value):
    lo, hi = robot.leg_limits(leg)
    j = JOINTS.index(joint)
    assert not lo[j] <= value <= hi[j]  # the URDF says so
    q_before = ready.q
    with pytest.raises(InvalidInput, match=rf"leg{leg}_{joint}.*\[{lo[j]:.3f}, {hi[j]:.3f}\]"):
        ready.execute(_move_joint(robot, nominal, leg, joint, value))
    assert _unmoved(ready, q_before)


def test_a_target_at_the_limit_is_accepted(robot, nominal):
    # exactly at the URDF limit is allowed (the check is not stricter than the URDF)
    lo, hi = robot.leg_limits(0)
    cmd = _move_joint(robot, nominal, 0, "hip_yaw", float(hi[0]))
    ao.sim.bounds.check_command(robot, cmd, 600.0)


@pytest.mark.parametrize(
    "make",
    [
        lambda q0: Rotate(1e6),
        lambda q0: Rotate(200.0),  # 200 rad of turning at 0.25 m/s of wheel speed: > 600 s
        lambda q0: JointMove((0,), [0.0, 1e308], np.stack([q0, q0])),
        lambda q0: JointMove((0,), [0.0, 601.0], np.stack([q0, q0])),
        lambda q0: Roll(1e308, 0.0),
        lambda q0: Step(0, [1e300, 0.0, 0.0]),
        lambda q0: Step(0, [2.5, 0.0, 0.0], lift_height=1e300),
        lambda q0: ShiftChassis(1e300, 0.0, 0.0),
    ],
    ids=[
        "rotate_1e6",
        "rotate_200",
        "jointmove_1e308",
        "jointmove_601",
        "roll_1e308",
        "step_1e300",
        "lift_1e300",
        "shift_1e300",
    ],
)
def test_extreme_commands_are_typed_errors_at_once(ready, robot, nominal, make):
    q0 = nominal.q[robot.v_indices(0) + 1]
    q_before = ready.q
    t0 = time.perf_counter()
    with pytest.raises(InvalidInput):
        ready.execute(make(q0))
    assert time.perf_counter() - t0 < 2.0  # refused, not simulated
    assert _unmoved(ready, q_before)


@pytest.mark.parametrize("duration", [1e308, 601.0])
def test_hold_beyond_the_cap_is_refused(ready, duration):
    with pytest.raises(InvalidInput, match="max_duration"):
        ready.hold(duration)


def test_the_cap_is_a_limit_the_user_sets(robot, flat, nominal):
    sim = Simulator(robot, flat, seed=0, dt=2e-3, limits=Limits(max_duration=1.0))
    sim.reset(nominal)
    with pytest.raises(InvalidInput, match="1 s"):
        sim.hold(1.5)
    # a 10 cm shift plans more than 1 s (minimum jerk plus the settle period): refused too
    with pytest.raises(InvalidInput, match="max_duration"):
        sim.execute(ShiftChassis(0.1, 0.0, 0.0))
    assert sim.hold(0.2).success
    with pytest.raises(InvalidInput, match="max_duration"):
        Limits(max_duration=math.inf)


def test_a_roll_off_the_map_is_a_status_not_ok(ready, flat):
    xmax = flat.bounds[1]
    q_before = ready.q
    res = ready.execute(Roll(50.0, 0.0))  # 50 m on a 20 m map
    assert res.status is Status.OFF_MAP and not res.success
    assert "off the terrain map" in res.message and f"{xmax:.2f}" in res.message
    assert res.duration == 0.0 and _unmoved(ready, q_before)
    res = ready.execute(Step(1, [30.0, 0.0, 0.0]))
    assert res.status is Status.OFF_MAP and _unmoved(ready, q_before)


def test_a_wheel_leaving_the_map_aborts_the_command(robot):
    # the hexagon's feet are 2.5 m from the centre, at 0, 60, ... deg: a map 2 x 2.35 m wide
    # in y covers them (|y| <= 2.17 m) and after a 60 deg turn, but half-way through the turn
    # two feet pass |y| = 2.5 m, beyond it
    narrow = ao.Terrain.flat(size=(8.0, 4.7), resolution=0.05)
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), narrow)
    assert np.abs(stance.feet[:, 1]).max() < narrow.bounds[3]
    sim = Simulator(robot, narrow, seed=0, dt=2e-3)
    sim.reset(stance)
    res = sim.execute(Rotate(math.radians(60.0)))
    assert res.status is Status.OFF_MAP
    assert "left the terrain map" in res.message
    # it stopped as the first wheel crossed the edge, not at the end of the turn
    assert abs(res.state.base_rpy[2]) < math.radians(45.0)


def test_reset_needs_a_map_under_the_stance(robot, nominal):
    small = ao.Terrain.flat(size=(3.0, 3.0), resolution=0.05)  # the feet are 2.5 m out
    with pytest.raises(OffMap, match="off the terrain map"):
        Simulator(robot, small, seed=0).reset(nominal)


@pytest.mark.parametrize("seed", [-1, 1.5, True, "0"])
def test_a_bad_seed_is_a_typed_error(robot, flat, seed):
    with pytest.raises(InvalidInput, match="seed"):
        Simulator(robot, flat, seed=seed)
