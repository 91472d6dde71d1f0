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
  radii) and on the lower half of the wheel rim, where ``h`` is a cubic B-spline interpolant
  (``casadi.interpolant('bspline')``) of the terrain cropped to a window around the leg (a
  vertical gap, see :func:`terrain_gap_function`). ``m_kp`` is ``margin``, relaxed to the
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

Solvers by name: ``"ipopt"`` (default; MUMPS, ``mu_strategy=adaptive``, limited-memory Hessian:
about 25 % faster here than the exact one, whose symbolic construction dominates a solve) or
``"fatrop"`` (exact Hessian, ``structure_detection='auto'``). Variables are declared stage by
stage (``X0, U0, X1, ...``) and, within stage ``k``, the gap-closing constraint comes first
(STACK_NOTES section 5); each stage's path constraints are one call of an SX function (the
problem is expanded to SX). Both are silenced (``print_level 0``, ``sb yes``, ``print_time
False``). Override any solver option with ``solver_options={"ipopt": {...}}``.

Caveat (measured): fatrop 1.1.8 can loop forever inside its linear solver on some problems
(we saw it with a free duration and the torque constraints on every interval); ipopt has not.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.status import Status
from athlete_opt.trajectory.collision import fill_unknown
from athlete_opt.trajectory.kinematics import LegKinematics, base_matrix
from athlete_opt.trajectory.seed import LIFT, TOUCH, SeedPath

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
    "check_smooth_options",
    "seed_timing",
    "smooth_option_names",
    "terrain_gap_function",
    "smooth_step",
    "solve_step_nlp",
]

#: NLP solvers selectable by name.
SOLVERS = ("fatrop", "ipopt")

_IPOPT_STATUS = {
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.TIMEOUT,
    "Maximum_WallTime_Exceeded": Status.TIMEOUT,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Restoration_Failed": Status.INFEASIBLE,
    "Solved_To_Acceptable_Level": Status.OK,
}


@dataclass(frozen=True)
class ClearancePoint:
    """A point fixed to a leg link that must stay above the terrain.

    Attributes:
        link: ``"thigh"``, ``"shin"``, ``"fork"`` or ``"wheel"``.
        joint: Pinocchio id of the joint the link hangs on.
        offset: ``(3,)`` position in that joint's frame [m].
        radius: clearance to subtract (the capsule radius; 0 on the wheel rim) [m].
    """

    link: str
    joint: int
    offset: tuple[float, float, float]
    radius: float


def clearance_points(
    robot: AthleteModel,
    leg: int,
    thigh_points: int = 3,
    shin_points: int = 5,
    wheel_points: int = 7,
) -> list[ClearancePoint]:
    """Points that must stay above the terrain, from the robot's collision model.

    Along the capsule axes of the thigh (``thigh_points``), shin (``shin_points``) and fork (its
    two ends), with the capsule radii; and on the lower half of the wheel's rim (mid-plane,
    ``wheel_points`` from one side of the fork axis to the other, the middle one being the
    contact point when the fork points down), attached to the fork (the wheel is axisymmetric,
    so its spin angle does not matter).

    Raises:
        InvalidInput: a link is not a capsule, or the wheel is not a cylinder.
    """
    import coal

    i = robot.leg_index(leg)
    gm = robot.collision_model
    out: list[ClearancePoint] = []
    for link, count in (("thigh", thigh_points), ("shin", shin_points), ("fork", 2)):
        go = gm.geometryObjects[gm.getGeometryId(f"leg{i}_{link}_0")]
        g = go.geometry
        if not isinstance(g, coal.Capsule):
            raise InvalidInput(f"leg{i}_{link}_0 must be a capsule, got {type(g).__name__}")
        for s in np.linspace(-g.halfLength, g.halfLength, count):
            p = go.placement.rotation @ np.array([0.0, 0.0, s]) + go.placement.translation
            out.append(ClearancePoint(link, int(go.parentJoint), tuple(p), float(g.radius)))
    go = gm.geometryObjects[gm.getGeometryId(f"leg{i}_wheel_link_0")]
    if not isinstance(go.geometry, coal.Cylinder):
        raise InvalidInput(f"leg{i}_wheel_link_0 must be a cylinder")
    rad = float(go.geometry.radius)
    wheel_joint = robot.model.joints[int(go.parentJoint)]
    fork = robot.joint_id(f"leg{i}_ankle_roll")
    axle = np.asarray(robot.model.jointPlacements[int(go.parentJoint)].translation, float)
    if int(
        robot.model.parents[int(go.parentJoint)]
    ) != fork or not wheel_joint.shortname().endswith("RY"):
        raise InvalidInput(f"leg {i}: the wheel must spin about y on the fork")
    for phi in np.linspace(-0.5 * np.pi, 0.5 * np.pi, wheel_points):
        p = axle + rad * np.array([np.cos(phi), 0.0, np.sin(phi)])
        out.append(ClearancePoint("wheel", fork, tuple(p), 0.0))
    return out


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
    return ca.Function("terrain_gap", [p], [p[2] - terrain_f(p[:2])])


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
    """The smoothing problem, built and ready to solve (inspect it, re-solve it by hand).

    Attributes:
        opti: the ``casadi.Opti`` problem.
        X: state variables ``x_k = (q_k, v_k, T)`` ``(13,)``, k = 0..N.
        U: control variables ``a_k`` ``(6,)``, k = 0..N-1.
        knots: ``N``.
        solver: solver name.
        guess: initial guess ``{"q": (N+1, 6), "v": (N+1, 6), "a": (N, 6), "T": float}``.
        vertical: ``(N+1,)`` int: 1 where the foot xy is held at the start, 2 at the target.
        points: the :class:`ClearancePoint` list.
        margins: ``(N+1, P)`` clearance bounds [m] (``-inf`` = not constrained).
        window: ``(xmin, xmax, ymin, ymax)`` [m] of the terrain interpolant.
        n_constraints: number of scalar constraints.
        build_time: [s].
        terrain_function: the terrain B-spline ``casadi.Function`` ((x, y) -> z).
        points_function: ``Function(q, base) -> (3, P)`` clearance point positions.
        torque_intervals: intervals with torque constraints.
        max_iter: the solver's iteration limit.
        base: ``(4, 4)`` chassis placement.
        distance_function: :func:`terrain_gap_function` of the interpolant.
    """

    opti: ca.Opti
    X: list[Any]
    U: list[Any]
    knots: int
    solver: str
    guess: dict[str, Any]
    vertical: np.ndarray
    points: list[ClearancePoint]
    margins: np.ndarray
    window: tuple[float, float, float, float]
    n_constraints: int
    build_time: float
    terrain_function: Any = None
    points_function: Any = None
    torque_intervals: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    max_iter: int = 200
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    distance_function: Any = None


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


def _window(terrain: Terrain, xy: np.ndarray, pad: float) -> Terrain:
    xmin, xmax, ymin, ymax = terrain.bounds
    lo = np.maximum(xy.min(0) - pad, (xmin, ymin))
    hi = np.minimum(xy.max(0) + pad, (xmax, ymax))
    if np.any(hi <= lo):
        raise InvalidInput("the swing leg is off the terrain map; extend the map")
    half = max(float(0.5 * (hi - lo).max()), 2.0 * terrain.resolution)
    return terrain.crop(0.5 * (lo + hi), half)


def _stage_functions(kin: LegKinematics, n: int, amax: np.ndarray) -> dict[str, ca.Function]:
    """SX stage functions of leg ``kin`` on ``n`` intervals, cached on ``kin``.

    Their derivatives, generated by the solvers, are cached with them.
    """
    key = ("smooth-stage", n, tuple(np.round(amax, 12)))
    cache = kin._functions
    if key in cache:
        return cache[key]
    xs, us, b = ca.SX.sym("x", 13), ca.SX.sym("u", 6), ca.SX.sym("base", 4, 4)
    q, v, t = xs[:6], xs[6:12], xs[12]
    h = t / n
    q1 = q + h * v + 0.5 * h * h * us
    v1 = v + h * us
    fns = {
        "step": ca.Function("step", [xs, us], [ca.vertcat(q1, v1, t)]),
        "torques": ca.Function(
            "torques", [xs, us, b], [ca.vertcat(kin.rnea(q, v, us, b), kin.rnea(q1, v1, us, b))]
        ),
        "cost": ca.Function("cost", [xs, us], [h * ca.sumsqr(us / ca.DM(amax))]),
        "foot": ca.Function("foot", [q, b], [kin.frame_position(q, b, f"leg{kin.leg}_foot")]),
        "midpoint": ca.Function("midpoint", [xs, us], [q + 0.5 * h * v + 0.125 * h * h * us]),
    }
    cache[key] = fns
    return fns


def _points_function(kin: LegKinematics, pts: list[ClearancePoint]) -> ca.Function:
    key = ("smooth-points", tuple(pts))
    if key not in kin._functions:
        q, b = ca.SX.sym("q", 6), ca.SX.sym("base", 4, 4)
        kin._functions[key] = ca.Function(
            "points", [q, b], [kin.joint_points(q, b, [(p.joint, p.offset) for p in pts])]
        )
    return kin._functions[key]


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
    kin = kinematics if kinematics is not None else LegKinematics(robot, i)
    if kin.leg != i:
        raise InvalidInput(f"kinematics are of leg {kin.leg}, not of leg {i}")
    base = ca.DM(base_matrix(stance.chassis))
    lo, hi = robot.leg_limits(i)
    iv = robot.v_indices(i)
    vmax = velocity_scale * robot.velocity_limit[iv]
    tmax = effort_scale * robot.effort_limit[iv]
    amax = np.broadcast_to(np.asarray(acc_limit, dtype=float), (6,)).copy()
    if np.any(amax <= 0) or np.any(vmax <= 0) or np.any(tmax <= 0):
        raise InvalidInput("acceleration, velocity and effort limits must be > 0")
    fns = _stage_functions(kin, n, amax)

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

    # ---- clearance points and the terrain window
    pts = clearance_points(robot, i)
    pf = _points_function(kin, pts)
    world = np.array([pf(q, base).full() for q in q_init])  # (N+1, 3, P)
    grid = _window(terrain, world[:, :2, :].transpose(0, 2, 1).reshape(-1, 2), 0.5)
    heights = fill_unknown(grid)
    tf = ca.interpolant("terrain", "bspline", [grid.x, grid.y], heights.T.ravel(order="F"))
    dist_f = terrain_gap_function(tf)
    radius = np.array([p.radius for p in pts])
    seed_clear = np.array([dist_f(world[k]).full().ravel() - radius for k in range(n + 1)])
    # height of each point over the highest ground of the window, at the knot and its
    # neighbours: a point far above every obstacle cannot reach one, one below may cut a corner
    over = world[:, 2, :] - radius[None, :] - float(heights.max())
    near = over.copy()
    near[1:] = np.minimum(near[1:], over[:-1])
    near[:-1] = np.minimum(near[:-1], over[1:])
    margins = np.full((n + 1, len(pts)), -np.inf)
    force = np.zeros((n + 1, len(pts)), bool) if activate is None else np.asarray(activate, bool)
    for k in range(1, n):
        for j, p in enumerate(pts):
            low = p.link in ("fork", "wheel")
            if vertical[k] and low:
                continue
            if low or near[k, j] < active_height or force[k, j]:
                margins[k, j] = min(margin, seed_clear[k, j] - 0.01)
    cols = np.flatnonzero(np.isfinite(margins).any(axis=0))
    margins_mid = np.minimum(margins[:-1], margins[1:])  # -inf next to an unconstrained knot

    # ---- torque screening on the seed
    tfun = fns["torques"]
    tlim = np.concatenate([tmax, tmax])
    ratios = np.array(
        [
            np.abs(tfun(np.concatenate([q_init[k], v_init[k], [t_seed]]), a_init[k], base).full())
            .ravel()
            .__truediv__(tlim)
            .max()
            for k in range(n)
        ]
    )
    torque_on = ratios >= torque_screen if torque_screen > 0 else np.ones(n, bool)

    # ---- one SX path function per stage kind (with / without the torque rows)
    xs, us = ca.SX.sym("x", 13), ca.SX.sym("u", 6)
    qs_, vs_ = xs[:6], xs[6:12]
    w_k = pf(qs_, base)[:, cols.tolist()]
    w_m = pf(fns["midpoint"](xs, us), base)[:, cols.tolist()]
    rad_c = ca.DM(radius[cols])
    rows = [
        xs[12:13],
        qs_,
        vs_,
        us,
        fns["foot"](qs_, base),
        ca.vec(dist_f(w_k)) - rad_c,
        ca.vec(dist_f(w_m)) - rad_c,
    ]
    path_free = ca.Function("path", [xs, us], [ca.vertcat(*rows)])
    path_tau = ca.Function("path_tau", [xs, us], [ca.vertcat(*rows, tfun(xs, us, base))])
    qref = ca.SX.sym("qref", 6)
    cost_f = ca.Function(
        "stage_cost", [xs, us, qref], [fns["cost"](xs, us) + seed_weight * ca.sumsqr(qs_ - qref)]
    )
    inf6, pc = np.full(6, np.inf), len(cols)

    # ---- the NLP, stage by stage (X0, U0, X1, ..., XN)
    opti = ca.Opti()
    X = [opti.variable(13)]
    U = []
    for _ in range(n):
        U.append(opti.variable(6))
        X.append(opti.variable(13))
    x0 = np.concatenate([seed.q[0], np.zeros(6)])
    xn = np.concatenate([seed.q[-1], np.zeros(6)])
    t_lo, t_hi = 0.25 * t_seed, 4.0 * t_seed
    cost = 0
    for k in range(n):
        xk, uk = X[k], U[k]
        opti.subject_to(X[k + 1] == fns["step"](xk, uk))
        if k == 0:
            opti.subject_to(xk[:12] == x0)
        if k == 0 and duration is not None:
            tb = (float(duration), float(duration))
        elif duration is None:
            tb = (t_lo, t_hi)
        else:
            tb = (-np.inf, np.inf)
        fixed = k == 0
        if vertical[k]:
            fxy = p_s[:2] if vertical[k] == 1 else p_t[:2]
            fl, fu = np.append(fxy, z_min[k]), np.append(fxy, np.inf)
        else:
            fl, fu = np.full(3, -np.inf), np.full(3, np.inf)
        mk = margins[k, cols] if pc else np.zeros(0)
        mm = margins_mid[k, cols] if (pc and midpoints) else np.full(pc, -np.inf)
        lbg = [
            [tb[0]],
            -inf6 if fixed else lo,
            -inf6 if fixed else -vmax,
            -amax,
            fl,
            mk,
            mm,
        ]
        ubg = [[tb[1]], inf6 if fixed else hi, inf6 if fixed else vmax, amax, fu]
        ubg += [np.full(pc, np.inf), np.full(pc, np.inf)]
        if torque_on[k]:
            lbg.append(-tlim)
            ubg.append(tlim)
        lb = np.concatenate([np.asarray(v, float) for v in lbg])
        ub = np.concatenate([np.asarray(v, float) for v in ubg])
        keep = np.flatnonzero(np.isfinite(lb) | np.isfinite(ub)).tolist()
        g = (path_tau if torque_on[k] else path_free)(xk, uk)
        opti.subject_to(opti.bounded(lb[keep], g[keep], ub[keep]))
        cost = cost + cost_f(xk, uk, q_init[k])
    opti.subject_to(X[n][:12] == xn)
    opti.minimize(cost + duration_weight * X[0][12])
    for k in range(n + 1):
        opti.set_initial(X[k], np.concatenate([q_init[k], v_init[k], [t_seed]]))
    for k in range(n):
        opti.set_initial(U[k], a_init[k])
    extra = dict(solver_options or {})
    if solver == "ipopt":
        inner = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": int(max_iter),
            "mu_strategy": "adaptive",
            "hessian_approximation": "limited-memory",
        }
        inner.update(extra.pop("ipopt", {}))
        opts: dict[str, Any] = {"expand": True, "print_time": False, "ipopt": inner}
    else:
        inner = {"print_level": 0, "max_iter": int(max_iter)}
        inner.update(extra.pop("fatrop", {}))
        opts = {
            "expand": True,
            "print_time": False,
            "structure_detection": "auto",
            "debug": False,
            "fatrop": inner,
        }
    extra.pop("ipopt", None)
    extra.pop("fatrop", None)
    opts.update(extra)
    opti.solver(solver, opts)
    return StepNLP(
        opti=opti,
        X=X,
        U=U,
        knots=n,
        solver=solver,
        guess={"q": q_init, "v": v_init, "a": a_init, "T": t_seed},
        vertical=vertical,
        points=pts,
        margins=margins,
        window=grid.bounds,
        n_constraints=int(opti.ng),
        build_time=time.perf_counter() - t0,
        terrain_function=tf,
        points_function=pf,
        distance_function=dist_f,
        base=np.asarray(base_matrix(stance.chassis)),
        torque_intervals=np.flatnonzero(torque_on),
        max_iter=int(max_iter),
    )


def clearance_violations(nlp: StepNLP, sm: SmoothResult, margin: float) -> np.ndarray:
    """``(N+1, P)`` bool: unconstrained (knot, point) pairs closer than ``margin``.

    The clearance above the NLP's terrain interpolant, at the knot or at the middle of the next
    interval, in the solution ``sm`` (the fork and wheel on vertical knots excluded).
    """
    base = ca.DM(nlp.base)
    radius = np.array([p.radius for p in nlp.points])
    low = np.array([p.link in ("fork", "wheel") for p in nlp.points])
    n = nlp.knots
    out = np.zeros((n + 1, len(nlp.points)), bool)
    for k in range(1, n):
        h = sm.duration / n
        qs = [sm.q[k], sm.q[k] + 0.5 * h * sm.v[k] + 0.125 * h * h * sm.a[k]]
        for qv in qs:
            w = nlp.points_function(qv, base).full()
            c = nlp.distance_function(w).full().ravel() - radius
            bad = (c < margin) & ~np.isfinite(nlp.margins[k])
            if nlp.vertical[k]:
                bad &= ~low
            out[k] |= bad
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
    point is constrained and the NLP re-solved (up to ``rounds`` more times).

    ``options`` go to :func:`build_step_nlp`. Never raises on a solver failure.
    """
    margin = float(options.get("margin", 0.05))
    activate = options.pop("activate", None)
    build = solve = 0.0
    sm = None
    for _ in range(rounds + 1):
        nlp = build_step_nlp(robot, stance, leg, seed, terrain, activate=activate, **options)
        sm = solve_step_nlp(nlp)
        build += nlp.build_time
        solve += sm.solve_time
        if not sm.success:
            break
        bad = clearance_violations(nlp, sm, margin)
        if not bad.any():
            break
        activate = bad if activate is None else (activate | bad)
    sm.build_time, sm.solve_time = build, solve
    return sm


def solve_step_nlp(nlp: StepNLP) -> SmoothResult:
    """Solve a :class:`StepNLP`; a solver failure is reported in ``status``, never raised."""
    t0 = time.perf_counter()
    opti = nlp.opti
    raised = ""
    try:
        sol = opti.solve()
        value = sol.value
    except RuntimeError as exc:
        text = str(exc).strip()
        raised = text.splitlines()[-1] if text else "solver failed"
        value = opti.debug.value
    solve_time = time.perf_counter() - t0
    stats = opti.stats()
    raw = stats.get("return_status", "")
    iters = int(stats.get("iter_count", 0) or 0)
    if bool(stats.get("success", False)) and not raised:
        status = Status.OK
    elif nlp.solver == "ipopt":
        status = _IPOPT_STATUS.get(str(raw), Status.SOLVER_ERROR)
        if status is Status.OK:  # "acceptable" but Opti raised
            status = Status.SOLVER_ERROR
    else:
        status = Status.ITERATION_LIMIT if iters >= nlp.max_iter else Status.SOLVER_ERROR
    try:
        xs = np.array([np.asarray(value(x), dtype=float).ravel() for x in nlp.X])
        us = np.array([np.asarray(value(u), dtype=float).ravel() for u in nlp.U])
    except RuntimeError:  # no iterate at all
        xs = np.zeros((nlp.knots + 1, 13))
        us = np.zeros((nlp.knots, 6))
    duration = float(xs[0, 12])
    out = SmoothResult(
        status=status,
        t=np.linspace(0.0, duration, nlp.knots + 1),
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
    )
    if status is Status.OK:
        out.message = f"{nlp.solver}: converged in {iters} iterations, T = {duration:.2f} s"
    else:
        out.message = f"{nlp.solver} did not converge ({raw or raised}) after {iters} iterations"
    return out
