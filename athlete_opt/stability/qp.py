"""Solve a ``qpsolvers.Problem`` with a backend chosen by name, reporting a :class:`Status`.

Every QP of :mod:`athlete_opt.stability` and :mod:`athlete_opt.footholds` goes through
:func:`solve_qp_problem`: it checks the backend name (never falls back to another backend),
applies our default tolerances for that backend, silences the backends' own warnings, turns a
backend exception into ``Status.SOLVER_ERROR`` and a failed solve into ``INFEASIBLE`` or
``ITERATION_LIMIT`` (never ``None``), and checks the returned point against the constraints.

Default settings per backend (override with ``settings=``):

============  =====================================================================
``proxqp``    ``eps_abs=1e-9, eps_rel=0`` (its own default, 1e-3, is far too loose) and
              ``primal_infeasibility_solving=True``: measured here, proxqp 0.8 declares some
              feasible contact-force QPs primal infeasible after 5 iterations; in this mode
              it returns the closest feasible point instead, which we accept when it
              satisfies the constraints (so a feasible problem is solved, an infeasible one
              still reported infeasible); ``max_iter=1000`` outer iterations (in that mode an
              infeasible 15-variable problem took 7.8 million inner iterations, 115 s, with
              ``max_iter=20000``, and 37 ms with 1000); ``check_duality_gap=True`` with a
              1e-9 gap tolerance: the default stopping test (primal and dual residuals only)
              left foothold and shift optima ~1e-5 m off the active-set backends' answers
``osqp``      ``eps_abs=1e-9, eps_rel=0, polishing=True, max_iter=50000``
``daqp``      library defaults (active set: exact up to rounding)
``clarabel``  library defaults (interior point, gap tolerance 1e-8)
============  =====================================================================
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers
from qpsolvers import Problem, Solution

from athlete_opt.errors import UnknownName
from athlete_opt.status import Status

__all__ = [
    "DEFAULT_SETTINGS",
    "QPOutcome",
    "check_solver",
    "constraint_violation",
    "solve_qp_problem",
]

#: Tolerances passed to each backend unless overridden.
DEFAULT_SETTINGS: dict[str, dict[str, Any]] = {
    "proxqp": {
        "eps_abs": 1e-9,
        "eps_rel": 0.0,
        "max_iter": 1000,
        "primal_infeasibility_solving": True,
        "check_duality_gap": True,
        "eps_duality_gap_abs": 1e-9,
        "eps_duality_gap_rel": 0.0,
    },
    "osqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "polishing": True, "max_iter": 50000},
    "daqp": {},
    "clarabel": {},
}


@dataclass
class QPOutcome:
    """What one backend call gave.

    Attributes:
        solution: the ``qpsolvers.Solution`` (primal ``x``, duals ``y``, ``z``, ``z_box``);
            ``solution.found`` is False unless ``status`` is OK.
        status: ``OK``, ``INFEASIBLE``, ``ITERATION_LIMIT`` or ``SOLVER_ERROR``.
        message: empty when OK, else what the backend said.
        solve_time: wall time of the backend call [s].
        violation: largest constraint violation of ``solution.x`` (in the problem's units).
    """

    solution: Solution
    status: Status
    message: str
    solve_time: float
    violation: float = 0.0


def check_solver(solver: str) -> str:
    """Return ``solver`` if qpsolvers has that backend installed.

    Raises:
        UnknownName: not an installed backend; the message lists the installed ones.
    """
    if not isinstance(solver, str) or solver not in qpsolvers.available_solvers:
        raise UnknownName("solver", solver, sorted(qpsolvers.available_solvers))
    return solver


def constraint_violation(problem: Problem, x: np.ndarray) -> float:
    """Largest violation of ``problem``'s constraints at ``x``: ``max(Gx - h, |Ax - b|, box)``."""
    x = np.asarray(x, dtype=float)
    v = 0.0
    if problem.G is not None and problem.G.shape[0]:
        v = max(v, float(np.max(problem.G @ x - problem.h)))
    if problem.A is not None and problem.A.shape[0]:
        v = max(v, float(np.max(np.abs(problem.A @ x - problem.b))))
    if problem.lb is not None:
        v = max(v, float(np.max(problem.lb - x)))
    if problem.ub is not None:
        v = max(v, float(np.max(x - problem.ub)))
    return max(v, 0.0)


def _failure_status(solver: str, solution: Solution) -> tuple[Status, str]:
    """Map a backend's "not found" to ITERATION_LIMIT or INFEASIBLE, with its own words."""
    extras = solution.extras or {}
    text = ""
    if solver == "proxqp" and "info" in extras:
        text = str(extras["info"].status)
    elif solver == "osqp" and "info" in extras:
        text = str(extras["info"].status)
    elif solver == "clarabel" and "status" in extras:
        text = str(extras["status"])
    low = text.lower().replace("_", " ")
    if "iter" in low or "time" in low:
        return Status.ITERATION_LIMIT, f"{solver} stopped on its iteration budget ({text})"
    return Status.INFEASIBLE, f"{solver} found no feasible point" + (f" ({text})" if text else "")


def _closest_is_feasible(problem: Problem, sol: Solution, tol: float) -> bool:
    """Proxqp's SOLVED_CLOSEST_PRIMAL_FEASIBLE with a point that satisfies the constraints."""
    info = (sol.extras or {}).get("info")
    if info is None or "CLOSEST_PRIMAL_FEASIBLE" not in str(info.status):
        return False
    if sol.x is None or not np.all(np.isfinite(sol.x)):
        return False
    return constraint_violation(problem, sol.x) <= tol


def solve_qp_problem(
    problem: Problem,
    solver: str = "proxqp",
    initvals: np.ndarray | None = None,
    settings: dict[str, Any] | None = None,
    feasibility_tol: float = 1e-6,
) -> QPOutcome:
    """Solve ``problem`` with the backend ``solver`` (a name in ``qpsolvers.available_solvers``).

    Args:
        problem: the QP ``min 1/2 x'Px + q'x  s.t.  Gx <= h, Ax = b, lb <= x <= ub``.
        solver: backend name, passed straight to ``qpsolvers.solve_problem``.
        initvals: primal warm start (used by the backends that accept one).
        settings: backend settings, merged over :data:`DEFAULT_SETTINGS`.
        feasibility_tol: a "found" point violating a constraint by more than this (in the
            problem's units) is reported as ``SOLVER_ERROR``.

    Returns:
        A :class:`QPOutcome`; never raises for a failed solve.

    Raises:
        UnknownName: ``solver`` is not installed.
    """
    check_solver(solver)
    kw = dict(DEFAULT_SETTINGS.get(solver, {}))
    kw.update(settings or {})
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(problem, solver=solver, initvals=initvals, **kw)
    except Exception as exc:  # backends raise many types; re-raised as our status
        dt = time.perf_counter() - t0
        sol = Solution(problem)
        sol.found = False
        return QPOutcome(sol, Status.SOLVER_ERROR, f"{solver} failed: {exc}", dt, np.inf)
    dt = time.perf_counter() - t0
    if not sol.found and solver == "proxqp" and _closest_is_feasible(problem, sol, feasibility_tol):
        sol.found = True  # feasible after all (see the module notes)
    if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
        sol.found = False
        status, msg = _failure_status(solver, sol)
        return QPOutcome(sol, status, msg, dt, np.inf)
    viol = constraint_violation(problem, sol.x)
    if viol > feasibility_tol:
        sol.found = False
        return QPOutcome(
            sol,
            Status.SOLVER_ERROR,
            f"{solver} returned a point violating a constraint by {viol:.3g} (tolerance "
            f"{feasibility_tol:g}); try another backend or tighter settings",
            dt,
            viol,
        )
    return QPOutcome(sol, Status.OK, "", dt, viol)
