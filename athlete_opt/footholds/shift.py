r"""Chassis shift so that a leg can be lifted: a small QP over the chassis translation.

With every foot fixed on the ground, translate the chassis by ``d = (dx, dy, dz)`` [m] (world
frame, heading unchanged) so that afterwards ``lift_leg`` can be lifted by ``lift_height``:

.. math::

    \min_d\ & -u^\top d_{xy} + \tfrac12 \left(w\,|d_{xy}|^2 + w_z\, d_z^2\right) \\
    \text{s.t.}\ & A_5\,\big(c_k + J_k (d - d_k)\big)_{xy} \le b_5 - m
        \quad\text{(CoM in the polygon of the other feet, margin } m) \\
    & A_{R,i}\,(f_{i,xy} - d_{xy}) \le b_{R,i} \quad\text{(each foot in its leg's reach polygon
        from the shifted hips; the lifted foot too)} \\
    & d_z \ge z_{\text{ground}} + \text{clearance} - z_{\text{bottom}}
        \quad\text{(chassis clear of the terrain under it)} \\
    & |d_x|, |d_y| \le \text{max\_shift},\ |d_z| \le \text{max\_dz},\ |d_z - d_{k,z}|
        \le \delta

``u`` is the unit direction of progress (0 if None: the smallest shift), ``c_k`` the CoM of
the swing stance (leg lifted) at the shift ``d_k`` and ``J_k`` its Jacobian with respect to the
chassis translation with the feet fixed (finite differences through the closed-form IK: the
CoM moves with the chassis and, less, with the legs). A reach polygon moves rigidly with a
horizontal chassis translation, so ``f - d`` must lie in the polygon of the unshifted chassis
at the foot's height relative to the shifted one; the dependence on ``dz`` is handled by
intersecting the polygons at both ends of the trust interval ``[d_{k,z} - delta,
d_{k,z} + delta]``.

The loop linearizes, solves, and verifies the exact shifted stance (at most ``max_iter``
passes): the swing stance's margin must be ``>= margin`` (else the QP's margin is raised by the
shortfall and the QP re-linearized at the new shift). If that stance fails the force check
(:func:`~athlete_opt.stability.contact_forces`: joint torques, friction) or the IK, the shift
backs off along the segment from the smallest feasible shift (the same QP without the progress
term) to the most-progress one, by bisection (5 steps): the linear QP rows hold on the whole
segment, and torques grow as the legs stretch in the direction of progress. The answer is the
verified shift with the most progress found.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from qpsolvers import Problem, Solution

from athlete_opt.errors import InvalidInput, Unreachable
from athlete_opt.footholds.problem import DEFAULT_LIFT_HEIGHT, ShiftProblem, StanceMemo
from athlete_opt.footholds.reach import reach_range_halfspaces
from athlete_opt.geometry import convex_hull, halfspaces
from athlete_opt.qp import QPOutcome, check_solver, confirmed
from athlete_opt.stability.forces import ForceResult, solve_contact_forces
from athlete_opt.stability.problem import ContactForceProblem, feet_friction
from athlete_opt.stability.support import support_margin
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance

__all__ = [
    "ShiftLinearization",
    "ShiftProblem",
    "ShiftResult",
    "build_shift_qp",
    "solve_shift",
    "solve_shift_problem",
]

QPSolve = Callable[[Problem], QPOutcome]
_FD_STEP = 0.02  # [m] finite-difference step of the CoM Jacobian
_BISECTIONS = 5  # back-off steps between the smallest and the most-progress shift


@dataclass
class ShiftResult:
    """Answer of :func:`solve_shift`.

    Attributes:
        status: ``OK``; ``INFEASIBLE`` (no shift within reach and bounds gives the margin);
            ``UNREACHABLE`` (the verified stance is out of reach); ``TORQUE_LIMIT`` /
            ``UNSTABLE`` (no verified shift within ``max_iter`` passes the force check);
            ``ITERATION_LIMIT`` (the margin was not met after ``max_iter`` re-linearizations);
            ``SOLVER_ERROR``.
        shift: ``(3,)`` chassis translation [m], world frame (zeros if none was found).
        stance: the stance after the shift (feet fixed, same contacts as the input).
        swing_stance: ``stance`` with ``lift_leg`` lifted by ``lift_height``.
        margin: CoM margin [m] of ``swing_stance`` in the polygon of the other feet.
        lift_leg: the leg to lift.
        direction: unit ``(2,)`` direction of progress (zeros if None).
        progress: ``direction . shift_xy`` [m].
        torque_utilization: max ``|tau| / limit`` of ``swing_stance`` (NaN if not checked).
        forces: :class:`ForceResult` of ``swing_stance`` (None if not checked).
        support_polygon: ``(m, 2)`` polygon of the other feet (CCW).
        iterations: linearize-solve-verify passes used.
        linearization: the last :class:`ShiftLinearization` (CoM, its Jacobian, bounds).
        problem: the last QP (decision variable ``d``), ``solution`` its solution.
        build_time: linearization + QP build time [s]; ``solve_time``: backend time [s];
        verify_time: IK, margins and forces [s]; ``total_time``: wall clock [s].
        message: why the status is not OK (empty when OK).
    """

    status: Status
    shift: np.ndarray
    stance: Stance = field(repr=False)
    swing_stance: Stance | None = field(repr=False)
    margin: float
    lift_leg: int
    direction: np.ndarray
    progress: float
    torque_utilization: float
    forces: ForceResult | None = field(repr=False)
    support_polygon: np.ndarray = field(repr=False)
    iterations: int = 0
    linearization: ShiftLinearization | None = field(default=None, repr=False)
    problem: Problem | None = field(default=None, repr=False)
    solution: Solution | None = field(default=None, repr=False)
    build_time: float = 0.0
    solve_time: float = 0.0
    verify_time: float = 0.0
    total_time: float = 0.0
    message: str = ""

    @property
    def success(self) -> bool:
        """True only when ``status`` is OK."""
        return self.status.success

    def summary(self) -> str:
        """One line."""
        return (
            f"shift for leg {self.lift_leg}: {self.status.name}, "
            f"d={np.round(self.shift, 3).tolist()} m, margin {self.margin:.3f} m, "
            f"torque {self.torque_utilization:.2f}, "
            f"{self.iterations} iteration(s), total {1e3 * self.total_time:.1f} ms"
            + (f"\n  {self.message}" if self.message else "")
        )


@dataclass
class ShiftLinearization:
    """Data of one linearization of the shift QP.

    Attributes:
        about: ``(3,)`` shift ``d_k`` it was taken at [m].
        com: ``(3,)`` CoM of the swing stance at ``d_k`` [m].
        com_jacobian: ``(3, 3)`` ``dCoM / dd`` [-].
        others: legs that stay in contact while ``lift_leg`` swings.
        polygon: ``(m, 2)`` their support polygon.
        reach: ``{leg: (k, 2)}`` reach polygons (unshifted chassis, valid over ``dz_range``).
        dz_range: ``(lo, hi)`` bounds on ``dz`` [m] (trust interval, clearance, ``max_dz``).
        margin: margin [m] used in the CoM rows.
    """

    about: np.ndarray
    com: np.ndarray
    com_jacobian: np.ndarray
    others: tuple[int, ...]
    polygon: np.ndarray
    reach: dict[int, np.ndarray]
    dz_range: tuple[float, float]
    margin: float


def _chassis_shape(robot: AthleteModel) -> tuple[float, float]:
    """Radius and belly depth below the chassis origin [m] (:meth:`AthleteModel.chassis_shape`)."""
    shape = robot.chassis_shape()  # looked up once per collision model
    return shape.radius, shape.depth


def _ground_under(terrain: Terrain, xy: np.ndarray, radius: float) -> float:
    """Highest known terrain [m] within ``radius`` of ``xy`` (-inf if none known there).

    Only the cells of the bounding square (one cell of slack each side) are tested, with the
    cell centres computed as :attr:`Terrain.x` / :attr:`Terrain.y` do.
    """
    t = terrain
    ox, oy = t.origin
    res = t.resolution
    rows_n, cols_n = t.shape
    c0 = max(0, int(math.floor((xy[0] - radius - ox) / res)) - 1)
    c1 = min(cols_n, int(math.ceil((xy[0] + radius - ox) / res)) + 2)
    r0 = max(0, int(math.floor((xy[1] - radius - oy) / res)) - 1)
    r1 = min(rows_n, int(math.ceil((xy[1] + radius - oy) / res)) + 2)
    if c0 >= c1 or r0 >= r1:
        return -math.inf
    x = ox + np.arange(c0, c1) * res
    y = oy + np.arange(r0, r1) * res
    cols = np.flatnonzero(np.abs(x - xy[0]) <= radius)
    rows = np.flatnonzero(np.abs(y - xy[1]) <= radius)
    if cols.size == 0 or rows.size == 0:
        return -math.inf
    z = t.elevation[r0 + rows[0] : r0 + rows[-1] + 1, c0 + cols[0] : c0 + cols[-1] + 1]
    inside = (x[cols] - xy[0])[None, :] ** 2 + (y[rows] - xy[1])[:, None] ** 2 <= radius * radius
    vals = z[inside & np.isfinite(z)]
    return float(vals.max()) if vals.size else -math.inf


def _targets(stance: Stance, lift_leg: int, lift_height: float) -> dict[int, list[np.ndarray]]:
    """Foot points each leg must reach: its foot, and for ``lift_leg`` also the lifted foot."""
    out = {i: [stance.feet[i].copy()] for i in range(6)}
    if stance.contacts[lift_leg]:
        out[lift_leg].append(stance.feet[lift_leg] + np.array([0.0, 0.0, lift_height]))
    return out


def _swing_configs(
    robot: AthleteModel, stance: Stance, lift_leg: int, lift_height: float, deltas: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Configurations ``(n, nq)`` of the swing stance after each chassis shift in ``deltas``.

    The IK of a leg from the chassis shifted by ``d`` towards ``f`` equals the IK from the
    unshifted chassis towards ``f - d``, so one batch call per leg covers every shift.
    """
    n = deltas.shape[0]
    qs = np.tile(stance.q, (n, 1))
    qs[:, :3] += deltas
    feet = stance.feet.copy()
    if stance.contacts[lift_leg]:
        feet[lift_leg, 2] += lift_height
    q, _, good = robot.legs_ik_batch(stance.chassis, feet[:, None, :] - deltas[None, :, :])
    for i in range(6):
        qs[:, robot.q_indices(i)] = q[i]
    return qs, good.all(axis=0)


def _linearize(
    robot: AthleteModel, stance: Stance, lift_leg: int, lift_height: float, about: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CoM ``(3,)`` of the swing stance at shift ``about`` and its Jacobian ``(3, 3)``."""
    deltas = np.vstack([about, about + _FD_STEP * np.eye(3)])
    qs, _ = _swing_configs(robot, stance, lift_leg, lift_height, deltas)
    coms = np.array([robot.com(q) for q in qs])
    return coms[0], (coms[1:] - coms[0]).T / _FD_STEP


def _reach_rows(
    robot: AthleteModel,
    stance: Stance,
    lift_leg: int,
    lift_height: float,
    lo: float,
    hi: float,
    reach_margin: float,
) -> tuple[list[np.ndarray], list[np.ndarray], dict[int, np.ndarray], str]:
    """The shift QP's reach rows ``A (f_xy - d_xy) <= b`` for ``dz`` in ``[lo, hi]`` [m].

    ``(G rows, h rows, reach polygon of each leg's foot, why)`` in the order of
    :func:`_targets`; ``why`` says which foot cannot be reached (then the polygons are those
    of the legs before it), "" if every one can. A pure function of its arguments (the
    stance's chassis and feet): a warm solver's :class:`StanceMemo` keeps it.
    """
    rows_a, rows_b = [], []
    reach: dict[int, np.ndarray] = {}
    for i, pts in _targets(stance, lift_leg, lift_height).items():
        polys = []
        for f in pts:
            r, ar, br = reach_range_halfspaces(
                robot, i, stance.chassis, float(f[2]) - hi, float(f[2]) - lo, reach_margin
            )
            if r.shape[0] < 3:
                why = (
                    f"leg {i} cannot reach its foot {np.round(f, 3).tolist()} m for any dz in "
                    f"[{lo:.3f}, {hi:.3f}] m"
                )
                return rows_a, rows_b, reach, why
            rows_a.append(np.hstack([-ar, np.zeros((ar.shape[0], 1))]))
            rows_b.append(br - ar @ f[:2])
            polys.append(r)
        reach[i] = polys[0]
    return rows_a, rows_b, reach, ""


def _build(
    robot: AthleteModel,
    stance: Stance,
    lift_leg: int,
    terrain: Terrain,
    direction: np.ndarray,
    margin: float,
    about: np.ndarray,
    *,
    lift_height: float,
    clearance: float,
    max_shift: float,
    max_dz: float,
    trust_dz: float,
    pull: float,
    pull_z: float,
    reach_margin: float,
    memo: StanceMemo | None = None,
) -> tuple[Problem | None, ShiftLinearization, str]:
    """The shift QP linearized at ``about``; (problem or None, data, why None).

    ``memo`` (a warm solver's): the linearization and the ground under the chassis, which
    depend only on the stance object and these settings, are looked up there.
    """
    others = tuple(j for j in stance.contact_legs if j != lift_leg)
    poly = convex_hull(stance.feet[list(others), :2])
    radius, half = _chassis_shape(robot)
    if memo is None:
        com, jac = _linearize(robot, stance, lift_leg, lift_height, about)
        ground = _ground_under(terrain, stance.chassis.translation[:2], radius + max_shift)
    else:
        com, jac = memo.get(
            stance,
            ("shift.linearize", lift_leg, lift_height, about.tobytes()),
            lambda: _linearize(robot, stance, lift_leg, lift_height, about),
        )
        ground = memo.get(
            stance,
            ("shift.ground", id(terrain), radius + max_shift),
            lambda: _ground_under(terrain, stance.chassis.translation[:2], radius + max_shift),
        )
    dz_clear = ground + clearance - (stance.height - half)
    lo = max(-max_dz, about[2] - trust_dz, dz_clear)
    hi = min(max_dz, about[2] + trust_dz)
    reach: dict[int, np.ndarray] = {}
    lin = ShiftLinearization(about.copy(), com, jac, others, poly, reach, (lo, hi), margin)
    if poly.shape[0] < 3:
        return (
            None,
            lin,
            (
                f"the {len(others)} feet other than leg {lift_leg} do not span a polygon: it "
                "cannot be lifted by any shift"
            ),
        )
    if lo > hi + 1e-12:
        return (
            None,
            lin,
            (
                f"the chassis needs dz >= {dz_clear:.3f} m to clear the terrain by "
                f"{clearance:.2f} m but dz is limited to {hi:.3f} m"
            ),
        )
    rows_a, rows_b = [], []
    # CoM in the polygon of the other feet: A5 (com + J (d - about))_xy <= b5 - margin
    a5, b5 = halfspaces(poly)
    jxy = jac[:2]
    rows_a.append(a5 @ jxy)
    rows_b.append(b5 - margin - a5 @ (com[:2] - jxy @ about))
    # reach: A (f_xy - d_xy) <= b for every foot point, polygons valid for dz in [lo, hi]
    if memo is None:
        got = _reach_rows(robot, stance, lift_leg, lift_height, lo, hi, reach_margin)
    else:
        got = memo.get(
            stance,
            ("shift.reach", lift_leg, lift_height, lo, hi, reach_margin),
            lambda: _reach_rows(robot, stance, lift_leg, lift_height, lo, hi, reach_margin),
        )
    reach_a, reach_b, polys, why = got
    reach.update(polys)
    if why:
        return None, lin, why
    G = np.vstack(rows_a + reach_a)
    h = np.concatenate(rows_b + reach_b)
    P = np.diag([pull, pull, pull_z])
    q = np.array([-direction[0], -direction[1], 0.0])
    lb = np.array([-max_shift, -max_shift, lo])
    ub = np.array([max_shift, max_shift, hi])
    return Problem(P, q, G, h, lb=lb, ub=ub), lin, ""


def build_shift_qp(
    robot: AthleteModel,
    stance: Stance,
    lift_leg: int | str,
    terrain: Terrain,
    direction: Sequence[float] | np.ndarray | None = None,
    margin: float = 0.1,
    *,
    about: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    lift_height: float = DEFAULT_LIFT_HEIGHT,
    clearance: float = 0.3,
    max_shift: float = 1.0,
    max_dz: float = 0.3,
    trust_dz: float = 0.15,
    pull: float = 0.5,
    pull_z: float = 2.0,
    reach_margin: float = 0.05,
) -> Problem:
    """The chassis-shift QP linearized at the shift ``about`` (see the module docstring).

    Decision variable ``x = (dx, dy, dz)`` [m]: ``min 1/2 x'Px + q'x`` s.t. ``Gx <= h`` (CoM
    rows first, then the reach rows leg by leg) and ``lb <= x <= ub``.

    Args:
        robot: the robot model.
        stance: the stance before the shift.
        lift_leg: the leg to be lifted after the shift.
        terrain: the terrain (chassis clearance).
        direction: ``(2,)`` direction of progress, or None for the smallest shift.
        margin: CoM margin [m] in the polygon of the other feet, >= 0.
        about: shift ``(3,)`` [m] to linearize at.
        lift_height: lift of the foot [m] in the swing stance.
        clearance: chassis bottom above the highest terrain under it [m].
        max_shift: bound on ``|dx|``, ``|dy|`` [m]; ``max_dz`` on ``|dz|`` [m].
        trust_dz: half width [m] of the ``dz`` interval the reach polygons are valid over.
        pull: weight [1/m] on ``|d_xy|^2``; ``pull_z`` on ``dz^2``.
        reach_margin: margin [m] of the reach polygons.

    Returns:
        The ``qpsolvers.Problem``.

    Raises:
        InvalidInput: bad arguments.
        Infeasible: the constraints are empty before solving (no polygon without the leg, no
            reachable dz interval); the message says why.
    """
    from athlete_opt.errors import Infeasible

    pb = ShiftProblem(
        robot,
        stance,
        lift_leg,
        terrain,
        direction,
        margin,
        lift_height=lift_height,
        clearance=clearance,
        max_shift=max_shift,
        max_dz=max_dz,
        trust_dz=trust_dz,
        pull=pull,
        pull_z=pull_z,
        reach_margin=reach_margin,
    )
    i, d = pb.lift_leg, pb.direction
    about_v = np.asarray(about, dtype=float).ravel()
    if about_v.shape != (3,) or not np.all(np.isfinite(about_v)):
        raise InvalidInput(f"about must be a finite (3,) shift, got {about!r}")
    prob, _, why = _build(robot, stance, i, terrain, d, pb.margin, about_v, **pb.options)
    if prob is None:
        raise Infeasible(why)
    return prob


def _shifted(stance: Stance, d: np.ndarray) -> Stance:
    return stance.with_chassis(pin.SE3(stance.chassis.rotation, stance.chassis.translation + d))


def _shift(
    pb: ShiftProblem,
    qp_solve: QPSolve,
    force_solver: str,
    t_start: float,
    force_qp: QPSolve | None = None,
    memo: StanceMemo | None = None,
) -> ShiftResult:
    """The solve of :func:`solve_shift_problem` (``pb`` already validated)."""
    check_solver(force_solver)
    robot, stance, i, terrain, d = pb.robot, pb.stance, pb.lift_leg, pb.terrain, pb.direction
    margin, lift_height, clearance, max_shift = (
        pb.margin,
        pb.lift_height,
        pb.clearance,
        pb.max_shift,
    )
    mu, check_torque, max_iter, max_torque = pb.mu, pb.check_torque, pb.max_iter, pb.max_torque
    radius, half = _chassis_shape(robot)
    mus = feet_friction(stance, terrain, mu)  # the feet stay where they are
    times = {"build": 0.0, "solve": 0.0, "verify": 0.0}
    about = np.zeros(3)
    m_eff = float(margin)
    last: dict = {}
    status, message = Status.ITERATION_LIMIT, ""
    others = tuple(j for j in stance.contact_legs if j != i)
    poly5 = convex_hull(stance.feet[list(others), :2])
    opts = pb.options

    # a memo keeps the checks of a shift too (a pure function of the stance, the shift and
    # these settings; not with a caller's force QP, whose warm start has a state)
    mus_a = np.asarray(mus, dtype=float)
    verify_key = (
        "shift.verify",
        i,
        lift_height,
        clearance,
        margin,
        check_torque,
        max_torque,
        force_solver,
        id(terrain),
        mus_a.shape,
        mus_a.tobytes(),
    )

    def verify(dv: np.ndarray) -> tuple[Status, str, dict]:
        """:func:`check` of ``dv``, looked up in the memo when there is one.

        The checks depend on ``dv`` only through the shifted chassis position (keyed on its
        exact bytes: two shifts a rounding apart can place it alike), but for the shift they
        hand back and an unreachable stance's message (which quotes it): those are ``dv``'s.
        """
        if memo is None or force_qp is not None:
            return check(dv)
        dv = np.asarray(dv, dtype=float)
        placed = (stance.chassis.translation + dv).tobytes()
        st, msg, got = memo.get(stance, (*verify_key, placed), lambda: check(dv))
        if st is Status.UNREACHABLE:
            return check(dv)
        return st, msg, {**got, "shift": dv}

    def check(dv: np.ndarray) -> tuple[Status, str, dict]:
        """Exact checks of the shift ``dv``: reach, clearance, margin, forces."""
        t0 = time.perf_counter()
        try:
            shifted = _shifted(stance, dv)
            swing = shifted.lifted(i, lift_height) if stance.contacts[i] else shifted
        except Unreachable as exc:
            times["verify"] += time.perf_counter() - t0
            return Status.UNREACHABLE, f"shift {np.round(dv, 3).tolist()} m: {exc}", {}
        got = {"shift": dv, "stance": shifted, "swing": swing, "margin": support_margin(swing)}
        ground = _ground_under(terrain, shifted.chassis.translation[:2], radius)
        if shifted.height - half - ground < clearance - 1e-6:  # pragma: no cover - conservative
            times["verify"] += time.perf_counter() - t0
            return Status.INFEASIBLE, "the chassis would be too close to the terrain", got
        if got["margin"] < margin - 1e-9:
            times["verify"] += time.perf_counter() - t0
            return (
                Status.UNSTABLE,
                (f"CoM margin {got['margin']:.3f} m < {margin:.3f} m in the other feet's polygon"),
                got,
            )
        if check_torque:
            fr = solve_contact_forces(
                ContactForceProblem.from_checked(robot, swing, mus), force_solver, qp=force_qp
            )
            got["forces"] = fr
            if not fr.success:
                times["verify"] += time.perf_counter() - t0
                return fr.status, f"the swing stance fails the force check: {fr.message}", got
            if fr.max_utilization > max_torque:
                times["verify"] += time.perf_counter() - t0
                return (
                    Status.TORQUE_LIMIT,
                    (
                        f"the swing stance works a joint at {fr.max_utilization:.2f} of its limit "
                        f"(> max_torque {max_torque:.2f})"
                    ),
                    got,
                )
        times["verify"] += time.perf_counter() - t0
        return Status.OK, "", got

    def solve_at(about_v: np.ndarray, m: float, direction_v: np.ndarray):
        t0 = time.perf_counter()
        prob, lin, why = _build(
            robot, stance, i, terrain, direction_v, m, about_v, **opts, memo=memo
        )
        times["build"] += time.perf_counter() - t0
        if prob is None:
            return None, lin, prob, None, why
        out = qp_solve(prob)
        times["solve"] += out.solve_time
        if out.status is not Status.OK:
            return (
                None,
                lin,
                prob,
                out,
                (
                    f"no chassis shift within |dx|, |dy| <= {max_shift:g} m and dz in "
                    f"[{lin.dz_range[0]:.3f}, {lin.dz_range[1]:.3f}] m keeps every foot in reach "
                    f"and the CoM {m:.3f} m inside the polygon of the other feet ({out.message})"
                ),
            )
        return np.asarray(out.solution.x, dtype=float), lin, prob, out, ""

    for it in range(1, int(max_iter) + 1):
        dstar, lin, prob, out, why = solve_at(about, m_eff, d)
        last.update(
            lin=lin, problem=prob, iterations=it, solution=None if out is None else out.solution
        )
        if dstar is None:
            status = (
                Status.INFEASIBLE
                if out is None or out.status is Status.INFEASIBLE
                else (out.status)
            )
            message = why
            break
        status, message, got = verify(dstar)
        if status is Status.OK:
            last.update(got)
            break
        if status is Status.UNSTABLE and "margin" in got:
            # the linearized CoM was off: raise the QP's margin by the shortfall, re-linearize
            m_eff += (margin - got["margin"]) + 0.005
            about = dstar
            status = Status.ITERATION_LIMIT
            message = f"after {it} linearization(s): {message}"
            continue
        # torque, friction or reach failure at the most-progress shift: back off along the
        # segment to the smallest shift (same linearization, so the QP rows hold on it)
        dmin = dstar if not d.any() else solve_at(about, m_eff, np.zeros(2))[0]
        if dmin is None:
            break
        st0, msg0, got0 = verify(dmin)
        if st0 is not Status.OK:
            status, message = st0, f"even the smallest shift fails: {msg0}"
            break
        lo, hi, best = 0.0, 1.0, got0
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            stm, _, gotm = verify(dmin + mid * (dstar - dmin))
            if stm is Status.OK:
                lo, best = mid, gotm
            else:
                hi = mid
        status, message = Status.OK, ""
        last.update(best)
        break
    build_time, solve_time, verify_time = times["build"], times["solve"], times["verify"]
    ok = status is Status.OK
    shift = last.get("shift", np.zeros(3)) if ok else np.zeros(3)
    fr = last.get("forces") if ok else None
    return ShiftResult(
        status,
        np.asarray(shift, dtype=float),
        stance=last["stance"] if ok else stance,
        swing_stance=last.get("swing") if ok else None,
        margin=float(last["margin"]) if ok else math.nan,
        lift_leg=i,
        direction=d,
        progress=float(d @ shift[:2]),
        torque_utilization=fr.max_utilization if fr is not None else math.nan,
        forces=fr,
        support_polygon=poly5,
        iterations=int(last.get("iterations", 0)),
        linearization=last.get("lin"),
        problem=last.get("problem"),
        solution=last.get("solution"),
        build_time=build_time,
        solve_time=solve_time,
        verify_time=verify_time,
        total_time=time.perf_counter() - t_start,
        message=message,
    )


def solve_shift(
    robot: AthleteModel,
    stance: Stance,
    lift_leg: int | str,
    terrain: Terrain,
    direction: Sequence[float] | np.ndarray | None = None,
    margin: float = 0.1,
    solver: str = "proxqp",
    *,
    lift_height: float = DEFAULT_LIFT_HEIGHT,
    clearance: float = 0.3,
    max_shift: float = 1.0,
    max_dz: float = 0.3,
    trust_dz: float = 0.15,
    pull: float = 0.5,
    pull_z: float = 2.0,
    reach_margin: float = 0.05,
    mu: float | np.ndarray | None = None,
    check_torque: bool = True,
    max_iter: int = 4,
    force_solver: str | None = None,
    max_torque: float = 1.0,
    memo: StanceMemo | None = None,
) -> ShiftResult:
    """Chassis translation after which ``lift_leg`` can be lifted (see the module docstring).

    Args:
        robot: the robot model.
        stance: the stance before the shift (its feet stay where they are).
        lift_leg: the leg to lift afterwards.
        terrain: the terrain (chassis clearance; friction for the force check).
        direction: ``(2,)`` direction of progress, or None for the smallest shift.
        margin: CoM margin [m] of the swing stance in the polygon of the other feet, >= 0.
        solver: qpsolvers backend of the shift QP.
        lift_height: lift [m] of the foot in the swing stance.
        clearance: chassis bottom above the highest terrain under it [m].
        max_shift: bound [m] on ``|dx|``, ``|dy|``; ``max_dz``: on ``|dz|``.
        trust_dz: half width [m] of the dz interval of one linearization.
        pull: weight [1/m] on ``|d_xy|^2`` (small: progress dominates); ``pull_z`` on dz^2.
        reach_margin: margin [m] of the reach polygons.
        mu: friction coefficient(s) of the force check (default: the terrain's layer).
        check_torque: verify the swing stance with :func:`contact_forces`.
        max_iter: linearize-solve-verify passes.
        force_solver: backend of the contact-force QP (default: ``solver``).
        max_torque: largest accepted torque utilisation [-] of the swing stance (1.0: the
            effort limits; lower keeps a reserve).
        memo: a :class:`StanceMemo` that keeps, per stance object, what the solve computes
            from the stance and these settings alone (the CoM linearization at a shift, the
            ground under the chassis, the reach rows of a ``dz`` interval), so that another
            solve on the same stance (the other direction, or after a re-linearization)
            looks them up: the answer is that of a solve without it. The caller keeps it
            for one robot and one terrain.

    Raises:
        InvalidInput: bad arguments.
        UnknownName: unknown leg or solver.
    """
    t_start = time.perf_counter()
    check_solver(solver)
    problem = ShiftProblem(
        robot,
        stance,
        lift_leg,
        terrain,
        direction,
        margin,
        lift_height=lift_height,
        clearance=clearance,
        max_shift=max_shift,
        max_dz=max_dz,
        trust_dz=trust_dz,
        pull=pull,
        pull_z=pull_z,
        reach_margin=reach_margin,
        mu=mu,
        check_torque=check_torque,
        max_iter=max_iter,
        max_torque=max_torque,
    )
    return _shift(problem, confirmed(solver), force_solver or solver, t_start, memo=memo)


def solve_shift_problem(
    problem: ShiftProblem,
    solver: str = "proxqp",
    *,
    force_solver: str | None = None,
    qp: QPSolve | None = None,
    force_qp: QPSolve | None = None,
) -> ShiftResult:
    """:func:`solve_shift` of a validated :class:`ShiftProblem`.

    Args:
        problem: the problem.
        solver: qpsolvers backend of the shift QP.
        force_solver: backend of the contact-force QP (default: ``solver``).
        qp: a callable solving one ``qpsolvers.Problem`` into a
            :class:`~athlete_opt.qp.QPOutcome` instead of ``solver`` (the warm solver passes a
            held QP); its failures are confirmed by :func:`~athlete_opt.qp.confirm_failure`.
        force_qp: the same for the contact-force (min-max) QP instead of ``force_solver``.

    Returns:
        A :class:`ShiftResult`.

    Raises:
        InvalidInput: ``problem`` is not a :class:`ShiftProblem`.
        UnknownName: unknown backend.
    """
    t_start = time.perf_counter()
    if not isinstance(problem, ShiftProblem):
        raise InvalidInput(f"problem must be a ShiftProblem, got {type(problem).__name__}")
    check_solver(solver)
    return _shift(problem, confirmed(solver, qp), force_solver or solver, t_start, force_qp)


def _solve_problem(
    problem: ShiftProblem,
    solver: str,
    force_solver: str | None,
    qp: QPSolve | None,
    force_qp: QPSolve | None,
    memo: StanceMemo | None,
    t_start: float,
) -> ShiftResult:
    """:func:`solve_shift_problem` (checked), with a warm solver's :class:`StanceMemo`."""
    return _shift(problem, confirmed(solver, qp), force_solver or solver, t_start, force_qp, memo)
