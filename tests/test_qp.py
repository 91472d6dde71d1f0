"""ao.qp: backends by name, the direct fast paths and the referee that confirms failures.

Independent checks: the direct daqp / proxqp calls against qpsolvers' own wrappers of the
same backends and against clarabel; optimality by the KKT conditions computed here.
"""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers
from qpsolvers import Problem

import athlete_opt as ao
from athlete_opt.errors import UnknownName
from athlete_opt.qp import QPOutcome, confirm_failure, referee, solve_qp_problem
from athlete_opt.status import Status

pytestmark = pytest.mark.filterwarnings("ignore:Converted matrix")
DIRECT = [s for s in ("daqp", "proxqp") if s in qpsolvers.available_solvers]


def random_qp(seed: int, box: bool = True, eq: bool = True) -> Problem:
    rng = np.random.default_rng(seed)
    n = 6
    m = rng.normal(size=(n, n))
    P = m @ m.T + 0.5 * np.eye(n)
    q = rng.normal(size=n)
    G = rng.normal(size=(8, n))
    h = rng.uniform(0.5, 1.5, 8)  # x = 0 is strictly feasible for G x <= h
    A = rng.normal(size=(2, n)) if eq else None
    b = np.zeros(2) if eq else None
    lb = -np.ones(n) if box else None
    ub = np.ones(n) if box else None
    return Problem(P, q, G, h, A, b, lb, ub)


def kkt_residual(prob: Problem, x: np.ndarray, tol: float = 1e-6) -> float:
    """Stationarity ``|grad + C' lam|`` with ``lam`` fitted on the constraints active at ``x``."""
    grad = prob.P @ x + prob.q
    rows = [prob.A] if prob.A is not None else []
    act = prob.G @ x - prob.h > -tol
    rows.append(prob.G[act])
    if prob.lb is not None:
        rows.append(-np.eye(len(x))[x - prob.lb < tol])
        rows.append(np.eye(len(x))[prob.ub - x < tol])
    C = np.vstack(rows)
    lam, *_ = np.linalg.lstsq(C.T, -grad, rcond=None)
    return float(np.linalg.norm(grad + C.T @ lam))


@pytest.mark.parametrize("solver", DIRECT)
@pytest.mark.parametrize("seed", range(6))
def test_direct_backends_equal_qpsolvers_and_satisfy_kkt(solver, seed):
    for box, eq in ((True, True), (False, True), (True, False), (False, False)):
        prob = random_qp(seed, box, eq)
        out = solve_qp_problem(prob, solver)
        assert out.status is Status.OK and out.solution.found
        ref = qpsolvers.solve_problem(prob, solver="clarabel")
        assert np.allclose(out.solution.x, ref.x, atol=1e-6)
        assert kkt_residual(prob, out.solution.x) < 1e-6
        assert out.violation <= 1e-6


@pytest.mark.parametrize("solver", DIRECT + ["osqp"])
def test_an_infeasible_qp_is_infeasible_on_every_backend(solver):
    prob = random_qp(0, box=True, eq=False)
    prob.h = -10.0 * np.ones_like(prob.h)  # G x <= -10 with |x| <= 1: no point
    prob.G = np.ones_like(prob.G)
    out = confirm_failure(prob, solver, solve_qp_problem(prob, solver))
    assert out.status is Status.INFEASIBLE


def test_referee_solves_a_problem_the_first_backend_gave_up_on():
    prob = random_qp(3)
    false_failure = QPOutcome(qpsolvers.Solution(prob), Status.INFEASIBLE, "gave up", 0.0)
    out = confirm_failure(prob, "proxqp", false_failure)
    assert out.status is Status.OK
    assert kkt_residual(prob, out.solution.x) < 1e-6
    assert referee("proxqp") == "daqp" and referee("daqp") in ("clarabel", "proxqp")


def test_stability_qp_is_an_alias_and_names_are_checked():
    assert ao.stability.qp.solve_qp_problem is ao.qp.solve_qp_problem
    with pytest.raises(UnknownName, match="daqp"):
        solve_qp_problem(random_qp(0), "gurobi-not-here")


@pytest.mark.parametrize("solver", DIRECT)
@pytest.mark.parametrize("seed", range(4))
def test_stacked_solve_is_the_problem_solve_and_leaves_its_inputs(solver, seed):
    from athlete_opt.qp import solve_stacked

    prob = random_qp(seed, box=False, eq=True)
    M = np.vstack([prob.G, prob.A])
    bound = np.concatenate([prob.h, prob.b])
    before = [a.copy() for a in (prob.P, prob.q, M, bound)]
    sol = solve_stacked(solver, prob.P, prob.q, M, bound, prob.G.shape[0])
    assert sol is not None and sol.found
    ref = qpsolvers.solve_problem(prob, solver="clarabel")
    assert np.allclose(sol.x, ref.x, atol=1e-6)
    assert kkt_residual(prob, sol.x) < 1e-6
    for a, b in zip(before, (prob.P, prob.q, M, bound), strict=True):
        assert np.array_equal(a, b)  # the backend read its buffers only
    # an infeasible stack is not solved here (the caller's full path reports why)
    bad, M_bad = bound.copy(), M.copy()
    M_bad[:2] = 0.0
    M_bad[0, 0], M_bad[1, 0] = 1.0, -1.0  # x0 <= -1 and x0 >= 1
    bad[:2] = -1.0
    assert solve_stacked(solver, prob.P, prob.q, M_bad, bad, prob.G.shape[0]) is None
