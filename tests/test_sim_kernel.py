"""The compiled physics step is the contact and servo laws on floats, to rounding.

The simulator's tight loop evaluates the wheel contact law and the servo law as one CasADi
graph (:mod:`athlete_opt.sim.kernel`). The reference is the law on Python floats
(``contacts._contact_law``, :class:`~athlete_opt.sim.servos.ServoTick`), which the contact tests
check against an independent derivation. Checked here: the same wrenches, torques and contact
state at random states (cell changes and friction re-reads included), and the same trajectories
for whole commands (the physics did not change: same statuses, durations, joint angles within
2e-8 rad, contact forces within 1e-3 N; a 0.1 % change of the contact damping
breaks both).
"""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.commands import Roll, Rotate, ShiftChassis, Step
from athlete_opt.sim import Simulator


@pytest.fixture(scope="module")
def patchy():
    # a 10 deg ramp with a checkerboard of slippery 0.5 m squares: cells, slopes and friction
    t = ao.Terrain.ramp(math.radians(10.0), start=-15.0)
    rows, cols = t.shape
    rr, cc = np.mgrid[0:rows, 0:cols]
    board = ((rr * t.resolution // 0.5 + cc * t.resolution // 0.5) % 2).astype(bool)
    return t.with_layers(slippery=board)


def test_the_compiled_step_is_the_law_on_floats(robot, patchy):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), patchy)
    sim = Simulator(robot, patchy, seed=0)
    assert sim._kernel is not None  # the layout check passed: the compiled step runs
    sim.reset(st)
    m, d, kern, cont = sim._model, sim._data, sim._kernel, sim.contacts
    rng = np.random.default_rng(5)
    nj = m.nv - 6
    for trial in range(30):
        q = sim._q.copy()
        q[:3] += rng.normal(0.0, [0.3, 0.3, 0.008])  # wheels on new cells, some lifted
        v = rng.normal(0.0, 0.05, m.nv)
        coef = rng.normal(0.0, 2e3, (2, nj))
        k = int(rng.integers(1, 11))
        pin.forwardKinematics(m, d, q, v)
        state0 = cont.state.copy()
        # the law on floats (the reference) on a copy of the state
        ref = sim.contacts
        ref_state = state0.copy()
        sts = ref_state.tolist()
        outs = [np.zeros(6) for _ in range(6)]
        from athlete_opt.sim.contacts import _contact_law

        slides = _contact_law(
            [d.oMi[j].rotation for j in sim._wheel_jids],
            [d.oMi[j].translation for j in sim._wheel_jids],
            [d.v[j].vector for j in sim._wheel_jids],
            ref._radii,
            ref.ground._z,
            ref.ground._mu,
            ref.ground._slipf,
            (*ref._prm, sim.dt),
            sts,
            outs,
        )
        srv = sim.servos
        kdd = srv.kp * sim.dt + srv.kd
        tau_ref = coef[1] * k + coef[0] - srv.kp * q[7:] - kdd * v[6:]
        sat_ref = np.abs(tau_ref) >= srv.limit
        tau_ref = np.clip(tau_ref, -srv.limit, srv.limit)
        # the compiled step on the simulator's buffers
        sim._qb[:] = q
        sim._vb[:] = v
        sim._servo_buf[: 2 * nj] = coef.ravel()
        sim._servo_buf[-1] = k
        kern.step(cont)
        got = np.array([sim._fext[j].vector for j in sim._wheel_jids])
        want = np.array(outs)
        scale = max(1.0, np.abs(want).max())
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(cont.state, np.array(sts), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(sim._tau[6:], tau_ref, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(kern.saturated != 0.0, sat_ref)
        assert bool(kern.flags[2]) == slides
        others = [j for j in range(m.njoints) if j not in sim._wheel_jids]
        assert not np.array([sim._fext[j].vector for j in others]).any()
        if trial % 3 == 0:  # also from a released contact state (the first step of a reset)
            cont.reset()
    # the draws exercised contact, lift-off and sliding
    assert cont.normal_forces.max() > 0.0


def _run(robot, terrain, stance, commands, compiled, dt):
    sim = Simulator(robot, terrain, seed=0, dt=dt)
    if not compiled:
        sim._kernel = None  # the loop on floats
    sim.reset(stance)
    return [sim.execute(c) for c in commands]


@pytest.mark.parametrize(
    ("where", "dt", "commands"),
    [
        ("flat", 1e-3, lambda st: [Step(0, st.feet[0] + np.array([0.3, 0.2, 0.0]))]),
        ("patchy", 1e-3, lambda st: [Roll(0.4, 0.0)]),
        # five physics steps a tick: the contact state buffers alternate across ticks
        ("patchy", 2e-3, lambda st: [ShiftChassis(0.1, 0.05, 0.0), Rotate(0.03)]),
    ],
)
def test_trajectories_are_those_of_the_loop_on_floats(robot, flat, patchy, where, dt, commands):
    terrain = flat if where == "flat" else patchy
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    fast = _run(robot, terrain, st, commands(st), True, dt)
    slow = _run(robot, terrain, st, commands(st), False, dt)
    for a, b in zip(fast, slow, strict=True):
        assert a.status is b.status, (a.message, b.message)
        assert a.duration == b.duration
        assert a.telemetry.q.shape == b.telemetry.q.shape
        np.testing.assert_allclose(a.telemetry.q, b.telemetry.q, rtol=0.0, atol=2e-8)
        np.testing.assert_allclose(
            a.telemetry.contact_forces, b.telemetry.contact_forces, rtol=0.0, atol=1e-3
        )
        np.testing.assert_allclose(a.slip, b.slip, rtol=0.0, atol=1e-7)


def test_without_the_compiled_step_the_law_on_floats_runs(robot, flat, nominal, monkeypatch):
    # a Pinocchio whose memory is laid out otherwise: a warning, and the same physics, slower
    import athlete_opt.sim.simulator as simulator

    def refuse(*args, **kwargs):
        raise ValueError("Pinocchio's data is not contiguous as the kernel reads it")

    monkeypatch.setattr(simulator, "PhysicsKernel", refuse)
    with pytest.warns(RuntimeWarning, match="Python floats"):
        sim = Simulator(robot, flat, seed=0)
    assert sim._kernel is None
    sim.reset(nominal)
    res = sim.hold(0.2)
    assert res.status.success
    # standing still: the ground carries the weight
    assert sum(res.state.contact_forces[:, 2]) == pytest.approx(sim.weight, rel=0.02)


def test_a_deep_copy_runs_on_its_own_pinocchio_data(robot, flat, nominal):
    # the copy's loop reads its own data: running it leaves the original where it was, and
    # the original then runs the same command to the same bits (the same state was copied)
    sim = Simulator(robot, flat, seed=3, dt=2e-3)
    sim.reset(nominal)
    twin = copy.deepcopy(sim)
    assert twin.robot is robot and twin._data is not sim._data
    q_before = sim.q
    cmd = Step(0, nominal.feet[0] + np.array([0.2, 0.1, 0.0]))
    r_twin = twin.execute(cmd)
    assert np.array_equal(sim.q, q_before)
    foot = twin.measure().feet[0]
    assert np.linalg.norm(foot[:2] - cmd.target[:2]) < 0.05  # the step really happened
    r_sim = sim.execute(cmd)
    assert r_twin.status is r_sim.status
    assert np.array_equal(np.asarray(r_twin.telemetry.q), np.asarray(r_sim.telemetry.q))


@pytest.mark.parametrize("how", [pickle.dumps, copy.copy], ids=["pickle", "copy"])
def test_pickle_and_shallow_copy_are_typed_errors(robot, flat, how):
    sim = Simulator(robot, flat, seed=0, dt=2e-3)
    with pytest.raises(ao.sim.NotCopyable, match="deepcopy"):
        how(sim)
    assert issubclass(ao.sim.NotCopyable, ao.errors.InvalidInput)
