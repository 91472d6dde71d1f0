"""The robot's chassis shift keeps each planted wheel as it stands, from the measured joints on.

The situation of base camp seed 7 (``tests/data/recentre_seed7.json``, a stance the executive
measured): leg 2 folded near its hip, its fork 0.19 deg off the vertical, its hip yaw at
-1.0456 rad, inside the URDF limit -1.05; re-solved with the wheel upright, the same foot
needs a hip yaw past that limit, so a shift controller that re-solves upright refuses every
shift at 0 % of its path. Foot frames and fork rotations are checked here with Pinocchio's
forward kinematics of the full model (``leg{i}_foot`` frame, ``leg{i}_ankle_roll`` joint), and
joint limits from the URDF text, not through the closed-form IK under test.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt import commands as cmd
from athlete_opt.fork_ik import PATH_SAMPLES, fork_frame, leg_ik_fork, planted_leg_path
from athlete_opt.moves.shift_path import MAX_SHIFT_DURATION, check_shift_path, planted_shift
from athlete_opt.robot import LEG_JOINTS, _default_urdf
from athlete_opt.sim.controllers import ShiftController

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def urdf_limits() -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """leg -> (lower (6,), upper (6,)) joint limits [rad] in LEG_JOINTS order, from the URDF."""
    lim = {}
    for j in ET.parse(_default_urdf()).getroot().iter("joint"):
        el = j.find("limit")
        if el is not None:
            lim[j.get("name")] = (float(el.get("lower")), float(el.get("upper")))
    out = {}
    for leg in range(6):
        pairs = [lim[f"leg{leg}_{n}"] for n in LEG_JOINTS]
        out[leg] = (np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs]))
    return out


@pytest.fixture(scope="module")
def hip_yaw_lower(urdf_limits) -> float:
    """leg 2's hip yaw lower limit [rad], from the URDF text."""
    return float(urdf_limits[2][0][0])


def pin_frames(robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Foot positions ``(6, 3)`` and fork rotations ``(6, 3, 3)`` by Pinocchio's FK of ``q``."""
    m = robot.model
    d = m.createData()
    pin.framesForwardKinematics(m, d, q)
    feet = np.array(
        [d.oMf[m.getFrameId(f"leg{i}_foot", pin.FrameType.BODY)].translation for i in range(6)]
    )
    forks = np.array([d.oMi[m.getJointId(f"leg{i}_ankle_roll")].rotation for i in range(6)])
    return feet, forks


def seed_stance(robot, seed: int = 7) -> tuple[ao.Stance, ao.Terrain]:
    """The measured stance (feet by forward kinematics) and local terrain of a fixture."""
    d = json.loads((DATA / f"recentre_seed{seed}.json").read_text())
    st = robot.stance_from_q(np.array(d["q"]), np.array(d["contacts"]))
    return st, ao.Terrain.load(DATA / f"recentre_seed{seed}_terrain.npz")


def tilted_stance(robot, terrain, seed: int = 3, tilt_deg: float = 4.0) -> ao.Stance:
    """The nominal stance with every wheel's fork tilted ``tilt_deg`` in a random direction."""
    nominal = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.3), terrain)
    rng = np.random.default_rng(seed)
    az = rng.uniform(-math.pi, math.pi, 6)
    t = math.radians(tilt_deg)
    normals = np.column_stack(
        [math.sin(t) * np.cos(az), math.sin(t) * np.sin(az), np.full(6, math.cos(t))]
    )
    return ao.Stance.from_feet(
        robot, nominal.chassis, nominal.feet, normals=normals, flat_feet=True
    )


def started(sim, delta, dyaw: float = 0.0) -> ShiftController:
    """A shift controller started on the simulator's measured state (nothing moves)."""
    lim = sim.limits
    ctrl = ShiftController(np.asarray(delta, dtype=float), dyaw, lim.settle, lim.touch_force)
    ctrl.why = ctrl.start(sim)
    return ctrl


# --------------------------------------------------------------------------- the closed form
def test_fork_frame_is_the_models_forward_kinematics(robot, flat):
    st = tilted_stance(robot, flat)
    st7, _ = seed_stance(robot)
    for s in (st, st7):
        feet, forks = pin_frames(robot, s.q)
        for leg in range(6):
            p, f = fork_frame(robot, leg, s.chassis, s.leg_q(leg))
            assert np.allclose(p, feet[leg], atol=1e-9)
            assert np.allclose(f, forks[leg], atol=1e-9)


def test_fork_ik_inverts_forward_kinematics_on_tilted_wheels(robot, flat):
    st = tilted_stance(robot, flat)
    feet, forks = pin_frames(robot, st.q)
    for leg in range(6):
        q = st.leg_q(leg)
        # the wheel is tilted: the upright IK of the same foot is another configuration
        up, _, _ = robot.leg_ik_try(leg, st.chassis, feet[leg])
        assert np.max(np.abs(up[:3] - q[:3])) > 1e-3
        got, miss, ok = leg_ik_fork(robot, leg, st.chassis, feet[leg], forks[leg], near=q)
        assert ok and miss == 0.0
        assert np.allclose(got, q, atol=1e-9)
        # without a hint: a solution whose forward kinematics is the asked frame
        alt, _, ok = leg_ik_fork(robot, leg, st.chassis, feet[leg], forks[leg])
        qq = st.q.copy()
        qq[robot.q_indices(leg)] = alt
        f2, r2 = pin_frames(robot, qq)
        assert ok and np.allclose(f2[leg], feet[leg], atol=1e-9)
        assert np.allclose(r2[leg], forks[leg], atol=1e-9)


def test_fork_ik_keeps_the_wrist_branch_it_is_near(robot, nominal):
    # two wrists give the same fork frame: (a, b, c) and (a + pi, pi - b, c + pi)
    leg = 1
    q = nominal.q.copy()
    idx = robot.q_indices(leg)
    q[idx[3:]] = (0.3, 1.2, -0.5)
    other = q.copy()
    other[idx[3:]] = (0.3 - math.pi, math.pi - 1.2, -0.5 + math.pi)
    feet, forks = pin_frames(robot, q)
    feet2, forks2 = pin_frames(robot, other)
    assert np.allclose(feet[leg], feet2[leg]) and np.allclose(forks[leg], forks2[leg])
    for want in (q, other):
        got, _, ok = leg_ik_fork(robot, leg, nominal.chassis, feet[leg], forks[leg], near=want[idx])
        assert ok and np.allclose(got, want[idx], atol=1e-9)


@pytest.mark.parametrize("delta, dyaw", [((0.12, -0.07, 0.03), 0.0), ((0.0, 0.0, 0.0), 0.05)])
def test_planted_path_keeps_every_foot_and_fork_in_the_world(robot, flat, delta, dyaw):
    st = tilted_stance(robot, flat)
    feet0, forks0 = pin_frames(robot, st.q)
    u = np.linspace(0.0, 1.0, PATH_SAMPLES)
    paths = {
        leg: planted_leg_path(robot, leg, st.chassis, st.leg_q(leg), np.array(delta), dyaw, u)
        for leg in range(6)
    }
    c0 = st.chassis
    for k, s in enumerate(u):
        # the chassis at s: translated by s delta, turned by s dyaw about its origin
        rz = pin.rpy.rpyToMatrix(0.0, 0.0, dyaw * s)
        chassis = pin.SE3(rz @ c0.rotation, c0.translation + s * np.array(delta))
        q = st.q.copy()
        q[:7] = pin.SE3ToXYZQUAT(chassis)
        for leg, (qs, _, ok) in paths.items():
            assert ok[k]
            q[robot.q_indices(leg)] = qs[k]
        feet, forks = pin_frames(robot, q)
        assert np.allclose(feet, feet0, atol=1e-9), k
        assert np.allclose(forks, forks0, atol=1e-9), k
    for leg, (qs, _, _) in paths.items():
        assert np.allclose(qs[0], st.leg_q(leg), atol=1e-12)
        assert np.max(np.abs(np.diff(qs, axis=0))) < 0.05  # continuous: no wrist flip


# --------------------------------------------------------------------------- the controller
def test_seed7_the_controller_starts_at_the_measured_joints(robot, hip_yaw_lower):
    st, terrain = seed_stance(robot)
    sim = ao.sim.Simulator(robot, terrain, seed=7)
    sim.reset(st)
    q = sim.q
    m = sim.measure()
    leg2 = q[robot.q_indices(2)]
    # the situation: leg 2 inside its hip yaw limit as it stands, past it re-solved upright
    assert hip_yaw_lower < leg2[0] < hip_yaw_lower + 0.01
    up, _, ok = robot.leg_ik_try(2, m.base, m.feet[2])
    assert not ok and up[0] < hip_yaw_lower - 0.005
    ctrl = started(sim, (0.0, -0.05, 0.0))
    assert ctrl.why is None
    assert ctrl.legs == list(range(6))
    for leg in ctrl.legs:
        assert np.allclose(ctrl.joint_paths[leg][0], q[robot.q_indices(leg)], atol=1e-6)


def test_seed7_a_shift_the_robot_can_fly_runs_to_completion(robot):
    st, terrain = seed_stance(robot)
    sim = ao.sim.Simulator(robot, terrain, seed=7)
    before = sim.reset(st)
    res = sim.execute(cmd.ShiftChassis(0.0, -0.05, 0.0))
    assert res.status is ao.Status.OK, res.message
    after = sim.state()
    assert np.max(np.linalg.norm(after.feet - before.feet, axis=1)) < 0.02  # feet stayed
    moved = after.base.translation - before.base.translation
    assert moved[1] == pytest.approx(-0.05, abs=0.02) and abs(moved[0]) < 0.02


def test_a_tilted_stance_starts_at_its_joints_and_shifts_and_twists(robot, flat):
    sim = ao.sim.Simulator(robot, flat, seed=0)
    sim.reset(tilted_stance(robot, flat))
    for c, delta, dyaw in (
        (cmd.ShiftChassis(0.1, -0.05, 0.0), (0.1, -0.05, 0.0), 0.0),
        (cmd.Rotate(math.radians(3.0)), (0.0, 0.0, 0.0), math.radians(3.0)),
    ):
        q = sim.q
        ctrl = started(sim, delta, dyaw)
        assert ctrl.why is None
        for leg in ctrl.legs:
            assert np.allclose(ctrl.joint_paths[leg][0], q[robot.q_indices(leg)], atol=1e-6)
        before = sim.state()
        res = sim.execute(c)
        assert res.status is ao.Status.OK, res.message
        after = sim.state()
        assert np.max(np.linalg.norm(after.feet - before.feet, axis=1)) < 0.02


def test_a_shift_past_a_limit_is_refused_before_anything_moves(robot):
    st, terrain = seed_stance(robot)
    sim = ao.sim.Simulator(robot, terrain, seed=7)
    before = sim.reset(st)
    # towards +y pushes folded leg 2's foot further round its hip yaw limit
    res = sim.execute(cmd.ShiftChassis(0.0, 0.1, 0.0))
    assert res.status is ao.Status.UNREACHABLE
    assert "leg 2" in res.message
    assert np.allclose(sim.state().q, before.q)


# --------------------------------------------------------------------------- planner = robot
@pytest.mark.parametrize("seed", [5, 7])
def test_the_planner_and_the_controller_agree_on_every_sampled_shift(robot, seed, urdf_limits):
    st, terrain = seed_stance(robot, seed)
    sim = ao.sim.Simulator(robot, terrain, seed=seed)
    sim.reset(st)
    measured = sim.state().to_stance()
    ang = np.arange(8) * (math.pi / 4.0)
    verdicts = []
    for length in (0.05, 0.1, 0.2):
        for a in ang:
            d = np.array([length * math.cos(a), length * math.sin(a), 0.0])
            # the reach and limits (the planner's hip-yaw margin off): the controller's test
            planner = check_shift_path(robot, measured, d, joint_margin=0.0)
            ctrl = started(sim, d)
            followed = planner.duration < math.inf  # every planted leg follows the path
            assert followed is (ctrl.why is None), (d, planner.message, ctrl.why)
            verdicts.append(followed)
            if followed:
                # the planner times the path as the controller does, and refuses it when slow
                assert planner.duration == pytest.approx(ctrl.T, rel=1e-9), (d, ctrl.T)
                assert planner.ok is (ctrl.T <= MAX_SHIFT_DURATION), (d, ctrl.T)
                # what the servos are sent (the IK plus the sag offset) stays within the
                # URDF limits all along, a joint that sags past its limit included
                for leg, (_, refs) in ctrl.paths.items():
                    lo, hi = urdf_limits[leg]
                    assert np.all(refs >= lo - 1e-9) and np.all(refs <= hi + 1e-9), (d, leg)
    assert any(verdicts) and not all(verdicts)  # both answers occur


def test_seed5_a_joint_sagging_past_its_limit_does_not_stop_the_shift(robot, urdf_limits):
    st, terrain = seed_stance(robot, 5)
    sim = ao.sim.Simulator(robot, terrain, seed=5)
    sim.reset(st)
    # the situation: leg 4's hip yaw servo held at its URDF limit, the joint sagging past it
    lo = urdf_limits[4][0][0]
    assert sim.q[robot.q_indices(4)][0] < lo < sim.q_ref[sim.servos.leg_slices[4]][0] + 1e-12
    # a shift that turns that hip yaw back inside: the robot starts and flies it
    d = np.array([-0.1, 0.1, 0.0])
    ctrl = started(sim, d)
    assert ctrl.why is None
    assert ctrl.joint_paths[4][-1, 0] > lo
    assert np.allclose(ctrl.joint_paths[4][0], sim.q[robot.q_indices(4)], atol=1e-6)
    # the other way pushes it farther out: refused
    assert "leg 4" in started(sim, -d).why
    res = sim.execute(cmd.ShiftChassis(*d))
    assert res.status is ao.Status.OK, res.message


def test_planted_shift_is_the_stance_the_robot_stands_in(robot, flat):
    st = tilted_stance(robot, flat).with_contacts([True, True, True, True, True, False])
    d = np.array([0.08, 0.05, 0.0])
    path = check_shift_path(robot, st, d)
    assert path.ok and sorted(path.q) == [0, 1, 2, 3, 4]
    new = planted_shift(robot, st, path)
    feet, forks = pin_frames(robot, new.q)
    feet0, forks0 = pin_frames(robot, st.q)
    assert np.allclose(new.chassis.translation, st.chassis.translation + d)
    assert np.allclose(feet[:5], feet0[:5], atol=1e-9) and np.allclose(forks[:5], forks0[:5])
    # the lifted leg rode along: its joints unchanged, its foot moved with the chassis
    assert np.allclose(new.leg_q(5), st.leg_q(5))
    assert np.allclose(new.feet[5], feet0[5] + d, atol=1e-9) and np.allclose(feet[5], new.feet[5])
    assert np.allclose(new.com, robot.com(new.q))


def test_shift_path_errors(robot, flat):
    st = tilted_stance(robot, flat)
    with pytest.raises(ao.errors.InvalidInput, match="finite"):
        check_shift_path(robot, st, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ao.errors.InvalidInput, match=r"\(3,\)"):
        check_shift_path(robot, st, np.zeros(2))
    with pytest.raises(ao.errors.InvalidInput, match="dyaw"):
        check_shift_path(robot, st, np.zeros(3), dyaw=math.inf)
    with pytest.raises(ao.errors.InvalidInput, match="samples"):
        check_shift_path(robot, st, np.zeros(3), samples=1)
    for bad in (-0.01, math.nan, "0.1"):
        with pytest.raises(ao.errors.InvalidInput, match="joint_margin"):
            check_shift_path(robot, st, np.zeros(3), joint_margin=bad)
    far = check_shift_path(robot, st, np.array([3.0, 0.0, 0.0]))
    assert not far.ok and 0.0 < far.s < 1.0 and f"leg {far.leg}" in far.message
    # the first failing sample: that leg's IK of it fails, of the sample before it does not
    u = far.u[far.u <= far.s + 1e-12][-2:]
    _, _, ok = planted_leg_path(robot, far.leg, st.chassis, st.leg_q(far.leg), far.delta, 0.0, u)
    assert ok.tolist() == [True, False]
    with pytest.raises(ao.errors.InvalidInput, match="ok"):
        planted_shift(robot, st, far)
