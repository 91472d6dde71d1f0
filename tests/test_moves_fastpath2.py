"""The exact-key memos of the IK and the lift-off lines return what the plain computations return.

Each memo is checked on the inputs a real plan hands it (a 0.3 m ledge at 0 deg, recorded while
planning): the closed-form IK of one target (:meth:`AthleteModel._ik_one`), of a batch
(:meth:`AthleteModel._ik_core`) and the Cartesian lift-off lines of the step check
(:func:`athlete_opt.trajectory.seed.cartesian_line`). A repeat must be bitwise the first answer,
a fresh copy, and an input that differs in one bit of what the answer depends on must miss.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.errors import Unreachable
from athlete_opt.trajectory import seed


@pytest.fixture(scope="module")
def robot() -> ao.AthleteModel:
    return ao.AthleteModel.load()


@pytest.fixture(scope="module")
def recorded(robot):
    """A 0.3 m ledge 4.1 m ahead planned; the IK and lift-off line calls it made."""
    terrain = ao.Terrain.ledge(height=0.3, distance=4.1, size=(30.0, 24.0), center=(6.0, 0.0))
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), terrain)
    poses = [ao.Pose2(float(x), 0.0, 0.0) for x in np.linspace(0.0, 7.6, 17)]
    ones, cores, lines = [], [], []
    mp = pytest.MonkeyPatch()
    fast_one, fast_core, fast_line = robot._ik_one, robot._ik_core, seed.cartesian_line

    def one(i, chassis, t, normal, heading):
        ones.append((i, chassis, np.array(t), normal, heading))
        return fast_one(i, chassis, t, normal, heading)

    def core(*args):
        # order "K": the same memory layout (the BLAS products round by layout)
        cores.append(tuple(a.copy(order="K") if isinstance(a, np.ndarray) else a for a in args))
        return fast_core(*args)

    def line(robot_, q_full, leg, displacement, n=10, tol=1e-9):
        lines.append((np.array(q_full), leg, np.array(displacement), n, tol))
        return fast_line(robot_, q_full, leg, displacement, n, tol)

    mp.setattr(robot, "_ik_one", one)
    mp.setattr(robot, "_ik_core", core)
    mp.setattr(seed, "cartesian_line", line)
    try:
        plan = ao.MovePlanner(robot, terrain).plan(stance, poses, max_moves=40, max_nodes=60)
    finally:
        mp.undo()
    assert plan.nodes_expanded > 5
    assert len(ones) >= 200 and len(cores) >= 50 and len(lines) >= 8
    return ones[::7], cores[::3], lines


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_ik_one_memo_is_the_plain_ik(robot, recorded) -> None:
    ones = recorded[0]
    for i, chassis, t, normal, heading in ones:
        q0, miss0, ok0 = robot._ik_one_plain(i, chassis, t, normal, heading)
        for _ in range(2):  # the second call is a memo hit
            q, miss, ok = robot._ik_one(i, chassis, t, normal, heading)
            assert _same(q, q0) and miss == miss0 and ok == ok0
            q[:] = 99.0  # a copy: the memo keeps its own
        if ok0:  # independently: the hip is within the leg's length of the target
            hip = robot.hip_position(i, chassis)
            g = robot.leg
            assert np.linalg.norm(hip - t) < g.hip_offset + g.thigh + g.shin + 0.6


def test_ik_one_memo_keys_on_every_bit(robot) -> None:
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ao.Terrain.flat())
    pose, t = stance.chassis, stance.feet[1].copy()
    base = robot._ik_one(1, pose, t, None, None)
    # one ulp further: a miss, the plain answer of that target
    t2 = t.copy()
    t2[0] = np.nextafter(t2[0], np.inf)
    q2, m2, ok2 = robot._ik_one(1, pose, t2, None, None)
    q2p, m2p, ok2p = robot._ik_one_plain(1, pose, t2, None, None)
    assert _same(q2, q2p) and m2 == m2p and ok2 == ok2p
    # heading -0.0 and 0.0 compare equal but are different inputs: two keys
    robot._ik_one(1, pose, t, None, 0.0)
    n = len(robot._ik_memo_store)
    robot._ik_one(1, pose, t, None, -0.0)
    assert len(robot._ik_memo_store) == n + 1
    # the same pose as an SE3 reads the same placement: the same answer
    q3, _, ok3 = robot._ik_one(1, pin.SE3(pose.homogeneous), t, None, None)
    assert _same(q3, base[0]) and ok3
    qf = stance.q.copy()
    qf[robot.q_indices(1)] = q3
    assert np.linalg.norm(robot.foot_position(qf, 1) - t) < 1e-9


def test_ik_batch_memo_is_the_plain_ik(robot, recorded) -> None:
    cores = recorded[1]
    for args in cores:
        want = robot._ik_core_plain(*args)
        for _ in range(2):
            got = robot._ik_core(*args)
            assert all(_same(g, w) for g, w in zip(got, want, strict=True))
            got[0][:] = 99.0
            got[2][:] = False
    # a batch found by the memo still puts the feet on the targets (forward kinematics)
    stance = robot.nominal_stance(ao.Pose2(0.3, -0.2, 0.1), ao.Terrain.flat())
    targets = stance.feet[2] + np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]])
    for _ in range(2):
        q, _, ok = robot.leg_ik_batch(2, stance.chassis, targets)
        assert ok.all()
        for k in range(3):
            qf = stance.q.copy()
            qf[robot.q_indices(2)] = q[k]
            assert np.linalg.norm(robot.foot_position(qf, 2) - targets[k]) < 1e-9


def test_lift_off_line_memo_is_the_plain_line(robot, recorded) -> None:
    lines = recorded[2]
    n_fail = 0
    for q_full, leg, d, n, tol in lines:
        try:
            want = seed._cartesian_line(robot, q_full.copy(), leg, d, n, tol)
        except Unreachable as exc:
            n_fail += 1
            for _ in range(2):
                with pytest.raises(Unreachable) as info:
                    seed.cartesian_line(robot, q_full, leg, d, n, tol)
                assert str(info.value) == str(exc) and info.value.miss == exc.miss
            continue
        for _ in range(2):
            got = seed.cartesian_line(robot, q_full, leg, d, n, tol)
            assert _same(got, want)
            got[:] = 99.0
        # independently: the last waypoint's foot is the first one's displaced by d
        feet = seed.foot_path(robot, q_full, leg, want[[0, -1]])
        assert np.linalg.norm(feet[1] - feet[0] - d) < 1e-8
    assert n_fail < len(lines)


def test_lift_off_line_memo_keys_on_the_legs_chain(robot) -> None:
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ao.Terrain.flat())
    d = np.array([0.0, 0.0, 0.25])
    q = stance.q.copy()
    first = seed.cartesian_line(robot, q, 0, d, 8)
    # another leg's joint is off the foot's chain: the same line, bit for bit
    q_other = q.copy()
    q_other[robot.q_indices(3)[1]] += 0.1
    assert _same(seed.cartesian_line(robot, q_other, 0, d, 8), first)
    assert _same(seed._cartesian_line(robot, q_other.copy(), 0, d, 8, 1e-9), first)
    # one of its own joints or the chassis changed: a new line, the plain one
    for j in (int(robot.q_indices(0)[1]), 2):
        q_own = q.copy()
        q_own[j] = np.nextafter(q_own[j], np.inf)
        got = seed.cartesian_line(robot, q_own, 0, d, 8)
        assert _same(got, seed._cartesian_line(robot, q_own.copy(), 0, d, 8, 1e-9))
    assert sorted(seed._chain_q(robot, 0).tolist()) == list(range(7)) + list(
        robot.q_indices(0).tolist()
    )


def test_ik_rotation_blocks_are_the_stacked_ones_bitwise() -> None:
    from athlete_opt import robot as rb

    rng = np.random.default_rng(3)
    a = np.concatenate([rng.uniform(-4.0, 4.0, 200), [0.0, -0.0, np.pi, -np.pi / 2, 1e-300]])
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    ry = np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], 1)
    rz = np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], 1)
    assert _same(rb._ry(a), ry) and _same(rb._rz(a), rz)
    assert rb._ry(a).flags.c_contiguous and rb._rz(a).flags.c_contiguous
    # and they are rotations: R^T R = I, det 1
    for r in (rb._ry(a), rb._rz(a)):
        assert np.allclose(np.swapaxes(r, 1, 2) @ r, np.eye(3), atol=1e-12)
        assert np.allclose(np.linalg.det(r), 1.0)
    u, v = rng.normal(size=(300, 3)), rng.normal(size=(300, 3))
    u[:5] = v[:5]  # parallel rows: an exact zero
    w = rb._cross_rows(u, v)
    assert _same(w, np.cross(u, v))
    assert np.allclose(np.sum(w * u, 1), 0.0, atol=1e-12)


def _runs_by_split(ok: np.ndarray) -> list[tuple[int, int, int]]:
    """The longest runs as the reach polygon found them before (flatnonzero / split / max)."""
    out = []
    for k in range(ok.shape[0]):
        idx = np.flatnonzero(ok[k])
        if idx.size == 0:
            continue
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        run = max(runs, key=len)
        out.append((k, int(run[0]), int(run[-1])))
    return out


def test_reach_polygon_runs_are_the_split_runs(robot) -> None:
    from athlete_opt import robot as rb

    rng = np.random.default_rng(5)
    cases = [rng.random((15, 80)) < p for p in (0.0, 0.3, 0.7, 0.95, 1.0)]
    cases.append(np.array([[True, False, True, True, False, True, True]]))  # a tie: the first
    # real reach rays: the IK's reachability along 15 hip-yaw rays of a leg, at three heights
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.4), ao.Terrain.flat())
    hip = robot.hip_position(4, stance.chassis)
    radii = np.linspace(0.0, 3.5, 80)
    for z in (-0.3, 0.0, 0.6):
        for a in np.linspace(-1.5, 1.5, 15):
            pts = hip + radii[:, None] * np.array([np.cos(a), np.sin(a), 0.0])
            pts[:, 2] = z
            cases.append(robot.leg_ik_batch(4, stance.chassis, pts, extension_margin=0.05)[2][None])
    assert any(c.any() and not c.all() for c in cases[6:])
    for ok in cases:
        assert rb._longest_runs(ok) == _runs_by_split(ok)
    assert rb._longest_runs(cases[5]) == [(0, 2, 3)]
