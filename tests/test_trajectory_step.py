"""plan_step: returned trajectories are collision-free on an independent dense check, end on the
target, respect joint limits and (recomputed with Pinocchio) torque limits; failures come back
as statuses with reasons; reproducible; both NLP backends work."""

from __future__ import annotations

import importlib.util

import coal
import numpy as np
import pinocchio as pin
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, NoSolutionFound, OffMap, UnknownName
from athlete_opt.status import Status
from athlete_opt.trajectory import (
    CollisionChecker,
    get_checker,
    manipulability,
    plan_seed,
    plan_step,
)

ROCK = [(2.9, 0.0, 0.25, 0.2)]


@pytest.fixture(scope="module")
def rock():
    return ao.Terrain.boulders(density=0.0, rocks=ROCK, size=(12.0, 12.0))


@pytest.fixture(scope="module")
def flat_step(robot, flat, nominal):
    target = nominal.feet[2] + np.array([0.45, 0.0, 0.0])
    return plan_step(robot, nominal, 2, target, flat), target


@pytest.fixture(scope="module")
def ledge_step(robot, ledge):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    target = np.array([3.3, 0.0, 0.5])
    return plan_step(robot, st, 0, target, ledge), target


@pytest.fixture(scope="module")
def rock_step(robot, rock):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)
    target = np.array([3.3, 0.0, 0.0])
    return plan_step(robot, st, 0, target, rock, lift_height=0.1), target


# ------------------------------------------------------------------ an independent dense check


def _hermite(t, q, v, n_sub):
    """Cubic Hermite samples between the knots (what the simulator executes)."""
    out = [q[0]]
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        for s in np.linspace(0.0, 1.0, n_sub + 1)[1:]:
            h00 = 2 * s**3 - 3 * s**2 + 1
            h10 = s**3 - 2 * s**2 + s
            h01 = -2 * s**3 + 3 * s**2
            h11 = s**3 - s**2
            out.append(h00 * q[k] + h10 * h * v[k] + h01 * q[k + 1] + h11 * h * v[k + 1])
    return np.array(out)


def _surface(geom, m):
    ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1)
    r, hl = geom.radius, geom.halfLength
    pts = [r * ring + [0, 0, z] for z in np.linspace(-hl, hl, 9)]
    if isinstance(geom, coal.Capsule):
        for el in np.linspace(0.2, np.pi / 2, 5):
            pts += [r * np.cos(el) * ring + [0, 0, s * (hl + r * np.sin(el))] for s in (-1, 1)]
    else:
        pts += [rr * ring + [0, 0, s * hl] for rr in np.linspace(0, r, 4) for s in (-1, 1)]
    return np.concatenate(pts) @ m.rotation.T + m.translation


def _seg_dist(p0, p1, q0, q1):
    s = np.linspace(0.0, 1.0, 41)
    a = p0[None] + s[:, None] * (p1 - p0)[None]
    b = q0[None] + s[:, None] * (q1 - q0)[None]
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2)))


def _check_step(robot, tr, target, terrain, touch_zone=0.06):
    assert tr.status is Status.OK, tr.message
    leg = tr.leg
    model = robot.model
    n = len(tr.t)
    assert tr.q.shape == (n, model.nq) and tr.v.shape == (n, model.nv)
    assert tr.t[0] == 0.0 and np.all(np.diff(tr.t) > 0)
    iq, iv = robot.q_indices(leg), robot.v_indices(leg)
    # only the swing leg moves
    others = np.setdiff1d(np.arange(model.nq), iq)
    np.testing.assert_array_equal(tr.q[:, others], np.repeat(tr.q[:1, others], n, axis=0))
    # ends at rest, the foot on the target
    assert np.abs(tr.v[0]).max() < 1e-9 and np.abs(tr.v[-1]).max() < 1e-9
    assert np.linalg.norm(robot.foot_position(tr.q[-1], leg) - target) < 5e-3
    # joint limits and velocity limits on the executed (Hermite) motion
    dense = _hermite(tr.t, tr.q[:, iq], tr.v[:, iv], 20)
    lo, hi = robot.leg_limits(leg)
    assert np.all(dense >= lo - 1e-6) and np.all(dense <= hi + 1e-6)
    assert np.all(np.abs(tr.v[:, iv]) <= robot.velocity_limit[iv] + 1e-9)
    # torques, recomputed with Pinocchio: piecewise-constant accelerations between the knots
    data = model.createData()
    emax = robot.effort_limit[iv]
    for k in range(n - 1):
        h = tr.t[k + 1] - tr.t[k]
        acc = (tr.v[k + 1, iv] - tr.v[k, iv]) / h
        np.testing.assert_allclose(
            tr.q[k + 1, iq], tr.q[k, iq] + h * tr.v[k, iv] + 0.5 * h * h * acc, atol=1e-6
        )
        for qk, vk in ((tr.q[k], tr.v[k]), (tr.q[k + 1], tr.v[k + 1])):
            a = np.zeros(model.nv)
            a[iv] = acc
            tau = pin.rnea(model, data, qk, vk, a)[iv]
            assert np.all(np.abs(tau) <= emax + 1e-6), (k, tau / emax)
    # collision-free: no point of the swing leg's surface below the terrain, no contact with
    # the neighbouring legs (segment distances), at 20 samples per interval
    gm = robot.collision_model
    gd = pin.GeometryData(gm)
    q = np.array(tr.q[0])
    p0 = robot.foot_position(tr.q[0], leg)
    nb = [(leg + 1) % 6, (leg + 5) % 6]
    worst = np.inf
    for ql in dense:
        q[iq] = ql
        pin.updateGeometryPlacements(model, data, gm, gd, q)
        foot = robot.foot_position(q, leg)
        zone = any(
            np.linalg.norm(foot[:2] - c[:2]) < 0.02 and foot[2] - c[2] < touch_zone
            for c in (p0, target)
        )
        links = ["thigh", "shin", "fork"] + ([] if zone else ["wheel_link"])
        for link in links:
            k = gm.getGeometryId(f"leg{leg}_{link}_0")
            pts = _surface(gm.geometryObjects[k].geometry, gd.oMg[k])
            gap = float(np.min(pts[:, 2] - terrain.height_at(pts[:, :2])))
            worst = min(worst, gap)
        for link in ("thigh", "shin", "fork"):
            k = gm.getGeometryId(f"leg{leg}_{link}_0")
            g, m = gm.geometryObjects[k].geometry, gd.oMg[k]
            a0 = m.translation - m.rotation[:, 2] * g.halfLength
            a1 = m.translation + m.rotation[:, 2] * g.halfLength
            for j in nb:
                for other in ("thigh", "shin", "fork"):
                    kk = gm.getGeometryId(f"leg{j}_{other}_0")
                    go, mo = gm.geometryObjects[kk].geometry, gd.oMg[kk]
                    b0 = mo.translation - mo.rotation[:, 2] * go.halfLength
                    b1 = mo.translation + mo.rotation[:, 2] * go.halfLength
                    assert _seg_dist(a0, a1, b0, b1) > g.radius + go.radius
    assert worst > -0.01, worst
    return worst


# ------------------------------------------------------------------ successful steps


def test_flat_step_is_verified(robot, flat, flat_step):
    tr, target = flat_step
    _check_step(robot, tr, target, flat)
    assert tr.min_clearance > 0.0
    assert 0.0 < tr.max_torque_ratio < 1.0
    assert tr.seed_time > 0 and tr.smooth_time > 0 and tr.verify_time > 0
    assert tr.solve_time >= tr.seed_time + tr.smooth_time + tr.verify_time - 1e-6
    phases_cpu = tr.seed_cpu_time + tr.smooth_cpu_time + tr.verify_cpu_time
    assert 0.0 < phases_cpu <= tr.cpu_time + 1e-6  # CPU time per phase, parts of the whole
    assert tr.seed_path.shape[1] == 6


def test_ledge_step_is_verified(robot, ledge, ledge_step):
    tr, target = ledge_step
    _check_step(robot, tr, target, ledge)
    # vertical lift-off: the foot rises straight above the start while near the ground
    p0 = tr.foot[0]
    low = (tr.foot[:, 2] - p0[2] < 0.1) & (np.arange(len(tr.t)) < len(tr.t) // 2)
    assert low.sum() >= 2
    assert np.max(np.linalg.norm(tr.foot[low, :2] - p0[:2], axis=1)) < 2e-3
    # and the foot gets above the ledge top
    assert tr.foot[:, 2].max() > 0.5


def test_step_over_a_rock_is_verified(robot, rock, rock_step):
    tr, target = rock_step
    _check_step(robot, tr, target, rock)
    # the wheel passes over the 0.2 m rock at x = 2.9 m
    near = np.abs(tr.foot[:, 0] - 2.9) < 0.1
    assert near.any() and tr.foot[near, 2].min() > 0.2


def test_as_command(robot, flat_step):
    tr, _ = flat_step
    cmd = tr.as_command()
    assert isinstance(cmd, ao.commands.JointMove)
    assert cmd.legs == (2,)
    np.testing.assert_allclose(cmd.q, tr.q[:, robot.q_indices(2)])
    np.testing.assert_allclose(cmd.v, tr.v[:, robot.v_indices(2)])
    np.testing.assert_allclose(cmd.t, tr.t)
    assert "step leg 2" in cmd.label
    fs = tr.final_stance
    assert fs.contacts.all()
    np.testing.assert_allclose(fs.feet[2], tr.foot[-1])


def test_fatrop_works(robot, flat, nominal):
    target = nominal.feet[4] + np.array([0.45, 0.0, 0.0])
    tr = plan_step(robot, nominal, 4, target, flat, solver="fatrop")
    _check_step(robot, tr, target, flat)
    assert tr.solver == "fatrop"


def test_reproducible_with_a_fixed_seed(robot, rock):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)
    checker = get_checker(robot, rock)
    target = np.array([3.3, 0.0, 0.0])
    # a swing the straight joint-space segment cannot make: OMPL has to search
    seeds = [plan_seed(robot, st, 0, target, checker, lift_height=0.1, seed=s) for s in (5, 5, 6)]
    assert all(s.success for s in seeds)
    assert not seeds[0].direct
    np.testing.assert_array_equal(seeds[0].q, seeds[1].q)
    a = plan_step(robot, st, 0, target, rock, lift_height=0.1, seed=5)
    b = plan_step(robot, st, 0, target, rock, lift_height=0.1, seed=5)
    assert a.success and b.success
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.t, b.t)


def test_ompl_quiet(robot, rock, capfd):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)
    checker = get_checker(robot, rock)
    plan_seed(robot, st, 0, np.array([3.3, 0.0, 0.0]), checker, lift_height=0.1, seed=3)
    plan_seed(robot, st, 0, np.array([3.3, 0.0, 0.0]), checker, lift_height=0.1, seed=4)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_seed_path_is_valid_and_guarded(robot, rock):
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)
    checker = CollisionChecker(robot, rock)
    sp = plan_seed(robot, st, 0, np.array([3.3, 0.0, 0.0]), checker, lift_height=0.1, seed=1)
    assert sp.success
    q = np.array(st.q)
    iq = robot.q_indices(0)
    for ql, seg, foot in zip(sp.q, sp.segment, sp.foot, strict=True):
        q[iq] = ql
        np.testing.assert_allclose(robot.foot_position(q, 0), foot, atol=1e-9)
        if seg == 1:  # the swing: collision-free with the wheel checked, not singular
            assert checker.is_valid(q, leg=0, wheel=True)
            assert manipulability(robot, q, 0) >= 0.05


def test_manipulability_formula(robot, nominal):
    # w = l_thigh l_shin |sin q_knee| r, r the ankle's distance from the hip-yaw axis
    g = robot.leg
    for q_knee in (0.3, 1.0, 2.0):
        q = np.array(nominal.q)
        q[robot.q_indices(0)[2]] = q_knee
        data = robot.model.createData()
        pin.forwardKinematics(robot.model, data, q)
        ankle = data.oMi[robot.joint_id("leg0_ankle_pitch")].translation
        hip = data.oMi[robot.joint_id("leg0_hip_yaw")].translation
        r = np.hypot(*(ankle - hip)[:2])
        assert manipulability(robot, q, 0) == pytest.approx(
            g.thigh * g.shin * abs(np.sin(q_knee)) * r, rel=1e-9
        )


# ------------------------------------------------------------------ failures with reasons


def test_unreachable_target(robot, flat, nominal):
    tr = plan_step(robot, nominal, 1, nominal.feet[1] + np.array([2.5, 0.0, 0.0]), flat)
    assert tr.status is Status.UNREACHABLE
    assert "out of reach" in tr.message
    assert not tr.success and tr.t.size == 0
    with pytest.raises(NoSolutionFound):
        tr.as_command()


def test_target_inside_a_rock(robot):
    boulder = ao.Terrain.boulders(density=0.0, rocks=[(2.95, 0.0, 0.8, 0.4)], size=(12, 12))
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ao.Terrain.flat(size=(12, 12)))
    tr = plan_step(robot, st, 0, np.array([2.95, 0.0, 0.1]), boulder)
    assert tr.status is Status.INFEASIBLE
    assert "below the terrain surface" in tr.message
    # on the rock's steep flank the wheel cannot sit: the wheel collides at the target
    x = 2.95 - 0.37
    tr = plan_step(robot, st, 0, np.array([x, 0.0, boulder.height_at((x, 0.0))]), boulder)
    assert tr.status is Status.COLLISION
    assert "wheel" in tr.message


def test_stance_cannot_lift_a_leg(robot, flat):
    if importlib.util.find_spec("athlete_opt.stability") is None:
        pytest.skip("athlete_opt.stability not available")
    # feet on a 3.5 m circle with the hips 0.8 m up: lifting any leg exceeds the torque limits
    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), flat, hip_height=0.8, radius=3.5)
    tr = plan_step(robot, st, 0, st.feet[0] + np.array([0.2, 0.0, 0.0]), flat)
    assert tr.status in (Status.TORQUE_LIMIT, Status.UNSTABLE)
    assert "shift the chassis" in tr.message


def test_errors(robot, flat, nominal):
    t = nominal.feet[0] + np.array([0.3, 0.0, 0.0])
    with pytest.raises(UnknownName, match="planner"):
        plan_step(robot, nominal, 0, t, flat, planner="Dijkstra")
    with pytest.raises(UnknownName, match="solver"):
        plan_step(robot, nominal, 0, t, flat, solver="snopt")
    with pytest.raises(UnknownName):
        plan_step(robot, nominal, 7, t, flat)
    with pytest.raises(InvalidInput):
        plan_step(robot, nominal, 0, t[:2], flat)
    with pytest.raises(InvalidInput):
        plan_step(robot, nominal, 0, [np.nan, 0, 0], flat)
    with pytest.raises(InvalidInput):
        plan_step(robot, nominal, 0, t, flat, lift_height=0.0)
    with pytest.raises(InvalidInput):
        plan_step(robot, nominal, 0, t, flat, max_retries=-1)
    with pytest.raises(OffMap):
        plan_step(robot, nominal, 0, np.array([30.0, 0.0, 0.0]), flat)
    with pytest.raises(InvalidInput):
        plan_step(robot, nominal, 0, t, flat, checker=CollisionChecker(robot, None))


def test_figures(tmp_path, robot, ledge, ledge_step):
    import matplotlib

    matplotlib.use("Agg")
    from athlete_opt.viz.trajectory import (
        plot_joint_trajectory,
        plot_step,
        plot_step_clearance,
        plot_step_side,
    )

    tr, target = ledge_step
    ax = plot_step_side(tr, ledge)
    # the foot path drawn ends on the target (distance along the step, height)
    path = [ln for ln in ax.lines if ln.get_label() == "foot path"][0]
    assert path.get_ydata()[-1] == pytest.approx(target[2], abs=5e-3)
    ax = plot_joint_trajectory(tr)
    assert len([ln for ln in ax.lines if ln.get_label() in ao.robot.LEG_JOINTS]) == 6
    ax = plot_step_clearance(tr)
    assert ax.get_ylabel().startswith("clearance")
    fig = plot_step(tr, ledge)
    fig.savefig(tmp_path / "step.png")
    assert (tmp_path / "step.png").stat().st_size > 10_000


def test_check_step_target_agrees_with_plan_step(robot, ledge, ledge_step):
    from athlete_opt.trajectory import check_step_target

    st = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), ledge)
    tr, target = ledge_step
    assert tr.status is Status.OK
    assert check_step_target(robot, st, 0, target, ledge) == (Status.OK, "")
    # the wheel against the 0.5 m face: the wheel's disc (radius 0.25 m) reaches past x = 3 m
    r = robot.leg.wheel_radius
    wall = np.array([3.0 - 0.6 * r, 0.0, 0.0])
    status, why = check_step_target(robot, st, 0, wall, ledge)
    assert status is Status.COLLISION and "terrain" in why
    assert not plan_step(robot, st, 0, wall, ledge).status.success
    # out of reach: a clear refusal, and plan_step refuses it too
    far = np.array([6.5, 0.0, 0.5])
    status, why = check_step_target(robot, st, 0, far, ledge)
    assert status is Status.UNREACHABLE
    assert plan_step(robot, st, 0, far, ledge).status is Status.UNREACHABLE


def test_check_step_target_agrees_with_plan_step_for_a_foot_in_the_air(robot, flat, nominal):
    """A foot a roll left in the air: the move planner's search-free check and the C-space
    planner agree, 0.45 m up (a further lift-off line) and 0.85 m up (no reach for one: the
    swing starts where the foot is), so the move planner does not propose steps the C-space
    planner then refuses."""
    from athlete_opt.trajectory import check_step_target

    target = nominal.feet[0] + np.array([0.4, 0.0, 0.0])
    for up, ok in ((0.45, True), (0.85, True)):
        q = nominal.q.copy()
        q[robot.q_indices(0)] = robot.leg_ik(0, nominal.chassis, nominal.feet[0] + [0, 0, up])
        contacts = nominal.contacts.copy()
        contacts[0] = False
        lifted = robot.stance_from_q(q, contacts=contacts)
        status, why = check_step_target(robot, lifted, 0, target, flat)
        tr = plan_step(robot, lifted, 0, target, flat)
        assert (status is Status.OK) is ok, why
        assert tr.status.success is ok, tr.message
        if ok:
            np.testing.assert_allclose(tr.q[0], q, atol=1e-6)
            assert np.linalg.norm(robot.foot_position(tr.q[-1], 0) - target) < 0.01


def test_stance_check_reports_and_never_skips_silently(robot, flat, nominal):
    from athlete_opt.trajectory.step import stance_torque_check

    # six feet on flat ground hold the nominal stance well within the torque limits
    status, ratio, _ = stance_torque_check(robot, nominal, None, flat)
    assert status is Status.OK and 0.0 < ratio < 1.0
    # the same stance on ground 0.5 m higher: the feet "in contact" are inside it, which the
    # contact-force QP refuses (surface_tol 0.2 m): a failed check, not a skipped one
    raised = ao.Terrain.flat(size=(20.0, 20.0), resolution=0.05, height=0.5)
    status, _, note = stance_torque_check(robot, nominal, None, raised)
    assert status is Status.INFEASIBLE and "refused" in note
    assert stance_torque_check(robot, nominal, False, flat)[0] is None  # disabled on request
    with pytest.raises(InvalidInput, match="Stance"):  # a wrong argument surfaces
        stance_torque_check(robot, "not a stance", None, flat)
