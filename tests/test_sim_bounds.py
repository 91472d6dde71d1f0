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


def _hermite(t, q, v, x):
    """Cubic Hermite curve through (t, q) with slopes v, at times x (written out here)."""
    k = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
    h = (t[k + 1] - t[k])[:, None]
    s = (x - t[k])[:, None] / h
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * q[k]
        + (s3 - 2 * s2 + s) * h * v[k]
        + (3 * s2 - 2 * s3) * q[k + 1]
        + (s3 - s2) * h * v[k + 1]
    )


def test_hermite_extrema_bound_the_dense_curve():
    # the closed-form extrema are attained (within the sampling) and never exceeded
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(2, 6))
        t = np.cumsum(rng.uniform(0.1, 3.0, n))
        q = rng.normal(size=(n, 6))
        v = rng.normal(size=(n, 6)) * rng.choice([0.0, 1.0, 5.0])
        lo, _, hi, _ = ao.sim.bounds.hermite_extrema(t, q, v)
        for k in range(n - 1):
            p = _hermite(t, q, v, np.linspace(t[k], t[k + 1], 4001))
            assert np.all(p.max(axis=0) <= hi[k] + 1e-12)
            assert np.all(p.min(axis=0) >= lo[k] - 1e-12)
            step = (t[k + 1] - t[k]) / 4000 * (np.abs(v).max() + np.abs(q).max() * 10 + 1)
            assert np.all(hi[k] - p.max(axis=0) <= step)
            assert np.all(p.min(axis=0) - lo[k] <= step)


def _overshooting_move(robot, stance, leg=1, vel=0.2):
    """Lift ``leg``, take hip_yaw to 0.01 rad below its limit with a slope there, come back."""
    cur = stance.q[robot.v_indices(leg) + 1]
    up = stance.feet[leg] + np.array([0.0, 0.0, 0.25])
    q_up, _, ok = robot.leg_ik_batch(leg, stance.chassis, up[None])
    assert ok[0]
    lo, hi = robot.leg_limits(leg)
    a = q_up[0].copy()
    a[0] = hi[0] - 0.01
    t = np.array([0.0, 3.0, 9.0, 13.0, 16.0])
    q = np.array([cur, q_up[0], a, q_up[0], cur])
    v = np.zeros_like(q)
    v[2, 0] = vel
    return JointMove((leg,), t, q, v), hi[0]


def test_hermite_overshoot_between_samples_is_refused(ready, robot, nominal):
    cmd, hi = _overshooting_move(robot, nominal)
    assert np.all(cmd.q[:, 0] <= hi)  # every sample is within the limit
    x = np.linspace(0.0, 16.0, 16001)
    assert _hermite(cmd.t, cmd.q, cmd.v, x)[:, 0].max() > hi + 0.02  # the curve is not
    q_before = ready.q
    with pytest.raises(InvalidInput, match=r"leg1_hip_yaw to 1\.07\d+ rad.*\[-1\.050, 1\.050\]"):
        ready.execute(cmd)
    assert _unmoved(ready, q_before)
    slow, _ = _overshooting_move(robot, nominal, vel=0.0)  # no slope at the limit: accepted
    ao.sim.bounds.check_command(robot, slow, 600.0)


def test_servo_references_never_leave_the_urdf_limits(robot, flat, nominal):
    # defence in depth: a controller asked past the limit (the check bypassed) is clipped
    from athlete_opt.sim.controllers.joint_move import JointMoveController

    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    sim.reset(nominal)
    cmd, hi = _overshooting_move(robot, nominal)
    lim = sim.limits
    ctrl = JointMoveController(cmd, lim.settle, sim._unload, lim.touch_force)
    res = sim._run(ctrl, cmd)
    col = 7 + int(sim.servos.leg_slices[1][0])
    q = np.asarray(res.telemetry.q)[:, col]
    assert q.max() > hi - 0.02  # it went to the limit
    assert q.max() <= hi + 2e-3  # and not past it (1.076 rad unclipped)


@pytest.mark.parametrize("flag", [True, np.bool_(True)], ids=["bool", "numpy_bool"])
def test_a_bool_is_not_a_duration(ready, flag):
    q_before = ready.q
    with pytest.raises(InvalidInput, match="hold duration"):
        ready.hold(flag)
    assert _unmoved(ready, q_before)


@pytest.mark.parametrize(
    "make",
    [
        lambda: ao.sim.ContactParams(stiffness=True),
        lambda: ao.sim.ServoGains(kp_leg=True),
        lambda: ao.sim.Cameras(max_range=True),
    ],
    ids=["contact_stiffness", "servo_gain", "camera_range"],
)
def test_a_bool_is_not_a_parameter(make):
    with pytest.raises(InvalidInput):
        make()
