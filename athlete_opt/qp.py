"""QP backends by name: solve a ``qpsolvers.Problem``, reporting a :class:`Status`.

Every QP of :mod:`athlete_opt.stability` and :mod:`athlete_opt.footholds` goes through
:func:`solve_qp_problem` (``ao.stability.qp`` is an alias of this module): it checks the
backend name (never falls back to another backend),
applies our default tolerances for that backend, silences the backends' own warnings, turns a
backend exception into ``Status.SOLVER_ERROR`` and a failed solve into ``INFEASIBLE`` or
``ITERATION_LIMIT`` (never ``None``), and checks the returned point against the constraints.

Default settings per backend (override with ``settings=``):

============  =====================================================================
``proxqp``    ``eps_abs=1e-9, eps_rel=0`` (its own default, 1e-3, is far too loose);
              ``primal_infeasibility_solving=False`` and, when that solve says "primal
              infeasible", a second one with ``primal_infeasibility_solving=True`` and
              ``max_iter=30`` whose closest feasible point is accepted if it satisfies the
              constraints: measured here, proxqp 0.8 declares some feasible foothold and
              contact-force QPs primal infeasible after a few iterations, and with that mode
              always on it took 81 s to report an infeasible 3-variable shift QP (margin
              10 m); ``max_iter=1000`` outer iterations; ``check_duality_gap=True`` with a
              1e-9 gap tolerance: the default stopping test (primal and dual residuals only)
              left foothold and shift optima ~1e-5 m off the active-set backends' answers
``osqp``      ``eps_abs=1e-9, eps_rel=0, polishing=True, max_iter=50000``
``daqp``      library defaults (active set: exact up to rounding)
``clarabel``  library defaults (interior point, gap tolerance 1e-8)
============  =====================================================================

proxqp started at daqp's optimum (:data:`SEED_PROXQP`, issue 14): without a warm start or
settings of the caller, a proxqp solve first asks daqp (active set, exact up to rounding) for
the optimum and its multipliers and hands them to proxqp as its initial guess, without
proxqp's preconditioner (measured: the Ruiz equilibration is ~110 us of a contact-force QP of
19 variables, and a cold proxqp solve 650-830 us in 7-12 iterations). proxqp then runs its own
stopping test (primal, dual residuals and duality gap at 1e-9) on that point, typically in one
iteration, so the answer is proxqp's: measured within 1e-10 of the cold proxqp answer on the
contact-force QPs. When daqp reports no optimum, or the started solve does not end SOLVED, the
cold proxqp call runs as before (so every failure status comes from the cold path and is
confirmed by :func:`confirm_failure`).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import qpsolvers
from qpsolvers import Problem, Solution

from athlete_opt.errors import UnknownName

try:  # optional backends with a direct fast path
    import daqp
except ImportError:  # pragma: no cover - daqp is a dependency
    daqp = None
try:
    from proxsuite import proxqp
except ImportError:  # pragma: no cover - proxsuite is a dependency
    proxqp = None
from athlete_opt.status import Status

__all__ = [
    "DEFAULT_SETTINGS",
    "QPOutcome",
    "check_solver",
    "confirm_failure",
    "confirmed",
    "constraint_violation",
    "solve_qp_problem",
    "StackedWarmStart",
    "solve_stacked",
]

#: Tolerances passed to each backend unless overridden.
DEFAULT_SETTINGS: dict[str, dict[str, Any]] = {
    "proxqp": {
        "eps_abs": 1e-9,
        "eps_rel": 0.0,
        "max_iter": 1000,
        "primal_infeasibility_solving": False,
        "check_duality_gap": True,
        "eps_duality_gap_abs": 1e-9,
        "eps_duality_gap_rel": 0.0,
    },
    "osqp": {"eps_abs": 1e-9, "eps_rel": 0.0, "polishing": True, "max_iter": 50000},
    "daqp": {},
    "clarabel": {},
}


#: Start proxqp at daqp's optimum (multipliers included) when no warm start is given: see the
#: module notes. False: every proxqp solve starts cold (its own initial guess).
SEED_PROXQP = True

#: proxqp's second look after a "primal infeasible": the closest feasible point, 30 iterations.
_PROXQP_RETRY = {"primal_infeasibility_solving": True, "max_iter": 30}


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
    G, A = problem.G, problem.A
    # the maxima on plain floats (numpy's reductions of short vectors cost more)
    if G is not None and G.shape[0]:
        v = max(v, max((G @ x - problem.h).tolist()))
    if A is not None and A.shape[0]:
        v = max(v, max(map(abs, (A @ x - problem.b).tolist())))
    if problem.lb is not None:
        v = max(v, max((problem.lb - x).tolist()))
    if problem.ub is not None:
        v = max(v, max((x - problem.ub).tolist()))
    return float(v)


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
    elif solver == "daqp" and "exitflag" in extras:
        text = {-1: "infeasible", -2: "cycling", -3: "unbounded", -4: "iteration limit"}.get(
            extras["exitflag"], f"exit flag {extras['exitflag']}"
        )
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


_MATRICES = ("P", "G", "A")


def _dense(problem: Problem) -> tuple:
    """``P, q, G, h, A, b, lb, ub`` as float arrays (None where absent)."""
    out = []
    for name in ("P", "q", "G", "h", "A", "b", "lb", "ub"):
        v = getattr(problem, name)
        if v is not None:
            if type(v) is not np.ndarray or v.dtype != np.float64:
                if hasattr(v, "toarray"):
                    v = v.toarray()
                v = np.asarray(v, dtype=float)
            if name in _MATRICES:
                if v.ndim == 1:
                    v = v.reshape(1, -1)
            elif v.ndim != 1:
                v = v.reshape(-1)
        out.append(v)
    return tuple(out)


def _solve_daqp(problem: Problem, initvals: np.ndarray | None, kw: dict[str, Any]) -> Solution:
    """``qpsolvers``' daqp call without its conversions (same arguments, same answer)."""
    H, f, G, h, A, b, lb, ub = _dense(problem)
    n = f.size
    meq = A.shape[0] if A is not None else 0
    mineq = G.shape[0] if G is not None else 0
    ms = ub.size if ub is not None else (lb.size if lb is not None else 0)
    mtot = ms + mineq + meq
    if not ms and mineq and meq:  # the usual case: the same arrays, from cached parts
        x, obj, exitflag, info = daqp.solve(
            H,
            f,
            np.vstack([G, A]),  # C-contiguous
            np.concatenate([h, b]),
            _lower("daqp", mtot),
            _sense(mtot, mineq),
            primal_start=initvals,
            **kw,
        )
        return _daqp_solution(problem, x, obj, exitflag, info, ms, mineq)
    bupper = np.empty(mtot)
    blower = np.full(mtot, -1e30)
    if ms:
        bupper[:ms] = ub if ub is not None else 1e30
        if lb is not None:
            blower[:ms] = lb
    if mineq:
        bupper[ms : ms + mineq] = h
    if meq:
        bupper[ms + mineq :] = b
    if mineq and meq:
        a_tot = np.vstack([G, A])
    elif mineq:
        a_tot = G
    elif meq:
        a_tot = A
    else:
        a_tot = np.zeros((0, n))
    sense = np.zeros(mtot, dtype=np.intc)
    sense[ms + mineq :] = 5
    x, obj, exitflag, info = daqp.solve(
        H, f, np.ascontiguousarray(a_tot), bupper, blower, sense, primal_start=initvals, **kw
    )
    return _daqp_solution(problem, x, obj, exitflag, info, ms, mineq)


def _daqp_solution(
    problem: Problem | None,
    x: np.ndarray,
    obj: float,
    exitflag: int,
    info: dict,
    ms: int,
    mineq: int,
) -> Solution:
    """The ``qpsolvers.Solution`` of a daqp call (``ms`` box rows, then ``mineq`` one-sided)."""
    sol = Solution(problem)
    sol.found = exitflag > 0
    sol.extras = {"exitflag": int(exitflag)}
    if exitflag > 0:
        lam = info["lam"]
        sol.x, sol.obj = x, obj
        sol.z_box, sol.z, sol.y = lam[:ms], lam[ms : ms + mineq], lam[ms + mineq :]
    return sol


def _daqp_seed(
    P: np.ndarray,
    q: np.ndarray,
    M: np.ndarray,
    upper: np.ndarray,
    lower: np.ndarray,
    n_ineq: int,
    dual: np.ndarray | None = None,
) -> dict[str, np.ndarray] | None:
    """The daqp optimum of ``lower <= M[:n_ineq] x <= upper``, ``M[n_ineq:] x = upper[n_ineq:]``.

    As proxqp's starting point: ``{"x", "y", "z"}`` (the multipliers in proxqp's sign
    convention, which is daqp's), or None when daqp does not report a finite optimum (the
    caller then solves cold).
    """
    if daqp is None or not SEED_PROXQP:
        return None
    m = upper.shape[0]
    try:
        x, _obj, exitflag, info = daqp.solve(
            P if P.flags.writeable else P.copy(),
            q if q.flags.writeable else q.copy(),
            M if M.flags.c_contiguous else np.ascontiguousarray(M),
            upper,
            lower,
            _sense(m, n_ineq),
            primal_start=None,
            dual_start=dual,
        )
    except Exception:  # noqa: BLE001 - no seed: the cold solve reports the backend's error
        return None
    if exitflag <= 0 or not all(map(math.isfinite, x.tolist())):
        return None
    lam = info["lam"]
    return {"x": x, "y": lam[n_ineq:], "z": lam[:n_ineq], "lam": lam}


def _proxqp_seeded(
    P: np.ndarray,
    q: np.ndarray,
    A: np.ndarray | None,
    b: np.ndarray | None,
    C: np.ndarray | None,
    lo: np.ndarray | None,
    u: np.ndarray | None,
    kw: dict[str, Any],
) -> Any:
    """A proxqp solve started at the daqp optimum (module notes); None if not clean."""
    if C is None or C.shape[0] == 0:
        return None
    n_ineq = C.shape[0]
    if A is None or A.shape[0] == 0:
        M, upper, lower = np.ascontiguousarray(C), u, np.maximum(lo, -1e30)
    else:
        M = np.vstack((C, A))
        upper = np.concatenate((u, b))
        lower = np.concatenate((np.maximum(lo, -1e30), b))
    seed = _daqp_seed(P, q, M, upper, lower, n_ineq)
    if seed is None:
        return None
    del seed["lam"]
    if A is None:
        del seed["y"]
    try:
        res = proxqp.dense.solve(
            P, q, A, b, C, lo, u, verbose=False, compute_preconditioner=False, **seed, **kw
        )
    except Exception:  # noqa: BLE001 - the cold solve reports the backend's error
        return None
    if res.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
        return None
    return res


def _solve_proxqp(
    problem: Problem, initvals: np.ndarray | None, kw: dict[str, Any], seed: bool = False
) -> Solution:
    """``qpsolvers``' dense proxqp call without its conversions (same arguments and answer).

    With ``seed`` (no ``initvals``, default settings and :data:`SEED_PROXQP`) proxqp starts from
    daqp's optimum (:func:`_proxqp_seeded`); if that solve is not clean the cold call runs.
    """
    P, q, G, h, A, b, lb, ub = _dense(problem)
    n = q.shape[0]
    if lb is None and ub is None:
        C, u = G, h
        lo = np.full(h.shape, -np.inf) if h is not None else None
    else:
        lo_box = lb if lb is not None else np.full(n, -np.inf)
        hi_box = ub if ub is not None else np.full(n, np.inf)
        if G is None:
            C, u, lo = np.eye(n), hi_box, lo_box
        else:
            C = np.vstack((G, np.eye(n)))
            u = np.concatenate((h, hi_box))
            lo = np.concatenate((np.full(h.shape, -np.inf), lo_box))
    res = None
    if initvals is not None:
        kw = {**kw, "x": initvals}
    elif seed:
        res = _proxqp_seeded(P, q, A, b, C, lo, u, kw)
    if res is None:
        res = proxqp.dense.solve(P, q, A, b, C, lo, u, verbose=False, **kw)
    sol = Solution(problem)
    sol.extras = {"info": res.info}
    sol.found = res.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
    sol.x, sol.y = res.x, res.y
    if lb is not None or ub is not None:
        sol.z, sol.z_box = res.z[:-n], res.z[-n:]
    else:
        sol.z = res.z
    return sol


#: Settings of a backend without defaults (never mutated).
_NO_SETTINGS: dict[str, Any] = {}

#: Backends called directly (qpsolvers' conversions cost more than these small QPs).
_DIRECT: dict[str, Any] = {}
if daqp is not None:
    _DIRECT["daqp"] = _solve_daqp
if proxqp is not None:
    _DIRECT["proxqp"] = _solve_proxqp
#: Direct backends known to be installed (others go through check_solver on every call).
_CHECKED = frozenset(s for s in _DIRECT if s in qpsolvers.available_solvers)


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
    if solver not in _CHECKED:
        check_solver(solver)
    kw = DEFAULT_SETTINGS.get(solver, _NO_SETTINGS)
    if settings:
        kw = {**kw, **settings}
    t0 = time.perf_counter()
    try:
        if solver == "proxqp" and proxqp is not None:
            sol = _solve_proxqp(problem, initvals, kw, seed=not settings)
        elif (direct := _DIRECT.get(solver)) is not None:
            sol = direct(problem, initvals, kw)
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(problem, solver=solver, initvals=initvals, **kw)
    except Exception as exc:  # backends raise many types; re-raised as our status
        dt = time.perf_counter() - t0
        sol = Solution(problem)
        sol.found = False
        return QPOutcome(sol, Status.SOLVER_ERROR, f"{solver} failed: {exc}", dt, np.inf)
    if (
        not sol.found
        and solver == "proxqp"
        and (info := (sol.extras or {}).get("info")) is not None
        and "PRIMAL_INFEASIBLE" in str(info.status)
        and "primal_infeasibility_solving" not in (settings or {})
    ):
        # proxqp declares some feasible QPs infeasible: look again for the closest feasible
        # point, on a short budget (that mode is slow on truly infeasible problems)
        try:
            sol = _solve_proxqp(problem, initvals, {**kw, **_PROXQP_RETRY})
        except Exception:  # pragma: no cover - the first solve went through
            pass
    dt = time.perf_counter() - t0
    if not sol.found and solver == "proxqp" and _closest_is_feasible(problem, sol, feasibility_tol):
        sol.found = True  # feasible after all (see the module notes)
    if not sol.found or sol.x is None or not np.isfinite(sol.x).all():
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


#: Lower bounds of ``n`` one-sided rows (private: never handed out; the backends do not write).
_NEG_INF: dict[tuple[str, int], np.ndarray] = {}


def _lower(kind: str, n: int) -> np.ndarray:
    hit = _NEG_INF.get((kind, n))
    if hit is None:
        hit = np.full(n, -1e30 if kind == "daqp" else -np.inf)
        _NEG_INF[(kind, n)] = hit
    return hit


_SENSE: dict[tuple[int, int], np.ndarray] = {}


def _sense(m: int, n_ineq: int) -> np.ndarray:
    """Constraint types for daqp: ``n_ineq`` one-sided rows, then equalities (a fresh copy)."""
    hit = _SENSE.get((m, n_ineq))
    if hit is None:
        hit = np.zeros(m, dtype=np.intc)
        hit[n_ineq:] = 5
        _SENSE[(m, n_ineq)] = hit
    return hit.copy()


class StackedWarmStart:
    """Warm starts of :func:`solve_stacked` for loops: daqp's last multipliers per QP shape.

    A solver object passes one to :func:`solve_stacked`: each solve of a shape ``(rows,
    variables, inequality rows)`` already seen starts daqp from the multipliers of the last
    one (its initial active set: measured on the contact-force QPs of one foothold solve, 1-7
    iterations instead of 57-65, 28 instead of 65 us); proxqp is then started at that optimum
    as in the cold path (:data:`SEED_PROXQP`). The answer is the backend's optimum as cold
    (daqp: exact up to rounding, measured within 5e-10 of the cold solve).

    Attributes:
        solves: stacked solves made with it; ``warm``: of them, how many had a warm start.
    """

    def __init__(self) -> None:
        self._by_shape: dict[tuple[int, int, int], np.ndarray] = {}
        self.solves = 0
        self.warm = 0

    def dual_start(self, key: tuple[int, int, int]) -> np.ndarray | None:
        """A copy of the last multipliers of shape ``key`` (None if none yet)."""
        lam = self._by_shape.get(key)
        self.solves += 1
        if lam is None:
            return None
        self.warm += 1
        return lam.copy()

    def keep(self, key: tuple[int, int, int], lam: np.ndarray) -> None:
        """Remember the multipliers ``lam`` of a clean solve of shape ``key``."""
        self._by_shape[key] = np.array(lam, dtype=float)


def solve_stacked(
    solver: str,
    P: np.ndarray,
    q: np.ndarray,
    M: np.ndarray,
    bound: np.ndarray,
    n_ineq: int,
    feasibility_tol: float = 1e-6,
    warm: StackedWarmStart | None = None,
) -> Solution | None:
    """A QP built internally, solved by a direct daqp / proxqp call when that succeeds cleanly.

    The problem is ``min 1/2 x'Px + q'x  s.t.  M[:n_ineq] x <= bound[:n_ineq],
    M[n_ineq:] x = bound[n_ineq:]`` with float C-contiguous arrays (no conversion, no check).
    The backend gets exactly the arguments :func:`solve_qp_problem` would pass it for the
    ``qpsolvers.Problem`` of these blocks (same default settings), so the answer is the same.
    ``warm``: daqp starts from the multipliers of the last solve of this shape (see
    :class:`StackedWarmStart`); proxqp is started at that daqp optimum.

    Returns:
        The solution (``problem`` unset: the caller builds it if it keeps one) when the backend
        reports solved with a finite point within ``feasibility_tol`` of the constraints; None
        otherwise (any failure, or a backend without a direct call): the caller then solves
        the ``Problem`` with :func:`solve_qp_problem`, which handles every failure mode.
    """
    m = bound.shape[0]
    key = (m, q.shape[0], n_ineq)
    dual = warm.dual_start(key) if warm is not None else None
    try:
        if solver == "daqp" and daqp is not None:
            # daqp reads but does not write its buffers (which must be writable)
            x, obj, exitflag, info = daqp.solve(
                P if P.flags.writeable else P.copy(),
                q if q.flags.writeable else q.copy(),
                M,
                bound,
                _lower("daqp", m),
                _sense(m, n_ineq),
                primal_start=None,
                dual_start=dual,
            )
            if exitflag <= 0 and dual is not None:  # a bad warm start: cold once more
                x, obj, exitflag, info = daqp.solve(
                    P.copy(), q.copy(), M, bound, _lower("daqp", m), _sense(m, n_ineq)
                )
            if exitflag <= 0:
                return None
            sol = _daqp_solution(None, x, obj, exitflag, info, 0, n_ineq)
            lam = info["lam"]
        elif solver == "proxqp" and proxqp is not None:
            args = (
                P,
                q,
                M[n_ineq:],
                bound[n_ineq:],
                M[:n_ineq],
                _lower("proxqp", n_ineq),
                bound[:n_ineq],
            )
            res = None
            seed = _daqp_seed(P, q, M, bound, _lower("daqp", m), n_ineq, dual)
            if seed is not None:  # started at daqp's optimum: see the module notes
                res = proxqp.dense.solve(
                    *args,
                    verbose=False,
                    compute_preconditioner=False,
                    x=seed["x"],
                    y=seed["y"],
                    z=seed["z"],
                    **DEFAULT_SETTINGS["proxqp"],
                )
                if res.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
                    res = None
            if res is None:
                res = proxqp.dense.solve(*args, verbose=False, **DEFAULT_SETTINGS["proxqp"])
            if res.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
                return None
            sol = Solution(None)
            sol.extras = {"info": res.info}
            sol.x, sol.y, sol.z = res.x, res.y, res.z
            x = res.x
            lam = None if seed is None else seed["lam"]
        else:
            return None
    except Exception:  # noqa: BLE001 - the caller's full path reports the backend's error
        return None
    sol.found = True
    # on plain floats: a numpy reduction of these short vectors costs more than the list
    if not all(map(math.isfinite, x.tolist())):
        return None
    r = M @ x
    r -= bound
    rl = r.tolist()
    viol = max(rl[:n_ineq]) if n_ineq else 0.0
    if m > n_ineq:
        viol = max(viol, max(map(abs, rl[n_ineq:])))
    if viol > feasibility_tol:
        return None
    if warm is not None and lam is not None:
        warm.keep(key, lam)
    return sol


def referee(solver: str) -> str | None:
    """The second backend that confirms ``solver``'s failures (None if none is installed).

    ``daqp`` (active set: exact, deterministic) for every backend but itself; for daqp,
    ``clarabel`` (interior point: a robust infeasibility certificate), else ``proxqp``.
    """
    for other in ("daqp", "clarabel", "proxqp"):
        if other != solver and other in qpsolvers.available_solvers:
            return other
    return None  # pragma: no cover - daqp and proxqp are dependencies


def confirm_failure(problem: Problem, solver: str, outcome: QPOutcome) -> QPOutcome:
    """A failure of ``solver`` on ``problem`` re-solved by :func:`referee` (an OK passes).

    A status such as INFEASIBLE must not depend on one backend's convergence (measured:
    osqp and proxqp declare some feasible contact-force QPs infeasible). If the referee solves
    the problem its outcome is returned (its solution, the message naming both); if it fails
    too, its status stands (it is deterministic) with both messages.

    Returns:
        A :class:`QPOutcome` whose ``solve_time`` includes both solves.
    """
    if outcome.status is Status.OK:
        return outcome
    other = referee(solver)
    if other is None:  # pragma: no cover - see referee
        return outcome
    ref = solve_qp_problem(problem, other)
    ref.solve_time += outcome.solve_time
    if ref.status is Status.OK:
        ref.message = ""
        return ref
    ref.message = f"{outcome.message}; confirmed by {other}: {ref.message}"
    return ref


def confirmed(
    solver: str, qp: Callable[[Problem], QPOutcome] | None = None
) -> Callable[[Problem], QPOutcome]:
    """A QP callable whose failures :func:`confirm_failure` re-checks with the referee.

    It solves with ``qp`` (default: :func:`solve_qp_problem` with ``solver``).
    """
    solve = qp if qp is not None else (lambda prob: solve_qp_problem(prob, solver))
    return lambda prob: confirm_failure(prob, solver, solve(prob))
