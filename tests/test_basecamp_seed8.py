"""Base camp seed 8: the wheels steer the short way round.

The fixture (``tests/data/basecamp_seed8_roll_torque.json`` and its terrain, captured on main
af2ede0 by ``tests/data/make_basecamp_command_fixtures.py 8 roll_torque``) is the robot at
(18.74, 3.95) m in its nominal stance on near-flat ground (the ~1 deg regional slope), just
before ``ROLL 1.12 m heading 107.7 deg``, the first roll after the cameras turned the route
north. On main that roll aborted before the chassis moved (leg 5's hip pitch saturated at
1700 N m): the start of the chain (a 13-command plan of shifts and steps to get round the
aborted rolls, more aborts, a stance whose legs 2, 4 and 5 all stand near a hip-yaw limit)
that left seed 8 stuck 102 m short at (18.20, 6.25), every roll blocked at s = 0 by leg 2's
hip yaw.

The cause is the roll controller's steering, the robot's own software: it first steers each
wheel in place, blending the joint angles from the servo references to the leg IK's for the
new heading. Of the IK's two wrist solutions (the wheel rolling forwards or backwards along
the heading) it kept the one nearer the references by the *wrapped* angle. Legs 2 and 5 stood
with their wheels reversed (knee roll 2.09 rad): the solution at knee roll -2.93 rad is 1.27
rad away wrapped, but the knee roll's limits are +-pi and a servo cannot wrap: it turns 5.02
rad the long way round (the other solution, 0.21 rad, is 1.87 rad away). The blend took 19.6
s and swept those two wheels' contacts 11-12 cm over the ground while the loaded shoulder and
knee references stayed put: the friction fought the legs until a hip saturated. The choice
now compares the joints' travel as the servos turn them (unwrapped only where the limits
allow, as the references are then set): 1.87 rad, a 7.3 s steer, the contacts within 5 cm,
and the roll runs (``test_seed8_the_roll_now_runs``, slow).

The facts are checked with the robot model's forward kinematics (Pinocchio) and the test's own
arithmetic, not through the controller's IK choice.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.sim.controllers.common import flip_wrist, leg_ik
from athlete_opt.sim.controllers.roll import RollController

DATA = Path(__file__).resolve().parent / "data"


def load_case(robot, name: str):
    """(record, simulator reset to the recorded configuration, the recorded command)."""
    d = json.loads((DATA / f"{name}.json").read_text())
    terrain = ao.Terrain.load(DATA / f"{name}_terrain.npz")
    sim = ao.sim.Simulator(robot, terrain, seed=d["seed"])
    q = np.array(d["q"])
    sim.reset(robot.stance_from_q(q, np.array(d["contacts"])))
    (c,) = cmd.from_json(json.dumps([d["command"]]))
    return d, sim, c


def wheel_axle(robot, q: np.ndarray, leg: int) -> np.ndarray:
    """World direction ``(3,)`` of ``leg``'s wheel axle (its joint's y axis) at ``q``."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    jid = robot.model.getJointId(f"leg{leg}_wheel")
    return data.oMi[jid].rotation[:, 1].copy()


def servo_travel(q_to: np.ndarray, q_from: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Largest wrist travel [rad] from ``q_from`` to the angles of ``q_to`` (6,), each joint
    taken to its 2 pi equivalent nearest ``q_from`` among those within ``[lo, hi]``."""
    out = 0.0
    for j in (3, 4, 5):
        options = [q_to[j] + k * math.tau for k in (-1, 0, 1)]
        inside = [a for a in options if lo[j] - 1e-9 <= a <= hi[j] + 1e-9]
        out = max(out, min(abs(a - q_from[j]) for a in inside))
    return out


@pytest.fixture(scope="module")
def case(robot):
    return load_case(robot, "basecamp_seed8_roll_torque")


@pytest.fixture(scope="module")
def started(case):
    d, sim, c = case
    lim = sim.limits
    ctrl = RollController(c.distance, c.heading, c.dyaw, lim.settle, lim.touch_force)
    assert ctrl.start(sim) is None
    return ctrl


def test_seed8_the_stance_is_nominal_on_flat_ground_and_two_wheels_stand_reversed(robot, case):
    d, sim, c = case
    assert isinstance(c, cmd.Roll)
    assert c.distance == pytest.approx(1.12, abs=0.01)
    assert math.degrees(c.heading) == pytest.approx(107.7, abs=0.1)
    q = np.array(d["q"])
    feet = robot.foot_positions(q)
    centre = q[:2]
    # six feet down, each ~2.5 m from the chassis centre (the nominal hexagon)
    assert all(d["contacts"])
    assert np.allclose(np.linalg.norm(feet[:, :2] - centre, axis=1), 2.5, atol=0.05)
    # the ground under the feet is a plane within 2 cm (the regional slope)
    a = np.column_stack([feet[:, :2], np.ones(6)])
    coef, *_ = np.linalg.lstsq(a, feet[:, 2], rcond=None)
    assert np.max(np.abs(a @ coef - feet[:, 2])) < 0.02
    assert math.degrees(math.atan(np.hypot(*coef[:2]))) < 2.0
    # legs 2 and 5 hold their wheels reversed: knee roll ~2.09 rad, 1.05 rad from pi
    knee_roll = [q[robot.q_indices(i)[3]] for i in range(6)]
    assert knee_roll[2] == pytest.approx(2.087, abs=0.01)
    assert knee_roll[5] == pytest.approx(2.082, abs=0.01)


def test_seed8_the_steer_turns_each_wrist_the_shorter_way(robot, case, started):
    d, sim, _ = case
    ctrl = started
    q = np.asarray(sim.state().q, dtype=float)
    for leg in range(6):
        lo, hi = robot.leg_limits(leg)
        q_to, q_from = ctrl.q_to[leg], ctrl.q_from[leg]
        assert np.all(q_to >= lo - 1e-9) and np.all(q_to <= hi + 1e-9)
        # the steered wheel rolls along the command's heading (plus its encoder's error)
        # with its contact where it stands (forward kinematics of the target's wrist)
        h = ctrl.heading[leg] + d["steering_error"][leg]
        u = np.array([math.cos(h), math.sin(h), 0.0])
        idx = robot.q_indices(leg)
        q_end = q.copy()
        q_end[idx[3:]] = q_to[3:]
        assert abs(wheel_axle(robot, q_end, leg) @ u) < 0.05
        foot0 = robot.foot_position(q, leg)
        assert np.linalg.norm(robot.foot_position(q_end, leg) - foot0) < 0.05
        # the other wrist solution: the wheel turned by pi about its fork, checked here by
        # forward kinematics (the same contact, the axle reversed)
        other = flip_wrist(q_to[None, :])[0]
        q_alt = q.copy()
        q_alt[idx[3:]] = other[3:]
        assert (
            np.linalg.norm(robot.foot_position(q_alt, leg) - robot.foot_position(q_end, leg)) < 1e-6
        )
        assert wheel_axle(robot, q_alt, leg) @ wheel_axle(robot, q_end, leg) == pytest.approx(-1.0)
        # the servos turn the wrist no farther than the other solution would need
        travel = float(np.max(np.abs(q_to[3:] - q_from[3:])))
        assert travel == pytest.approx(servo_travel(q_to, q_from, lo, hi), abs=1e-9)
        if np.all(other >= lo - 1e-9) and np.all(other <= hi + 1e-9):
            assert travel <= servo_travel(other, q_from, lo, hi) + 1e-9
    # legs 2 and 5: 1.87 rad (main turned them 5.02 rad), the steer takes well under 10 s
    for leg in (2, 5):
        assert np.max(np.abs(ctrl.q_to[leg][3:] - ctrl.q_from[leg][3:])) < 2.0
    assert ctrl.T_steer < 10.0


def test_seed8_the_steering_blend_keeps_the_contacts_within_5_cm(robot, case, started):
    """The blend's contacts by forward kinematics: main swept legs 2 and 5 11-12 cm."""
    _, sim, _ = case
    ctrl = started
    q = np.asarray(sim.state().q, dtype=float)
    for leg in range(6):
        idx = robot.q_indices(leg)
        f0 = robot.foot_position(q, leg)
        worst = 0.0
        for s in np.linspace(0.0, 1.0, 21):
            qq = q.copy()
            qq[idx] = (1.0 - s) * ctrl.q_from[leg] + s * ctrl.q_to[leg]
            worst = max(worst, float(np.linalg.norm((robot.foot_position(qq, leg) - f0)[:2])))
        assert worst < 0.05, (leg, worst)


def test_leg_ik_one_target_and_a_batch_choose_the_same_wrist(robot, case):
    """The controllers' one-target IK (on floats) and the batch IK agree on the choice."""
    _, sim, _ = case
    st = sim.state()
    chassis = sim.measure().base
    rng = np.random.default_rng(8)
    for leg in range(6):
        near = np.asarray(sim.q_ref, dtype=float)[sim.servos.leg_slices[leg]]
        foot = np.asarray(st.feet[leg], dtype=float)
        for h in rng.uniform(-math.pi, math.pi, 12):
            q1, _, ok1 = leg_ik(sim, leg, chassis, foot[None, :], float(h), near)
            q2, _, ok2 = leg_ik(sim, leg, chassis, np.vstack([foot, foot]), float(h), near)
            assert bool(ok1[0]) == bool(ok2[0])
            assert np.allclose(q1[0], q2[0], atol=1e-9)


@pytest.mark.slow
def test_seed8_the_roll_now_runs(robot, case):
    """The roll itself in the simulator (tens of seconds): main aborted it on a torque limit."""
    _, sim, c = case
    before = np.asarray(sim.state().q[:2], dtype=float)
    res = sim.execute(c)
    assert res.status is ao.Status.OK, res.message
    moved = np.asarray(res.state.q[:2], dtype=float) - before
    assert np.linalg.norm(moved) == pytest.approx(c.distance, abs=0.1)
    assert math.atan2(moved[1], moved[0]) == pytest.approx(c.heading, abs=0.1)
    lim = np.asarray(robot.effort_limit, dtype=float)
    tau = np.abs(np.asarray(res.telemetry.tau, dtype=float))
    assert float(np.max(tau / np.where(lim > 0, lim, np.inf))) < 0.9
