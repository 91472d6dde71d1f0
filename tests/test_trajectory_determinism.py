"""The C-space layer is deterministic (counted OMPL budgets, not clocks) and validates its inputs.

A swing over a rock that the straight joint-space segment cannot make, so OMPL has to search:
the same seed gives the same path whatever else the machine does, a budget of a few checks runs
out the same way every time, and malformed settings raise typed errors naming what to change.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

import athlete_opt as ao
from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.status import Status
from athlete_opt.trajectory import get_checker, plan_seed, plan_step

ROCK = [(2.9, 0.0, 0.25, 0.2)]
TARGET = np.array([3.3, 0.0, 0.0])


@pytest.fixture(scope="module")
def rock():
    return ao.Terrain.boulders(density=0.0, rocks=ROCK, size=(12.0, 12.0))


@pytest.fixture(scope="module")
def rock_stance(robot, rock):
    return robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)


def _busy(stop: threading.Event) -> None:
    x = 0
    while not stop.is_set():  # competes for the GIL with OMPL's Python validity checker
        x = (x * 31 + 7) % 1_000_003


def test_seed_is_the_same_under_load(robot, rock, rock_stance):
    checker = get_checker(robot, rock)
    quiet = plan_seed(robot, rock_stance, 0, TARGET, checker, lift_height=0.1, seed=11)
    assert quiet.success and not quiet.direct
    stop = threading.Event()
    workers = [threading.Thread(target=_busy, args=(stop,)) for _ in range(2)]
    for w in workers:
        w.start()
    try:
        loaded = plan_seed(robot, rock_stance, 0, TARGET, checker, lift_height=0.1, seed=11)
    finally:
        stop.set()
        for w in workers:
            w.join()
    np.testing.assert_array_equal(quiet.q, loaded.q)
    assert quiet.n_swing_states == loaded.n_swing_states


def test_a_small_budget_runs_out_the_same_way(robot, rock, rock_stance):
    checker = get_checker(robot, rock)
    runs = [
        plan_seed(robot, rock_stance, 0, TARGET, checker, lift_height=0.1, seed=3, budget=1)
        for _ in range(2)
    ]
    for sp in runs:
        assert sp.status is Status.ITERATION_LIMIT
        assert "budget of 1 checks" in sp.message
    assert runs[0].message == runs[1].message
    tr = plan_step(robot, rock_stance, 0, TARGET, rock, lift_height=0.1, planner_budget=1)
    assert tr.status is Status.ITERATION_LIMIT
    assert tr.attempts == 4 and "planner_budget" in tr.message


def test_an_optional_time_limit_still_works(robot, rock, rock_stance):
    checker = get_checker(robot, rock)
    sp = plan_seed(robot, rock_stance, 0, TARGET, checker, lift_height=0.1, seed=11, time_limit=5.0)
    assert sp.success


def test_validation(robot, rock, rock_stance):
    st, t = rock_stance, TARGET
    for knots in (0, 3, 2.5, True):
        with pytest.raises(InvalidInput, match="knots"):
            plan_step(robot, st, 0, t, rock, knots=knots)
    with pytest.raises(UnknownName, match="margin"):  # the message lists the valid options
        plan_step(robot, st, 0, t, rock, smooth_options={"duraton_weight": 1.0})
    with pytest.raises(InvalidInput, match="margin"):
        plan_step(robot, st, 0, t, rock, smooth_options={"margin": -0.1})
    with pytest.raises(InvalidInput, match="acc_limit"):
        plan_step(robot, st, 0, t, rock, smooth_options={"acc_limit": "fast"})
    with pytest.raises(InvalidInput, match="smooth_options"):
        plan_step(robot, st, 0, t, rock, smooth_options=[("margin", 0.1)])
    with pytest.raises(InvalidInput, match="budget"):
        plan_step(robot, st, 0, t, rock, planner_budget=0)
    with pytest.raises(InvalidInput, match="time limit"):
        plan_step(robot, st, 0, t, rock, planner_time=-1.0)
    with pytest.raises(InvalidInput, match="samples_per_interval"):
        plan_step(robot, st, 0, t, rock, samples_per_interval=0)
    checker = get_checker(robot, rock)
    with pytest.raises(InvalidInput, match="budget"):
        plan_seed(robot, st, 0, t, checker, budget=1.5)


def test_compiled_blocks_equal_the_virtual_machine(robot, rock, monkeypatch):
    # the NLP's Jacobian and Hessian blocks compiled to machine code give the very numbers of
    # CasADi's virtual machine, so compiling changes the speed, never a trajectory
    from athlete_opt.trajectory.kinematics import base_matrix, leg_kinematics
    from athlete_opt.trajectory.smooth import _solver_options
    from athlete_opt.trajectory.solver import StepSolver, clearance_points, terrain_window

    kin, pts = leg_kinematics(robot, 0), clearance_points(robot, 0)
    opts = _solver_options("ipopt", 200, None)
    fast = StepSolver(kin, pts, 16, "ipopt", opts, torques=False)
    if not fast.compiled:
        pytest.skip(f"no compiled blocks here: {fast.compile_note}")
    monkeypatch.setenv("ATHLETE_OPT_COMPILE", "0")
    slow = StepSolver(kin, pts, 16, "ipopt", opts, torques=False)
    assert not slow.compiled
    tw = terrain_window(rock, (1.5, 4.0, -1.2, 1.2))
    rng = np.random.default_rng(1)
    stance = robot.nominal_stance(ao.Pose2(0.0, 0.0, 0.0), rock)
    q0 = stance.q[robot.q_indices(0)]
    base = base_matrix(stance.chassis)
    p = fast.parameters(base, np.tile(q0, (17, 1)), np.ones(6), 1e-2, 1.0, tw)
    lam = rng.normal(size=fast.layout.n_g)
    for _ in range(3):
        w = np.zeros(fast.layout.n_w)
        for k in range(17):
            q = q0 + rng.uniform(-0.3, 0.3, 6)
            w[fast.layout.x(k)] = np.concatenate([q, rng.normal(size=6), [2.0]])
        for k in range(16):
            w[fast.layout.u(k)] = rng.normal(size=6)
        out = []
        for sv in (fast, slow):
            sv._terrain.window = tw
            jac = sv.solver.get_function("nlp_jac_g")(w, p)[1]
            hess = sv.solver.get_function("nlp_hess_l")(w, p, 1.0, lam)
            sv._terrain.window = None
            out.append((jac.full(), hess.full()))
        np.testing.assert_array_equal(out[0][0], out[1][0])
        np.testing.assert_array_equal(out[0][1], out[1][1])


def test_compiled_terrain_lookup_is_the_bspline(rock, monkeypatch):
    # the compiled look-up of the NLP's terrain (ipopt's callback) against the B-spline summed
    # here term by term from the window's control points, and against the numpy path
    from athlete_opt.trajectory import spline_kernel
    from athlete_opt.trajectory.solver import WINDOW, terrain_window

    tw = terrain_window(rock, (2.0, 4.0, -1.0, 1.0))
    if spline_kernel.spline_kernel() is None:
        pytest.skip("no C compiler here: the numpy path is the only one")
    rng = np.random.default_rng(5)
    x0, x1, y0, y1 = tw.bounds
    pts = np.column_stack([rng.uniform(x0, x1, 300), rng.uniform(y0, y1, 300)])
    fast = tw.height_slope(pts.T)

    def basis(u):
        return (
            np.array(
                [(1 - u) ** 3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1, u**3]
            )
            / 6
        )

    h = 1e-6
    for k in range(0, 300, 37):
        s = (pts[k] - np.asarray(tw.origin)) / tw.cell
        i, j = (int(np.floor(c)) for c in s)
        ctrl = tw.table[16 * (i + (WINDOW - 1) * j) :][:16].reshape(4, 4)  # [b, a]

        def z(u, v, ctrl=ctrl):
            return float(basis(v) @ ctrl @ basis(u))

        u, v = s[0] - i, s[1] - j
        assert fast[0, k] == pytest.approx(z(u, v), abs=1e-12)
        assert fast[1, k] == pytest.approx(
            (z(u + h, v) - z(u - h, v)) / (2 * h * tw.cell), abs=1e-6
        )
        assert fast[2, k] == pytest.approx(
            (z(u, v + h) - z(u, v - h)) / (2 * h * tw.cell), abs=1e-6
        )
    monkeypatch.setattr(spline_kernel, "_KERNEL", [None])  # the numpy path
    np.testing.assert_allclose(tw.height_slope(pts.T), fast, rtol=0, atol=1e-13)


def test_solver_without_free_rows_solves_the_same_nlp(robot, rock, rock_stance):
    # ipopt gets only the rows with a finite bound; the full NLP (every row, most of them
    # unconstrained) must reach the same optimum
    from athlete_opt.trajectory import get_checker, plan_seed
    from athlete_opt.trajectory.smooth import build_step_nlp, solve_step_nlp

    sp = plan_seed(robot, rock_stance, 0, TARGET, get_checker(robot, rock), lift_height=0.1)
    nlp = build_step_nlp(robot, rock_stance, 0, sp, rock)
    free = ~(np.isfinite(nlp.lbg) | np.isfinite(nlp.ubg))
    assert free.sum() > 0.3 * len(free)  # what the reduced solver leaves out
    sm = solve_step_nlp(nlp)
    assert sm.success
    full = nlp.problem
    full._terrain.window = nlp.terrain
    try:
        sol = full.solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg, p=nlp.p)
        assert full.solver.stats()["success"]
        g = np.asarray(full.solver.get_function("nlp_g")(sol["x"], nlp.p)).ravel()
    finally:
        full._terrain.window = None
    np.testing.assert_allclose(np.asarray(sol["x"]).ravel(), sm.w, rtol=0, atol=1e-5)
    # and the reduced solution satisfies every bounded row of the full NLP
    full._terrain.window = nlp.terrain
    try:
        g_red = np.asarray(full.solver.get_function("nlp_g")(sm.w, nlp.p)).ravel()
    finally:
        full._terrain.window = None
    assert np.all(g_red >= nlp.lbg - 1e-6) and np.all(g_red <= nlp.ubg + 1e-6)
    assert np.all(g >= nlp.lbg - 1e-6)
