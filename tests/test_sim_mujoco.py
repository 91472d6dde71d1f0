"""MuJoCo as a peer oracle: the same URDF, the same dynamics and the same standing statics.

MuJoCo is an independent implementation of rigid-body dynamics (its own parser of the URDF, its
own composite-rigid-body and recursive Newton-Euler algorithms, its own contact solver): where
the project's Pinocchio simulator and MuJoCo agree, neither has a modelling bug the other lacks.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput
from athlete_opt.sim import Simulator
from athlete_opt.sim.mujoco_model import joint_map, to_mujoco_state, velocity_map

mujoco = pytest.importorskip("mujoco")

G = 9.81


@pytest.fixture(scope="module")
def bare(robot):
    model = ao.sim.mujoco_model(robot, floor=False, servos=False)
    return model, joint_map(robot, model)


def test_the_model_is_the_urdf(robot, bare):
    model, jmap = bare
    assert (model.nq, model.nv) == (robot.model.nq, robot.model.nv) == (49, 48)
    assert sum(model.body_mass) == pytest.approx(robot.mass, rel=1e-12)
    lo, hi = robot.model.lowerPositionLimit[7:], robot.model.upperPositionLimit[7:]
    names = [robot.model.names[k + 2] for k in range(42)]
    for k, name in enumerate(names):
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if model.jnt_limited[j]:
            assert model.jnt_range[j] == pytest.approx([lo[k], hi[k]], abs=1e-12)
    servo = ao.sim.mujoco_model(robot)
    assert servo.nu == 42
    assert np.allclose(servo.actuator_forcerange[:, 1], robot.effort_limit[6:])
    # actuator k drives the joint of v[6 + k]
    assert np.array_equal(servo.jnt_dofadr[servo.actuator_trnid[:, 0]], jmap.dof)


def test_dynamics_agree_with_mujoco_at_random_states(robot, bare):
    model, jmap = bare
    data = mujoco.MjData(model)
    pm = robot.model
    pd = pm.createData()
    rng = np.random.default_rng(7)
    lo = np.clip(pm.lowerPositionLimit, -3.0, 3.0)
    hi = np.clip(pm.upperPositionLimit, -3.0, 3.0)
    for _ in range(5):
        q = pin.randomConfiguration(pm, lo, hi)
        q[:3] = rng.normal(size=3)
        v = rng.normal(size=pm.nv)
        tau = 200.0 * rng.normal(size=pm.nv)
        qpos, qvel = to_mujoco_state(jmap, q, v)
        t = velocity_map(jmap, q)
        data.qpos[:], data.qvel[:] = qpos, qvel
        data.qfrc_applied[:] = t @ tau  # T is orthogonal: tau_mj = T^-T tau_pin = T tau_pin
        mujoco.mj_forward(model, data)
        m_mj = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m_mj)
        m_pin = pin.crba(pm, pd, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert np.abs(t.T @ m_mj @ t - m_pin).max() < 1e-12 * np.abs(m_pin).max()
        # MuJoCo's linear velocity is in the world frame: its time derivative has R (w x v)
        extra = np.zeros(model.nv)
        extra[:3] = t[:3, :3] @ np.cross(v[3:6], v[:3])
        b_pin = pin.rnea(pm, pd, q, v, np.zeros(pm.nv))
        b_mj = t.T @ (data.qfrc_bias + m_mj @ extra)
        assert np.abs(b_mj - b_pin).max() < 1e-12 * np.abs(b_pin).max()
        a_pin = pin.aba(pm, pd, q, v, tau)
        a_mj = t.T @ (data.qacc - extra)
        assert np.abs(a_mj - a_pin).max() < 1e-9 * np.abs(a_pin).max()


def _mujoco_standing(robot, stance, seconds=2.0):
    """Wheel normal loads ``(6,)`` [N] after standing ``seconds`` in MuJoCo on PD servos."""
    model = ao.sim.mujoco_model(robot, dt=2e-3)
    data = mujoco.MjData(model)
    qpos, _ = to_mujoco_state(joint_map(robot, model), stance.q)
    data.qpos[:] = qpos
    data.ctrl[:] = stance.q[7:]
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, data)
    wheel = {
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"leg{i}_wheel_link"): i
        for i in range(6)
    }
    loads = np.zeros(6)
    f6 = np.zeros(6)
    for c in range(data.ncon):
        con = data.contact[c]
        bodies = (model.geom_bodyid[con.geom1], model.geom_bodyid[con.geom2])
        leg = [wheel[b] for b in bodies if b in wheel]
        assert leg, "only the wheels touch the floor"
        mujoco.mj_contactForce(model, data, c, f6)
        loads[leg[0]] += abs(f6[0] * con.frame[2])  # the normal is the contact frame's x
    return loads, np.abs(data.qvel).max()


def test_standing_statics_agree_with_mujoco(robot, flat, nominal):
    mg = robot.mass * G
    loads_mj, speed = _mujoco_standing(robot, nominal)
    assert speed < 1e-2  # settled
    assert loads_mj.sum() / mg == pytest.approx(1.0, abs=1e-3)
    assert np.abs(loads_mj / (mg / 6) - 1.0).max() < 0.05
    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    sim.reset(nominal)
    st = sim.hold(0.5).state
    loads = st.contact_forces[:, 2]
    assert loads.sum() / mg == pytest.approx(1.0, abs=1e-3)
    # the same legs carry the same shares (within 5 % of a sixth of the weight)
    assert np.abs(loads - loads_mj).max() < 0.05 * mg / 6


def test_mujoco_model_bad_input(robot):
    with pytest.raises(InvalidInput, match="AthleteModel"):
        ao.sim.mujoco_model("athlete")
    with pytest.raises(InvalidInput, match="dt"):
        ao.sim.mujoco_model(robot, dt=0.0)
    with pytest.raises(InvalidInput, match="friction"):
        ao.sim.mujoco_model(robot, friction=-1.0)
