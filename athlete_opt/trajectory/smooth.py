r"""Smoothing a step: a CasADi trajectory optimization of the swing leg, started from the seed.

The swing leg (chassis and other legs fixed) is a double integrator on ``N`` equal intervals of
length ``h = T / N``, with state ``x_k = (q_k, v_k, T)`` (the duration ``T`` is carried as a
constant state so that the problem keeps the stage structure fatrop needs) and control
``u_k = a_k`` (piecewise-constant joint accelerations)::

    q_{k+1} = q_k + h v_k + h^2 a_k / 2,     v_{k+1} = v_k + h a_k

so the motion is piecewise quadratic and a cubic Hermite interpolation of the knots
``(q_k, v_k)`` (what the simulator does) reproduces it exactly.

.. math::

    \min_{q, v, a, T} \; \sum_{k<N} h \,\| a_k / \bar a \|^2 \;+\; w_T\, T
        \;+\; w_s \sum_k \| q_k - q^{seed}_k \|^2

subject to

* ``q_0 = q_start``, ``v_0 = 0``, ``q_N = q_target``, ``v_N = 0`` (fixed endpoints at rest),
  ``T`` within ``[0.25, 4]`` x the seed's timing;
* joint limits ``q_lo <= q_k <= q_hi``, ``|v_k| <= s_v v_max``, ``|a_k| <= a_max``;
* torques ``|RNEA(q, v, a_k)| <= s_tau tau_max`` at both ends of an interval (the CasADi RNEA of
  :class:`~athlete_opt.trajectory.kinematics.LegKinematics`, chassis fixed), on the intervals
  where the seed's torque ratio exceeds ``torque_screen`` (all of them if 0; ``plan_step``
  re-solves with all of them if the Pinocchio check of the result finds a torque over its
  limit);
* clearance ``z_p(q) - r_p - h(x_p(q), y_p(q)) >= m_kp`` at the knots and at the middle of
  every interval, for points ``p`` along the thigh, shin and fork axes (``r_p`` their capsule
  radii) and on the lower half of the wheel rim, where ``h`` is a bicubic B-spline on or above
  the terrain (:class:`~athlete_opt.trajectory.solver.TerrainWindow`, a window around the
  swing; a vertical gap). ``m_kp`` is ``margin``, relaxed to the
  seed's own clearance minus 1 cm where the seed is closer (lift-off, touch-down, spline
  overshoot), so that the start is feasible. The fork and wheel points are constrained at
  every knot but the vertical ones (the seed's vertical lines are checked every centimetre);
  thigh and shin points where the seed brings them within ``active_height`` of the highest
  terrain of the window, and anywhere the solution brings them closer than the margin
  (:func:`smooth_step` adds those and re-solves);
* vertical lift-off and touch-down: the foot's ``(x, y)`` equals the start contact point's on
  the first knots, until a knot where the foot must be at least ``vertical_height`` above the
  start (the knot where the seed is twice as high); mirrored at the touch-down.

``w_T`` trades duration against smoothness (the optimal ``T`` of a rest-to-rest motion grows
as ``w_T^{-1/4}``); the velocity limits usually bind first. Joint acceleration limits are not in
the URDF; ``acc_limit`` (default 1 rad/s^2) is an assumption of this layer.

The NLP is generated once per leg shape and reused by every step
(:mod:`~athlete_opt.trajectory.solver`: the terrain, the chassis, the seed and every bound are
numbers given to one ``casadi.nlpsol``); :func:`build_step_nlp` only computes those numbers
(about 20 ms), :func:`solve_step_nlp` runs the solver. Unconstrained rows get infinite
bounds (ipopt then solves without them: about 450 of a step's 800 rows, see
:meth:`~athlete_opt.trajectory.solver.StepSolver.solve`); the solver has torque rows only in its
variant for the steps that need them.

Solvers by name: ``"ipopt"`` (default; MUMPS without its matrix scalings,
``mu_strategy=monotone`` from ``mu_init=1e-3``, to ``tol=1e-4`` with the constraints to
``1e-6``, ``fast_step_computation`` (no residual check of its direct linear solves); the
exact Hessian of the cost, dynamics and kinematics with the terrain's slope: 8 to 10
iterations a step, against 20 to 28 with the limited-memory Hessian) or ``"fatrop"``
(``structure_detection='auto'``; it generates its own exact derivatives, through the terrain
look-up, so it is slower). Variables are stage by stage (``X0, U0, X1, ...``) and, within stage
``k``, the gap-closing constraint comes first (STACK_NOTES section 5). Both are silenced
(``print_level 0``, ``sb yes``, ``print_time False``). Override any solver option with
``solver_options={"ipopt": {...}}``.

Caveat (measured): fatrop 1.1.8 can loop forever inside its linear solver on some problems
(we saw it with a free duration and the torque constraints on every interval); ipopt has not.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from athlete_opt.errors import InvalidInput, OffMap, UnknownName
from athlete_opt.status import Status
from athlete_opt.trajectory.kinematics import LegKinematics, leg_kinematics
from athlete_opt.trajectory.seed import LIFT, TOUCH, SeedPath
from athlete_opt.trajectory.solver import (
    ClearancePoint,
    StepSolver,
    TerrainWindow,
    clearance_points,
    get_step_solver,
    leg_base,
    terrain_window,
)

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = [
    "SOLVERS",
    "ClearancePoint",
    "SmoothResult",
    "StepNLP",
    "build_step_nlp",
    "clearance_points",
    "clearance_violations",
    "seed_timing",
    "terrain_gap_function",
    "smooth_step",
    "solve_step_nlp",
]

#: NLP solvers selectable by name.
SOLVERS = ("fatrop", "ipopt")
#: Rows of a stage's foot block, before its clearance rows (see ``solver``).
_FOOT_ROWS = 3

_IPOPT_STATUS = {
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.TIMEOUT,
    "Maximum_WallTime_Exceeded": Status.TIMEOUT,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Restoration_Failed": Status.INFEASIBLE,
    "Solved_To_Acceptable_Level": Status.OK,
}


def terrain_gap_function(terrain_f: ca.Function) -> ca.Function:
    """``Function(p (3, 1)) -> z - h(x, y)``: height [m] of a point above the interpolant.

    ``h`` is the terrain interpolant; called on a ``(3, k)`` matrix it maps over the columns.

    This vertical gap is what the smoothing constrains. Next to a steep face (a ledge) it
    overstates the Euclidean clearance, so a trajectory may pass a corner closer than the
    margin; the dense coal verification still guarantees it is collision-free, and
    ``StepTrajectory.min_clearance`` reports the true distance. (A tangent-plane distance,
    dividing by ``sqrt(1 + |grad h|^2)``, made the NLP about 5x slower in our tests.)
    """
    p = ca.SX.sym("p", 3)
    z = terrain_f(p[:2])
    z = z[0] if isinstance(z, (tuple, list)) else z  # (z, dz/dx, dz/dy) from terrain_spline
    return ca.Function("terrain_gap", [p], [p[2] - z])


def seed_timing(robot: AthleteModel, leg: int, q: np.ndarray, speed: float = 0.5) -> np.ndarray:
    """Times ``(M,)`` [s] of the seed waypoints.

    Each segment runs at ``speed`` x the velocity limit of its slowest joint:
    ``dt = max_j |dq_j| / (speed v_max_j)``.
    """
    vmax = robot.velocity_limit[robot.v_indices(leg)]
    dq = np.abs(np.diff(q, axis=0))
    dt = np.maximum((dq / (speed * vmax)).max(axis=1), 1e-3)
    return np.concatenate([[0.0], np.cumsum(dt)])


@dataclass
class StepNLP:
    """The smoothing problem of one step, ready to solve (inspect it, re-solve it by hand).

    The generated solver (:class:`~athlete_opt.trajectory.solver.StepSolver`) is shared by
    every step of the same leg shape (on any terrain); this object holds the numbers of one
    step: ``problem.solve(x0, lbx, ubx, lbg, ubg, p, window=terrain)`` solves it (ipopt reads
    the terrain window through a callback, so ``p`` holds no terrain for it).

    Attributes:
        problem: the :class:`~athlete_opt.trajectory.solver.StepSolver`.
        knots: ``N``.
        solver: solver name.
        guess: initial guess ``{"q": (N+1, 6), "v": (N+1, 6), "a": (N, 6), "T": float}``.
        vertical: ``(N+1,)`` int: 1 where the foot xy is held at the start, 2 at the target.
        points: the :class:`ClearancePoint` list.
        margins: ``(N+1, P)`` clearance bounds [m] (``-inf`` = not constrained).
        window: ``(xmin, xmax, ymin, ymax)`` [m] of the terrain the seed's points sweep over.
        n_constraints: number of scalar constraints with a finite bound.
        build_time: time to set the numbers up (and to generate the solver, the first time) [s].
        terrain: the :class:`~athlete_opt.trajectory.solver.TerrainWindow` the solver sees.
        points_function: ``Function(q, base) -> (3, P)`` clearance point positions.
        torque_intervals: intervals with torque constraints.
        max_iter: the solver's iteration limit.
        base: ``(4, 4)`` placement of the leg's root frame given to the solver (see
            :func:`~athlete_opt.trajectory.solver.leg_base`).
        x0, lbx, ubx, lbg, ubg, p: the solver's inputs.
    """

    problem: StepSolver
    knots: int
    solver: str
    guess: dict[str, Any]
    vertical: np.ndarray
    points: list[ClearancePoint]
    margins: np.ndarray
    window: tuple[float, float, float, float]
    n_constraints: int
    build_time: float
    terrain: TerrainWindow | None = None
    points_function: Any = None
    torque_intervals: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    max_iter: int = 200
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    x0: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lbx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ubx: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lbg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ubg: np.ndarray = field(default_factory=lambda: np.zeros(0))
    p: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class SmoothResult:
    """Outcome of :func:`solve_step_nlp`.

    Attributes:
        status: OK, ITERATION_LIMIT, INFEASIBLE, TIMEOUT or SOLVER_ERROR.
        t: ``(N+1,)`` knot times [s].
        q: ``(N+1, 6)`` joint positions [rad].
        v: ``(N+1, 6)`` joint velocities [rad/s].
        a: ``(N, 6)`` joint accelerations on each interval [rad/s^2].
        duration: ``T`` [s].
        solver: solver name.
        return_status: the solver's own status string.
        iterations: solver iterations.
        build_time: NLP build time [s].
        solve_time: solver time [s].
        message: what happened.
        nlp: the :class:`StepNLP`.
        w: the solver's primal solution (all variables, stage by stage).
    """

    status: Status
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    v: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    a: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    duration: float = 0.0
    solver: str = "ipopt"
    return_status: str = ""
    iterations: int = 0
    build_time: float = 0.0
    solve_time: float = 0.0
    message: str = ""
    nlp: StepNLP | None = None
    w: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def success(self) -> bool:
        """True if :attr:`status` is OK."""
        return self.status.success


def _vertical_knots(
    seg: np.ndarray, foot: np.ndarray, p_s: np.ndarray, p_t: np.ndarray, height: float
) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the vertical lift-off (1) and touch-down (2), and the heights to reach.

    Lift-off: knots 1..m1 hold the foot's ``(x, y)`` at the start, ``m1`` the first knot where
    the seed is ``2 height`` above the start (or its last lift-off knot), where the foot must be
    at least ``height`` high (half the seed's height there, if less): the factor 2 leaves the
    optimizer free to time the lift (from rest) its own way. Touch-down mirrored.
    """
    n = len(seg) - 1
    vertical = np.zeros(n + 1, int)
    z_min = np.full(n + 1, -np.inf)
    lift = [k for k in range(1, n) if seg[k] <= LIFT + 1e-9]
    touch = [k for k in range(1, n) if seg[k] >= TOUCH - 1e-9]
    if lift:  # the seed is twice as high there: slack for the optimizer's own timing
        m1 = next((k for k in lift if foot[k, 2] - p_s[2] >= 2.0 * height), lift[-1])
        vertical[1 : m1 + 1] = 1
        z_min[m1] = p_s[2] + min(height, 0.5 * (foot[m1, 2] - p_s[2]))
    if touch:
        free = [k for k in touch if vertical[k] == 0]
        if free:
            m2 = next((k for k in reversed(free) if foot[k, 2] - p_t[2] >= 2.0 * height), free[0])
            vertical[m2:n] = 2
            z_min[m2] = p_t[2] + min(height, 0.5 * (foot[m2, 2] - p_t[2]))
    return vertical, z_min


def _swept_bounds(
    terrain: Terrain, xy: np.ndarray, pad: float
) -> tuple[float, float, float, float]:
    """Bounds of the points ``xy`` ``(k, 2)`` padded by ``pad`` [m].

    Raises:
        OffMap: a point is off the map.
    """
    xmin, xmax, ymin, ymax = terrain.bounds
    lo, hi = xy.min(0), xy.max(0)
    if lo[0] < xmin or lo[1] < ymin or hi[0] > xmax or hi[1] > ymax:
        raise OffMap(
            f"the swing leg leaves the terrain map (x {lo[0]:.2f}..{hi[0]:.2f} m, y "
            f"{lo[1]:.2f}..{hi[1]:.2f} m; the map spans x {xmin:.2f}..{xmax:.2f}, y "
            f"{ymin:.2f}..{ymax:.2f} m); extend the map"
        )
    return (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)


def _solver_options(
    solver: str, max_iter: int, solver_options: dict[str, Any] | None
) -> dict[str, Any]:
    extra = dict(solver_options or {})
    if solver == "ipopt":
        inner = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": int(max_iter),
            "mu_strategy": "monotone",
            "mu_init": 1e-3,
            "tol": 1e-4,
            "constr_viol_tol": 1e-6,
            "compl_inf_tol": 1e-4,
            # MUMPS' matrix scalings cost ~15% of a solve here and change nothing (1e-13)
            "mumps_permuting_scaling": 0,
            "mumps_scaling": 0,
            # no residual check of the (direct) linear solves: the same iterates to 1e-13
            "fast_step_computation": "yes",
        }
        inner.update(extra.pop("ipopt", {}))
        opts: dict[str, Any] = {"print_time": False, "ipopt": inner}
    else:
        inner = {"print_level": 0, "max_iter": int(max_iter)}
        inner.update(extra.pop("fatrop", {}))
        opts = {
            "print_time": False,
            "structure_detection": "auto",
            "debug": False,
            "fatrop": inner,
        }
    extra.pop("ipopt", None)
    extra.pop("fatrop", None)
    opts.update(extra)
    return opts


def build_step_nlp(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    seed: SeedPath,
    terrain: Terrain,
    knots: int = 16,
    solver: str = "ipopt",
    margin: float = 0.05,
    duration_weight: float = 1.0,
    seed_weight: float = 1e-2,
    acc_limit: float | np.ndarray = 1.0,
    velocity_scale: float = 0.95,
    effort_scale: float = 0.95,
    vertical_height: float = 0.15,
    active_height: float = 0.3,
    torque_screen: float = 0.7,
    midpoints: bool = True,
    max_iter: int = 200,
    solver_options: dict[str, Any] | None = None,
    kinematics: LegKinematics | None = None,
    duration: float | None = None,
    activate: np.ndarray | None = None,
) -> StepNLP:
    """Build the smoothing NLP of one step from its seed (see the module docstring).

    Args:
        robot: the robot.
        stance: the start stance (chassis and the other legs fixed).
        leg: the swing leg.
        seed: the :class:`~athlete_opt.trajectory.seed.SeedPath` (status OK).
        terrain: the terrain.
        knots: number of intervals ``N``.
        solver: ``"ipopt"`` or ``"fatrop"``.
        margin: clearance margin above the terrain interpolant [m].
        duration_weight: ``w_T`` [cost per s].
        seed_weight: ``w_s`` [1/rad^2].
        acc_limit: joint acceleration limit(s) [rad/s^2], scalar or ``(6,)``.
        velocity_scale: fraction ``s_v`` of the URDF velocity limits used.
        effort_scale: fraction ``s_tau`` of the URDF effort limits used.
        vertical_height: height [m] of the vertical lift-off / touch-down (at most the seed's
            vertical lines).
        active_height: the fork and wheel points are constrained at every knot (but where the
            vertical constraint holds); a thigh or shin point only where the seed brings it
            within this height [m] above the highest terrain point of the window (at the knot or
            a neighbour). :func:`smooth_step` adds any point the solution brings closer than
            the margin and re-solves.
        torque_screen: torque constraints are imposed on the intervals where the seed's torque
            ratio ``max |tau| / (s_tau tau_max)`` exceeds this (0: on every interval). The
            Hessian of the RNEA is most of the solve time and the swing leg's torques are
            mostly gravity, far from the limits; :func:`~athlete_opt.trajectory.plan_step`
            recomputes the torques with Pinocchio and re-solves with every interval
            constrained if a limit is exceeded.
        midpoints: also constrain the clearance at the middle of each interval.
        max_iter: solver iteration limit.
        solver_options: extra options: ``{"ipopt": {...}}`` / ``{"fatrop": {...}}`` go to the
            solver, other keys to the CasADi plugin.
        kinematics: a cached :class:`LegKinematics` of ``leg`` (reuses its functions).
        duration: fix ``T`` [s] instead of optimizing it.
        activate: ``(N+1, P)`` bool: (knot, point) clearance constraints to impose in any case.

    Returns:
        The :class:`StepNLP`.

    Raises:
        UnknownName: unknown solver.
        InvalidInput: the seed failed or is too short, or a setting is out of range.
    """
    t0 = time.perf_counter()
    if solver not in SOLVERS:
        raise UnknownName("solver", solver, SOLVERS)
    if not seed.success or len(seed.q) < 2:
        raise InvalidInput(f"the seed must be a successful path, got status {seed.status.value}")
    if isinstance(knots, bool) or not isinstance(knots, (int, np.integer)) or knots < 4:
        raise InvalidInput(f"knots must be an integer >= 4, got {knots!r}")
    n = int(knots)
    i = robot.leg_index(leg)
    kin = kinematics if kinematics is not None else leg_kinematics(robot, i)
    if kin.leg != i:
        raise InvalidInput(f"kinematics are of leg {kin.leg}, not of leg {i}")
    lo, hi = robot.leg_limits(i)
    iv = robot.v_indices(i)
    vmax = velocity_scale * robot.velocity_limit[iv]
    tmax = effort_scale * robot.effort_limit[iv]
    amax = np.broadcast_to(np.asarray(acc_limit, dtype=float), (6,)).copy()
    if np.any(amax <= 0) or np.any(vmax <= 0) or np.any(tmax <= 0):
        raise InvalidInput("acceleration, velocity and effort limits must be > 0")
    pts = clearance_points(robot, i)
    opts = _solver_options(solver, max_iter, solver_options)
    values, template = get_step_solver(robot, kin, pts, n, solver, opts, torques=False)
    base = leg_base(robot, kin, template, stance.chassis)

    # ---- initial guess: the seed, timed from the velocity limits, resampled on N intervals
    tau = seed_timing(robot, i, seed.q)
    t_seed = float(tau[-1])
    tk = np.linspace(0.0, t_seed, n + 1)
    q_init = np.stack([np.interp(tk, tau, seed.q[:, j]) for j in range(6)], axis=1)
    h0 = t_seed / n
    v_init = np.gradient(q_init, h0, axis=0)
    v_init[0] = v_init[-1] = 0.0
    v_init = np.clip(v_init, -vmax, vmax)
    a_init = np.clip(np.diff(v_init, axis=0) / h0, -amax, amax)
    seg = np.interp(tk, tau, seed.segment.astype(float))
    foot_init = np.stack([np.interp(tk, tau, seed.foot[:, j]) for j in range(3)], axis=1)
    p_s, p_t = seed.foot[0], seed.foot[-1]
    vertical, z_min = _vertical_knots(seg, foot_init, p_s, p_t, vertical_height)
    x_init = np.concatenate([q_init, v_init, np.full((n + 1, 1), t_seed)], axis=1)

    # ---- the terrain window around the seed's points, the seed's clearances and torques (the
    # solver's own path rows, numerically)
    npt = len(pts)
    pf = _points_function(template, clearance_points(robot, template.leg))
    # (3, P, N+1): point j at knot k in world[:, j, k]
    pf_map = _mapped(template, pf, n + 1)
    world = np.asarray(pf_map(q_init.T, base).full()).reshape(3, npt, n + 1, order="F")
    tw = terrain_window(terrain, _swept_bounds(terrain, world[:2].reshape(2, -1).T, 0.5))
    top = tw.top
    rows = values.values(x_init, a_init, base, tw)  # (rows, N)
    radius = np.array([p.radius for p in pts])
    seed_clear = np.full((n + 1, npt), np.inf)
    seed_clear[:n] = rows[_FOOT_ROWS : _FOOT_ROWS + npt].T
    seed_clear[n] = world[2, :, n] - tw.height(world[:2, :, n].T) - radius
    # height of each point over the highest ground of the window, at the knot and its
    # neighbours: a point far above every obstacle cannot reach one, one below may cut a corner
    over = world[2].T - radius[None, :] - top
    near = over.copy()
    near[1:] = np.minimum(near[1:], over[:-1])
    near[:-1] = np.minimum(near[:-1], over[1:])
    margins = np.full((n + 1, npt), -np.inf)
    force = np.zeros((n + 1, npt), bool) if activate is None else np.asarray(activate, bool)
    low = np.array([p.link in ("fork", "wheel") for p in pts])
    for k in range(1, n):
        on = (low | (near[k] < active_height) | force[k]) & ~(low & bool(vertical[k]))
        margins[k, on] = np.minimum(margin, seed_clear[k, on] - 0.01)
    margins_mid = np.minimum(margins[:-1], margins[1:])  # -inf next to an unconstrained knot
    tlim = np.concatenate([tmax, tmax])
    torque_rows = rows[_FOOT_ROWS + 2 * npt :]
    ratios = (np.abs(torque_rows) / tlim[:, None]).max(axis=0)
    torque_on = ratios >= torque_screen if torque_screen > 0 else np.ones(n, bool)
    problem = values
    if torque_on.any():
        problem, _ = get_step_solver(robot, kin, pts, n, solver, opts, torques=True)
    lay = problem.layout

    # ---- bounds
    lbx, ubx = np.empty(lay.n_w), np.empty(lay.n_w)
    t_lo, t_hi = (0.25 * t_seed, 4.0 * t_seed) if duration is None else (duration, duration)
    x_lo = np.concatenate([lo, -vmax, [t_lo]])
    x_hi = np.concatenate([hi, vmax, [t_hi]])
    for k in range(n + 1):
        lbx[lay.x(k)], ubx[lay.x(k)] = x_lo, x_hi
    for k in range(n):
        lbx[lay.u(k)], ubx[lay.u(k)] = -amax, amax
    for k, qe in ((0, seed.q[0]), (n, seed.q[-1])):  # fixed ends, at rest
        lbx[lay.x(k)][:12] = ubx[lay.x(k)][:12] = np.concatenate([qe, np.zeros(6)])
    lbg, ubg = np.full(lay.n_g, -np.inf), np.full(lay.n_g, np.inf)
    for k in range(n):
        r = lay.rows(k)
        lbg[r["dyn"]] = ubg[r["dyn"]] = 0.0
        if vertical[k]:
            fxy = p_s[:2] if vertical[k] == 1 else p_t[:2]
            lbg[r["foot"]] = np.append(fxy, z_min[k])
            ubg[r["foot"]][:2] = fxy
        lbg[r["knot"]] = margins[k]
        if midpoints:
            lbg[r["mid"]] = margins_mid[k]
        if torque_on[k]:  # (there are torque rows)
            lbg[r["torque"]], ubg[r["torque"]] = -tlim, tlim
    x0 = np.empty(lay.n_w)
    for k in range(n + 1):
        x0[lay.x(k)] = x_init[k]
    for k in range(n):
        x0[lay.u(k)] = a_init[k]
    x0 = np.clip(x0, lbx, ubx)
    p = problem.parameters(base, q_init, amax, seed_weight, duration_weight, tw)
    n_con = int(np.count_nonzero(np.isfinite(lbg) | np.isfinite(ubg)))
    return StepNLP(
        problem=problem,
        knots=n,
        solver=solver,
        guess={"q": q_init, "v": v_init, "a": a_init, "T": t_seed},
        vertical=vertical,
        points=pts,
        margins=margins,
        window=tw.bounds,
        n_constraints=n_con,
        build_time=time.perf_counter() - t0,
        terrain=tw,
        points_function=pf,
        base=np.asarray(base),
        torque_intervals=np.flatnonzero(torque_on),
        max_iter=int(max_iter),
        x0=x0,
        lbx=lbx,
        ubx=ubx,
        lbg=lbg,
        ubg=ubg,
        p=p,
    )


def clearance_violations(nlp: StepNLP, sm: SmoothResult, margin: float) -> np.ndarray:
    """``(N+1, P)`` bool: unconstrained (knot, point) pairs closer than ``margin``.

    The clearance above the NLP's terrain spline, at the knot or at the middle of the next
    interval, in the solution ``sm`` (the fork and wheel on vertical knots excluded).
    """
    n, npt = nlp.knots, len(nlp.points)
    x = np.concatenate([sm.q, sm.v, np.full((n + 1, 1), sm.duration)], axis=1)
    rows = nlp.problem.values(x, sm.a, nlp.base, nlp.terrain)
    knot = rows[_FOOT_ROWS : _FOOT_ROWS + npt].T  # (N, P)
    mid = rows[_FOOT_ROWS + npt : _FOOT_ROWS + 2 * npt].T
    low = np.array([p.link in ("fork", "wheel") for p in nlp.points])
    out = np.zeros((n + 1, npt), bool)
    free = ~np.isfinite(nlp.margins[1:n])
    free &= ~(low[None, :] & (nlp.vertical[1:n, None] > 0))
    out[1:n] = ((knot[1:] < margin) | (mid[1:] < margin)) & free
    return out


#: ``build_step_nlp`` arguments that ``plan_step`` sets itself (not ``smooth_options``).
_SET_BY_PLAN_STEP = ("robot", "stance", "leg", "seed", "terrain", "knots", "solver", "kinematics")


def smooth_option_names() -> tuple[str, ...]:
    """The keys ``plan_step(smooth_options=...)`` accepts, sorted.

    The keyword arguments of :func:`build_step_nlp` and :func:`smooth_step`.
    """
    import inspect

    names = set(inspect.signature(build_step_nlp).parameters) - set(_SET_BY_PLAN_STEP)
    names |= {"rounds"}
    return tuple(sorted(names))


def check_smooth_options(options: dict[str, Any] | None) -> dict[str, Any]:
    """A copy of ``options`` after checking its keys and its simple values.

    Raises:
        InvalidInput: not a dict, or a numeric option that is not finite (or not positive
            where it must be).
        UnknownName: a key that is not an option (the message lists the valid ones).
    """
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise InvalidInput(f"smooth_options must be a dict, got {type(options).__name__}")
    valid = smooth_option_names()
    for key in options:
        if key not in valid:
            raise UnknownName("smooth option", str(key), valid)
    out = dict(options)
    for key in _POSITIVE:
        if key in out and out[key] is not None:
            val = np.asarray(out[key], dtype=float) if _numeric(out[key]) else None
            if val is None or not np.all(np.isfinite(val)) or np.any(val <= 0):
                raise InvalidInput(f"smooth option {key} must be > 0, got {out[key]!r}")
    for key in _NON_NEGATIVE:
        if key in out and out[key] is not None:
            val = np.asarray(out[key], dtype=float) if _numeric(out[key]) else None
            if val is None or not np.all(np.isfinite(val)) or np.any(val < 0):
                raise InvalidInput(f"smooth option {key} must be >= 0, got {out[key]!r}")
    if "solver_options" in out and not isinstance(out["solver_options"] or {}, dict):
        raise InvalidInput("smooth option solver_options must be a dict")
    return out


_POSITIVE = ("acc_limit", "velocity_scale", "effort_scale", "max_iter", "duration")
_NON_NEGATIVE = (
    "margin",
    "duration_weight",
    "seed_weight",
    "vertical_height",
    "active_height",
    "torque_screen",
    "rounds",
)


def _numeric(x: Any) -> bool:
    try:
        np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return False
    return not isinstance(x, (str, bytes, bool))


def smooth_step(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    seed: SeedPath,
    terrain: Terrain,
    rounds: int = 2,
    **options: Any,
) -> SmoothResult:
    """Build and solve the NLP, adding clearance constraints the solution needs.

    If the solution brings an unconstrained point closer to the terrain than the margin, that
    point is constrained and the NLP re-solved from that solution (up to ``rounds`` more
    times; only bounds change, the generated solver is reused).

    ``options`` go to :func:`build_step_nlp`. Never raises on a solver failure.
    """
    margin = float(options.get("margin", 0.05))
    activate = options.pop("activate", None)
    build = solve = 0.0
    sm = None
    warm = None
    for _ in range(int(rounds) + 1):
        nlp = build_step_nlp(robot, stance, leg, seed, terrain, activate=activate, **options)
        if warm is not None:
            nlp.x0 = np.clip(warm, nlp.lbx, nlp.ubx)
        sm = solve_step_nlp(nlp)
        build += nlp.build_time
        solve += sm.solve_time
        if not sm.success:
            break
        bad = clearance_violations(nlp, sm, margin)
        if not bad.any():
            break
        activate = bad if activate is None else (activate | bad)
        warm = sm.w
    sm.build_time, sm.solve_time = build, solve
    return sm


def solve_step_nlp(nlp: StepNLP) -> SmoothResult:
    """Solve a :class:`StepNLP`; a solver failure is reported in ``status``, never raised."""
    t0 = time.perf_counter()
    raised = ""
    try:
        w, stats = nlp.problem.solve(
            nlp.x0, nlp.lbx, nlp.ubx, nlp.lbg, nlp.ubg, nlp.p, window=nlp.terrain
        )
    except RuntimeError as exc:
        text = str(exc).strip()
        raised = text.splitlines()[-1] if text else "solver failed"
        w, stats = np.array(nlp.x0, float), dict(nlp.problem.last_solver.stats())
    solve_time = time.perf_counter() - t0
    raw = stats.get("return_status", "")
    iters = int(stats.get("iter_count", 0) or 0)
    if bool(stats.get("success", False)) and not raised:
        status = Status.OK
    elif nlp.solver == "ipopt":
        status = _IPOPT_STATUS.get(str(raw), Status.SOLVER_ERROR)
        if status is Status.OK and raised:
            status = Status.SOLVER_ERROR
    else:
        status = Status.ITERATION_LIMIT if iters >= nlp.max_iter else Status.SOLVER_ERROR
    lay = nlp.problem.layout
    n = nlp.knots
    xs = np.array([w[lay.x(k)] for k in range(n + 1)])
    us = np.array([w[lay.u(k)] for k in range(n)])
    duration = float(xs[0, 12])
    out = SmoothResult(
        status=status,
        t=np.linspace(0.0, duration, n + 1),
        q=xs[:, :6],
        v=xs[:, 6:12],
        a=us,
        duration=duration,
        solver=nlp.solver,
        return_status=str(raw),
        iterations=iters,
        build_time=nlp.build_time,
        solve_time=solve_time,
        nlp=nlp,
        w=w,
    )
    if status is Status.OK:
        out.message = f"{nlp.solver}: converged in {iters} iterations, T = {duration:.2f} s"
    else:
        out.message = f"{nlp.solver} did not converge ({raw or raised}) after {iters} iterations"
    return out


def _points_function(kin: LegKinematics, pts: list[ClearancePoint]) -> ca.Function:
    """``Function(q, base) -> (3, P)`` world positions of the clearance points (cached)."""
    key = ("smooth-points", tuple(pts))
    if key not in kin._functions:
        q, b = ca.SX.sym("q", 6), ca.SX.sym("base", 4, 4)
        kin._functions[key] = ca.Function(
            "points", [q, b], [kin.joint_points(q, b, [(p.joint, p.offset) for p in pts])]
        )
    return kin._functions[key]


def _mapped(kin: LegKinematics, f: ca.Function, n: int) -> ca.Function:
    """``f.map(n)``, cached with ``kin``'s functions (making a map costs about 1 ms)."""
    key = ("map", f.name(), id(f), int(n))
    hit = kin._functions.get(key)
    if hit is None or hit[0] is not f:
        hit = kin._functions[key] = (f, f.map(int(n)))
    return hit[1]
