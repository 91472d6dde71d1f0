"""Warm-started solves for loops: a held proxsuite QP and the solver objects that use it.

:class:`HeldQP` keeps one ``proxsuite.proxqp.dense.QP`` of fixed size: the first solve calls
``init``, later ones ``update`` with the new matrices and warm-start from the previous result
(``InitialGuess.WARM_START_WITH_PREVIOUS_RESULT``; passing ``x, y, z`` to ``solve`` with box
constraints raises a size mismatch in proxsuite 0.8). Pitfall measured on proxsuite 0.8.0: after
``update`` of the constraint data (``C``, ``u``) a warm-started solve returns the *previous*
point after 0 iterations, because the default stopping test (primal and dual residuals) is
met by the old multipliers; only the duality-gap test (``check_duality_gap=True``) catches the
violated complementarity, so it is switched on here. Problems with fewer inequality rows are
padded with inactive rows ``0 x <= 1``; a problem with more rows re-creates the QP bigger.

:class:`FootholdSolver` and :class:`ShiftSolver` bind a robot, a terrain and defaults and
keep what carries over between calls:

- daqp / proxqp: the region and contact-force QPs take the cold call's direct path, with daqp
  started from the multipliers of the last QP of the same shape
  (:class:`~athlete_opt.qp.StackedWarmStart`: 1-7 active-set iterations instead of 57-65 on
  the contact-force QPs) and proxqp started at that optimum; measured, a held proxsuite QP
  was slower than that start (~470 vs ~130 us per region QP, ~180 vs ~150 us per shift QP),
  so the held QP serves the other uses of :class:`HeldQP`; the shift QP of the daqp solver
  keeps the previous primal solution as its start;
- other backends: qpsolvers with the previous primal solution as ``initvals``;
- a :class:`~athlete_opt.footholds.problem.StanceMemo` of what depends only on the stance
  object and the settings: the swing check of a leg (lifted stance, its margin and contact
  forces) and the shift's linearization and ground under the chassis, so a stance solved
  again (for another direction, margin or ``p``) does not repeat them.

Answers equal the functional API's within the solver tolerance.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from proxsuite import proxqp
from qpsolvers import Problem, Solution

from athlete_opt.errors import InvalidInput
from athlete_opt.footholds.foothold import FootholdResult, solve_foothold
from athlete_opt.footholds.foothold import _solve_problem as _solve_foothold_problem
from athlete_opt.footholds.problem import FootholdProblem, ShiftProblem, StanceMemo
from athlete_opt.footholds.regions import RegionMap, acceptable_regions
from athlete_opt.footholds.shift import ShiftResult, solve_shift
from athlete_opt.footholds.shift import _solve_problem as _solve_shift_problem
from athlete_opt.qp import (
    QPOutcome,
    StackedWarmStart,
    check_solver,
    confirm_failure,
    constraint_violation,
    solve_qp_problem,
)
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

__all__ = ["FootholdSolver", "HeldQP", "ShiftSolver"]

_INF = 1e20


class HeldQP:
    """A ``proxqp.dense.QP`` reused across problems of the same shape (warm-started).

    Args:
        n: number of variables.
        n_eq: number of equality rows.
        n_in: inequality rows to allocate (problems may have fewer; more re-creates the QP).
        box: whether the problems have ``lb``/``ub``.
        eps_abs: absolute tolerance.
        max_iter: outer iteration budget.

    Attributes:
        solves: number of solves; ``inits``: of them, how many (re)initialized the QP.
    """

    def __init__(
        self,
        n: int,
        n_eq: int,
        n_in: int,
        box: bool = False,
        eps_abs: float = 1e-9,
        max_iter: int = 100,
    ) -> None:
        if n < 1 or n_eq < 0 or n_in < 0:
            raise InvalidInput(f"bad QP sizes n={n}, n_eq={n_eq}, n_in={n_in}")
        self.n, self.n_eq, self.n_in, self.box = int(n), int(n_eq), int(n_in), bool(box)
        self.eps_abs, self.max_iter = float(eps_abs), int(max_iter)
        self.solves = 0
        self.inits = 0
        self._qp: Any = None

    def _create(self) -> None:
        qp = proxqp.dense.QP(self.n, self.n_eq, self.n_in, self.box)
        s = qp.settings
        s.eps_abs = self.eps_abs
        s.eps_rel = 0.0
        s.max_iter = self.max_iter
        s.verbose = False
        # see athlete_opt.qp: proxqp declares some feasible QPs infeasible without this mode;
        # with it an infeasible QP is slow, so max_iter is 100 (not 1000) here
        s.primal_infeasibility_solving = True
        # Without the duality-gap test a warm start after update() of the constraints returns
        # the previous point in 0 iterations: the old multipliers still satisfy stationarity
        # and the primal residual is 0, only complementarity is violated (measured, 0.8.0).
        s.check_duality_gap = True
        s.eps_duality_gap_abs = self.eps_abs
        s.eps_duality_gap_rel = 0.0
        s.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        self._qp = qp

    def solve(self, problem: Problem, feasibility_tol: float = 1e-6) -> QPOutcome:
        """Solve ``problem`` warm-started from the previous solve.

        Returns:
            A :class:`~athlete_opt.stability.QPOutcome` like
            :func:`~athlete_opt.stability.solve_qp_problem`'s.

        Raises:
            InvalidInput: the problem's number of variables, of equality rows, or its box
                constraints do not match this QP.
        """
        P, q = np.asarray(problem.P, dtype=float), np.asarray(problem.q, dtype=float)
        n = q.shape[0]
        A = problem.A if problem.A is not None else np.zeros((0, n))
        b = problem.b if problem.b is not None else np.zeros(0)
        G = problem.G if problem.G is not None else np.zeros((0, n))
        h = problem.h if problem.h is not None else np.zeros(0)
        has_box = problem.lb is not None or problem.ub is not None
        if n != self.n or A.shape[0] != self.n_eq or has_box != self.box:
            raise InvalidInput(
                f"HeldQP of (n={self.n}, n_eq={self.n_eq}, box={self.box}) cannot solve a problem "
                f"with n={n}, n_eq={A.shape[0]}, box={has_box}"
            )
        m = G.shape[0]
        t0 = time.perf_counter()
        if m > self.n_in or self._qp is None:
            self.n_in = max(self.n_in, m)
            self._create()
            fresh = True
        else:
            fresh = False
        C = np.zeros((self.n_in, n))
        C[:m] = G
        u = np.ones(self.n_in)
        u[:m] = h
        lo = np.full(self.n_in, -_INF)
        kw: dict[str, Any] = {}
        if self.box:
            kw["l_box"] = np.full(n, -_INF) if problem.lb is None else np.asarray(problem.lb, float)
            kw["u_box"] = np.full(n, _INF) if problem.ub is None else np.asarray(problem.ub, float)
        qp = self._qp
        try:
            if fresh:
                qp.init(P, q, A if self.n_eq else None, b if self.n_eq else None, C, lo, u, **kw)
                self.inits += 1
            else:
                qp.update(
                    H=P,
                    g=q,
                    A=A if self.n_eq else None,
                    b=b if self.n_eq else None,
                    C=C,
                    l=lo,
                    u=u,
                    update_preconditioner=False,
                    **kw,
                )
            qp.solve()
        except Exception as exc:  # proxsuite raises ValueError / RuntimeError on bad data
            sol = Solution(problem)
            sol.found = False
            return QPOutcome(
                sol,
                Status.SOLVER_ERROR,
                f"proxqp (held) failed: {exc}",
                time.perf_counter() - t0,
                np.inf,
            )
        dt = time.perf_counter() - t0
        self.solves += 1
        res = qp.results
        sol = Solution(problem)
        sol.x = np.array(res.x)
        sol.y = np.array(res.y)
        z = np.array(res.z)
        sol.z = z[:m]
        if self.box:
            sol.z_box = z[self.n_in :]
        sol.extras = {"info": res.info}
        status = res.info.status
        finite = bool(np.all(np.isfinite(sol.x)))
        viol = constraint_violation(problem, sol.x) if finite else np.inf
        solved = status == proxqp.QPSolverOutput.PROXQP_SOLVED or (
            status == proxqp.QPSolverOutput.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE
            and viol <= feasibility_tol
        )
        if solved and viol <= feasibility_tol:
            sol.found = True
            return QPOutcome(sol, Status.OK, "", dt, viol)
        sol.found = False
        # a bad warm start must not poison the next solve
        self._qp = None
        if status == proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED:
            return QPOutcome(sol, Status.ITERATION_LIMIT, f"proxqp (held): {status}", dt, viol)
        if solved:
            return QPOutcome(
                sol,
                Status.SOLVER_ERROR,
                f"proxqp (held) returned a point violating a constraint by {viol:.3g}",
                dt,
                viol,
            )
        return QPOutcome(
            sol, Status.INFEASIBLE, f"proxqp (held) found no feasible point ({status})", dt, viol
        )


def _defaults(func: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    """Keyword defaults of ``func`` for ``keys`` (one source of truth: the functional API)."""
    params = inspect.signature(func).parameters
    return {k: params[k].default for k in keys}


class _Backend:
    """QP backend of a solver object: a held proxsuite QP or qpsolvers with initvals."""

    def __init__(self, solver: str, n: int, n_eq: int, n_in: int, box: bool) -> None:
        self.solver = check_solver(solver)
        self.held = HeldQP(n, n_eq, n_in, box) if solver == "proxqp" else None
        self._last: np.ndarray | None = None

    def raw(self, problem: Problem) -> QPOutcome:
        """One solve, warm-started (failures are confirmed by the caller)."""
        if self.held is not None:
            return self.held.solve(problem)
        init = (
            self._last if self._last is not None and self._last.shape == problem.q.shape else None
        )
        out = solve_qp_problem(problem, self.solver, initvals=init)
        if out.status is Status.OK:
            self._last = np.asarray(out.solution.x, dtype=float).copy()
        return out

    def __call__(self, problem: Problem) -> QPOutcome:
        return confirm_failure(problem, self.solver, self.raw(problem))


class _ForceBackend:
    """Contact-force QPs of a solver object: one warm-started backend per problem shape.

    The min-max QP's size depends only on the number of feet in contact (and the facets), so
    the swing stances (five feet) and the stances after touch-down (six) each keep one held
    proxsuite QP (or, for the other backends, the previous primal solution as a warm start).
    daqp and proxqp use :class:`_StackedForces` instead.
    """

    def __init__(self, solver: str) -> None:
        self.solver = check_solver(solver)
        self._by_shape: dict[tuple[int, int, int], _Backend] = {}

    def __call__(self, problem: Problem) -> QPOutcome:
        """One solve, warm-started from the last problem of the same shape (unconfirmed)."""
        n, n_eq, n_in = problem.q.shape[0], problem.A.shape[0], problem.G.shape[0]
        key = (n, n_eq, n_in)
        backend = self._by_shape.get(key)
        if backend is None:
            backend = self._by_shape[key] = _Backend(self.solver, n, n_eq, n_in, False)
        return backend.raw(problem)


class _Bound:
    """The keyword defaults a solver object applies, read once from the functional API."""

    def __init__(self, func: Any, keys: tuple[str, ...], defaults: dict[str, Any]) -> None:
        bad = sorted(set(defaults) - set(keys))
        if bad:
            raise InvalidInput(f"unknown options {bad}; valid: {list(keys)}")
        self.keys = keys
        self.kw = _defaults(func, keys)
        self.kw.update(defaults)

    def merged(self, overrides: dict[str, Any]) -> dict[str, Any]:
        """The defaults with ``overrides`` applied (checked against the valid names)."""
        bad = sorted(set(overrides) - set(self.keys))
        if bad:
            raise InvalidInput(f"unknown options {bad}; valid: {list(self.keys)}")
        kw = dict(self.kw)
        kw.update(overrides)
        return kw


class FootholdSolver:
    """:func:`solve_foothold` on one terrain with held, warm-started QPs (for loops).

    Args:
        robot: the robot model.
        terrain: the terrain.
        solver: backend (``"proxqp"``: a held proxsuite QP; others: qpsolvers with initvals).
        regions: a :class:`RegionMap` of ``terrain`` (default: the cached one).
        **defaults: default keyword arguments of :func:`solve_foothold` (``p``, ``margin``,
            ``swing_margin``, ...).

    Example::

        fs = ao.footholds.FootholdSolver(robot, ledge)
        for stance in stances:
            fh = fs.solve(stance, leg=0, direction=(1.0, 0.0))
    """

    _KEYS = (
        "p",
        "margin",
        "swing_margin",
        "lift_height",
        "min_progress",
        "pull",
        "mu",
        "check_torque",
        "reach_margin",
        "force_solver",
        "max_torque",
    )

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain,
        solver: str = "proxqp",
        regions: RegionMap | None = None,
        **defaults: Any,
    ) -> None:
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        self._bound = _Bound(solve_foothold, self._KEYS, defaults)
        self.robot = robot
        self.terrain = terrain
        self.regions = acceptable_regions(terrain) if regions is None else regions
        self.backend = _Backend(solver, 3, 1, 48, False)
        #: daqp / proxqp: the region QPs on the direct path, daqp warm-started per QP shape
        #: (measured: a held proxsuite QP took ~470 us per region QP, the started proxqp ~130)
        self._regions_warm = StackedWarmStart() if solver in _STACKED_FORCES else None
        #: swing checks per stance object and settings (a stance solved again, for another
        #: direction, margin or ``p``, is not lifted and force-checked again)
        self.memo = StanceMemo()
        #: a validated problem per set of overrides: the settings are checked once
        self._problems: dict[tuple, FootholdProblem | ShiftProblem] = {}
        self.defaults = defaults
        self._forces: dict[str, _ForceBackend | _StackedForces] = {}

    def solve(
        self,
        stance: Stance,
        leg: int | str,
        direction: Any,
        **overrides: Any,
    ) -> FootholdResult:
        """Same as :func:`solve_foothold` (with this object's robot, terrain and defaults)."""
        t_start = time.perf_counter()
        kw = self._bound.merged(overrides)
        fs = kw.pop("force_solver") or self.backend.solver
        problem = _settled(
            self._problems,
            overrides,
            lambda: FootholdProblem(
                self.robot, stance, leg, self.terrain, direction, regions=self.regions, **kw
            ),
            stance,
            leg,
            direction,
        )
        check_solver(fs)
        return _solve_foothold_problem(
            problem,
            self.backend.solver,
            fs,
            self._regions_warm if self._regions_warm is not None else self.backend.raw,
            _force_backend(self._forces, fs),
            self.memo,
            t_start,
        )


class ShiftSolver:
    """:func:`solve_shift` on one terrain with a held, warm-started QP (for loops).

    Args:
        robot: the robot model.
        terrain: the terrain.
        solver: backend (``"proxqp"``: a held proxsuite QP; others: qpsolvers with initvals).
        **defaults: default keyword arguments of :func:`solve_shift`.
    """

    _KEYS = (
        "margin",
        "lift_height",
        "clearance",
        "max_shift",
        "max_dz",
        "trust_dz",
        "pull",
        "pull_z",
        "reach_margin",
        "mu",
        "check_torque",
        "max_iter",
        "force_solver",
        "max_torque",
    )

    def __init__(
        self, robot: AthleteModel, terrain: Terrain, solver: str = "proxqp", **defaults: Any
    ) -> None:
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        self._bound = _Bound(solve_shift, self._KEYS, defaults)
        self.robot = robot
        self.terrain = terrain
        self.backend = _Backend(solver, 3, 0, 160, True)
        # proxqp: the cold call's start at the daqp optimum beats the held proxsuite QP on the
        # shift QPs (measured ~150 vs ~180 us); the other backends keep their warm start
        self._qp = None if solver == "proxqp" else self.backend.raw
        #: linearizations and the ground under the chassis per stance object and settings
        self.memo = StanceMemo()
        #: a validated problem per set of overrides: the settings are checked once
        self._problems: dict[tuple, FootholdProblem | ShiftProblem] = {}
        self.defaults = defaults
        self._forces: dict[str, _ForceBackend | _StackedForces] = {}

    def solve(
        self, stance: Stance, lift_leg: int | str, direction: Any = None, **overrides: Any
    ) -> ShiftResult:
        """Same as :func:`solve_shift` (with this object's robot, terrain and defaults)."""
        t_start = time.perf_counter()
        kw = self._bound.merged(overrides)
        fs = kw.pop("force_solver") or self.backend.solver
        problem = _settled(
            self._problems,
            overrides,
            lambda: ShiftProblem(self.robot, stance, lift_leg, self.terrain, direction, **kw),
            stance,
            lift_leg,
            direction,
        )
        check_solver(fs)
        return _solve_shift_problem(
            problem,
            self.backend.solver,
            fs,
            self._qp,
            _force_backend(self._forces, fs),
            self.memo,
            t_start,
        )


#: At most this many override sets keep a validated problem per solver object.
_SETTLED_SIZE = 16


def _settled(
    held: dict[tuple, Any],
    overrides: dict[str, Any],
    build: Callable[[], Any],
    stance: Stance,
    leg: int | str,
    direction: Any,
) -> Any:
    """The problem of ``stance`` with the settings of ``overrides``, validated once per set.

    The first call with a set of overrides builds (and fully validates) the problem; later
    calls take its settings and check only the stance, leg and direction
    (:meth:`FootholdProblem.with_stance` / :meth:`ShiftProblem.with_stance`: the same problem).
    Overrides that cannot be keys (a friction array) are validated every time.
    """
    try:
        # the type too: True == 1 as a key, but only 1 is a valid number
        key = tuple((k, type(v), v) for k, v in sorted(overrides.items()))
        hit = held.get(key)
    except TypeError:  # an unhashable override (a (6,) friction array)
        return build()
    if hit is None:
        hit = build()
        if len(held) < _SETTLED_SIZE:
            held[key] = hit
        return hit
    return hit.with_stance(stance, leg, direction)


class _StackedForces(StackedWarmStart):
    """Contact-force QPs of a solver object on daqp / proxqp: the cold direct path, warm.

    daqp starts from the multipliers of the last QP of the same shape (five feet in contact
    for the swing stances, six after touch-down), proxqp from that daqp optimum
    (:class:`~athlete_opt.qp.StackedWarmStart`): the cold call's fast path with fewer active-set
    iterations, the same answers.
    """

    def __init__(self, solver: str) -> None:
        super().__init__()
        self.solver = check_solver(solver)


#: Backends whose contact-force QPs a solver object warm-starts on the direct path.
_STACKED_FORCES = frozenset(("daqp", "proxqp"))


def _force_backend(
    held: dict[str, _ForceBackend | _StackedForces], solver: str
) -> _ForceBackend | _StackedForces:
    """The warm-started contact-force backend ``solver`` of a solver object (made once)."""
    hit = held.get(solver)
    if hit is None:
        kind = _StackedForces if solver in _STACKED_FORCES else _ForceBackend
        hit = held[solver] = kind(solver)
    return hit
