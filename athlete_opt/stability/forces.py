"""Contact forces of a static stance: equilibrium, friction cones and joint torque limits (a QP).

See :func:`contact_forces`.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np
import pinocchio as pin
from qpsolvers import Problem, Solution

from athlete_opt.errors import InvalidInput
from athlete_opt.qp import (
    QPOutcome,
    StackedWarmStart,
    check_solver,
    confirm_failure,
    solve_qp_problem,
    solve_stacked,
)
from athlete_opt.stability.problem import DEFAULT_MU, MAX_FACETS, ContactForceProblem
from athlete_opt.status import Status

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.stance import Stance
    from athlete_opt.terrain import Terrain

__all__ = [
    "DEFAULT_MU",
    "ContactForceProblem",
    "ForceResult",
    "contact_forces",
    "friction_pyramid",
    "solve_contact_forces",
]


_N_LEGS = 6


@dataclass
class ForceResult:
    """Contact forces that hold a stance, and the joint torques they need.

    Attributes:
        status: ``OK``; ``TORQUE_LIMIT`` (equilibrium with friction exists but needs a joint
            beyond its effort limit: ``forces`` are then the distribution with the smallest
            maximum utilisation, and ``max_utilization > 1``); ``UNSTABLE`` (no force
            distribution within the friction cones balances gravity: ``forces`` are zero);
            ``ITERATION_LIMIT`` / ``SOLVER_ERROR`` (the backend failed, see ``message``).
        forces: ``(6, 3)`` contact force [N] the ground exerts on each foot, world frame;
            zero rows for feet not in contact.
        tau: ``(nv,)`` generalized forces ``g(q) - sum_i J_i(q)^T f_i`` [N, N m] with ``J_i``
            the foot Jacobian (:meth:`AthleteModel.foot_jacobian`); the 6 base rows are the
            equilibrium residual (they vanish at equilibrium), the other rows the joint
            torques. The foot frame is fixed to the fork, so the wheel rows hold only the
            wheel's own gravity torque; see ``wheel_torque``.
        wheel_torque: ``(6,)`` torque [N m] each locked wheel's brake must hold:
            ``g_w - (a_w x (p - o_w)) . f`` with ``a_w`` the wheel axis, ``o_w`` the axle centre
            and ``p`` the contact point (the moment of the contact force about the axle).
        utilization: ``(nv,)`` ``|tau_j| / limit_j`` on the 36 leg-joint rows and
            ``|wheel_torque| / limit`` on the 6 wheel rows; 0 on the base rows (NaN if no
            equilibrium was found).
        max_utilization: largest entry of ``utilization`` (> 1 means over a limit).
        worst_joint: name of the joint with the largest utilisation.
        residual: largest equilibrium residual ``max |tau_base|`` [N or N m].
        mu: ``(6,)`` friction coefficients used per foot (NaN where not in contact).
        contacts: ``(6,)`` the feet that carried load.
        problem: the QP solved (decision variable ``x = f / force_scale``, 3 per contact foot
            in contact order; see :func:`contact_forces`).
        solution: its ``qpsolvers.Solution`` (primal ``x``, duals ``y`` of the 6 equilibrium
            rows, ``z`` of the inequalities).
        relaxed_problem: when the first QP was infeasible, the min-max-utilisation QP without
            torque limits that decided between ``TORQUE_LIMIT`` and ``UNSTABLE``.
        relaxed_solution: its solution.
        force_scale: ``F0 = m g / n_contacts`` [N], the unit of the decision variable.
        solver: backend name.
        build_time: time to build the QP(s) [s].
        solve_time: total backend time [s].
        message: why the status is not OK (empty when OK).
    """

    status: Status
    forces: np.ndarray
    tau: np.ndarray
    wheel_torque: np.ndarray
    utilization: np.ndarray
    max_utilization: float
    worst_joint: str
    residual: float
    mu: np.ndarray
    contacts: np.ndarray
    problem: Problem | None = field(default=None, repr=False)
    solution: Solution | None = field(default=None, repr=False)
    relaxed_problem: Problem | None = field(default=None, repr=False)
    relaxed_solution: Solution | None = field(default=None, repr=False)
    force_scale: float = 0.0
    solver: str = ""
    build_time: float = 0.0
    solve_time: float = 0.0
    message: str = ""

    @property
    def success(self) -> bool:
        """True only when ``status`` is OK."""
        return self.status.success

    @property
    def normal_forces(self) -> np.ndarray:
        """``(6,)`` vertical components [N] of the contact forces."""
        return self.forces[:, 2].copy()

    def __repr__(self) -> str:
        return (
            f"ForceResult(status={self.status.name}, max_utilization={self.max_utilization:.3f}"
            f" ({self.worst_joint}), residual={self.residual:.2e}, "
            f"fz={np.round(self.forces[:, 2], 1).tolist()} N)"
        )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two 3-vectors (``np.cross`` costs ~10 us per call)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents ``t1, t2`` with ``(t1, t2, n)`` right-handed.

    ``t1`` is world x projected on the tangent plane (world y if x is nearly normal).
    """
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = ref - float(ref @ n) * n
    t1 /= math.sqrt(float(t1 @ t1))
    return t1, _cross(n, t1)


class _RobotIds:
    """Joint / frame ids and joint names of a robot model, looked up once."""

    _cache: dict[int, tuple[object, _RobotIds]] = {}

    def __init__(self, robot: AthleteModel) -> None:
        self.wheel_joint = [robot.joint_id(f"leg{i}_wheel") for i in range(_N_LEGS)]
        self.wheel_v = np.array([robot.wheel_v_index(i) for i in range(_N_LEGS)])
        self.foot_frame = [robot.frame_id(f"leg{i}_foot") for i in range(_N_LEGS)]
        names = ["base"] * robot.model.nv
        for j in range(2, robot.model.njoints):
            jm = robot.model.joints[j]
            for r in range(jm.idx_v, jm.idx_v + jm.nv):
                names[r] = robot.model.names[j]
        self.names = names
        lim = robot.effort_limit
        self.rows = np.arange(6, robot.model.nv)  # 36 leg joints + 6 wheels
        self.lim_ok = bool(np.all(lim[self.rows] > 0.0))
        self.lim = lim[self.rows]
        self.inv_lim = 1.0 / self.lim if self.lim_ok else np.zeros_like(self.lim)
        self.weight = robot.mass * float(np.linalg.norm(robot.model.gravity.linear))
        self._legs: dict[tuple[int, ...], tuple[np.ndarray, ...]] = {}
        self._gather: dict[tuple[int, ...], tuple] = {}
        self._scales: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}
        # columns of the joints supporting each foot frame (the base and that leg's joints)
        model = robot.model
        self.support = np.zeros((_N_LEGS, model.nv))
        for i, fid in enumerate(self.foot_frame):
            for j in model.supports[model.frames[fid].parentJoint]:
                if j > 0:
                    jm = model.joints[j]
                    self.support[i, jm.idx_v : jm.idx_v + jm.nv] = 1.0

    def of_legs(self, legs: tuple[int, ...]) -> tuple[np.ndarray, ...]:
        """Index arrays of a contact set (made once per set).

        Returns:
            The support mask ``(k, nv, 1)``, the wheel velocity rows ``(k, 1)``, the force
            columns ``(k, 3)`` and ``arange(k)``.
        """
        hit = self._legs.get(legs)
        if hit is None:
            sel = list(legs)
            k = len(legs)
            hit = (
                self.support[sel][:, :, None],
                self.wheel_v[sel][:, None],
                np.arange(3 * k).reshape(k, 3),
                np.arange(k),
            )
            self._legs[legs] = hit
        return hit

    def gather(self, legs: tuple[int, ...]) -> tuple:
        """Where the foot Jacobian entries of a contact set live (made once per set).

        Returns:
            The foot frames, the number ``M`` of (foot, supporting column) pairs, the index
            arrays of :func:`_point_jacobians` over those pairs followed by the ``k`` (foot,
            wheel column) pairs, and the flat indices ``(3, M)`` / ``(3, k)`` of both sets in
            the ``(nv, 3k)`` matrix ``J^T``.
        """
        hit = self._gather.get(legs)
        if hit is None:
            k = len(legs)
            pos, col = np.nonzero(self.support[list(legs)])
            wheel = self.wheel_v[list(legs)]
            at = np.concatenate([pos, np.arange(k)])
            cols = np.concatenate([col, wheel])[None, :]
            xyz = np.arange(3)[:, None]
            # v + (w_a p_a - w_b p_b): (a, b) = (y, z), (z, x), (x, y) for the x, y, z rows
            a_idx, b_idx = np.array([[1], [2], [0]]), np.array([[2], [0], [1]])
            index = (cols, xyz, 3 + a_idx, 3 + b_idx, (b_idx, at[None, :]), (a_idx, at[None, :]))
            flat = cols * (3 * k) + 3 * at[None, :] + xyz
            m = pos.shape[0]
            # the same gathers as flat indices into J^T (nv, 6) and the points (3, k)
            flat_j = (cols * 6 + xyz, cols * 6 + 3 + a_idx, cols * 6 + 3 + b_idx)
            flat_p = (b_idx * k + at[None, :], a_idx * k + at[None, :])
            index = (*index, flat_j, flat_p)
            hit = ([self.foot_frame[i] for i in legs], m, index, flat[:, :m], flat[:, m:])
            self._gather[legs] = hit
        return hit

    def scales(self, k: int, min_normal: float) -> tuple[np.ndarray, np.ndarray]:
        """``(f0 / limit)[:, None]`` of the torque rows and the min-normal bounds of ``k`` feet.

        The same numbers as computing them per solve (``f0 = weight / k``); read-only, kept
        per ``(k, min_normal)``.
        """
        key = (k, min_normal)
        hit = self._scales.get(key)
        if hit is None:
            f0 = self.weight / k
            scale = (f0 * self.inv_lim)[:, None]
            h_norm = np.full(k, -min_normal / f0)
            scale.flags.writeable = False
            h_norm.flags.writeable = False
            hit = self._scales[key] = (scale, h_norm)
        return hit

    @classmethod
    def of(cls, robot: AthleteModel) -> _RobotIds:
        hit = cls._cache.get(id(robot.model))
        if hit is None or hit[0] is not robot.model:
            hit = (robot.model, cls(robot))
            cls._cache[id(robot.model)] = hit
        return hit[1]


def friction_pyramid(normal: np.ndarray, mu: float, facets: int = 4) -> np.ndarray:
    r"""Rows ``F`` ``(facets, 3)`` of an inscribed linearized friction cone, ``F f <= 0``.

    With tangents ``t1, t2`` of the unit ``normal`` ``n`` and ``theta_k = 2 pi k / facets``:

    .. math::  (\cos\theta_k\, t_1 + \sin\theta_k\, t_2)^\top f
               - \mu \cos(\pi / m)\, n^\top f \le 0, \quad k = 0..m-1

    The polygonal cone's vertices lie on the true cone ``|f_t| <= mu f_n``, so every force it
    admits satisfies Coulomb friction (an inner approximation: 4 facets keep ``mu / sqrt 2``
    along the facet normals, 8 facets ``0.92 mu``).

    Raises:
        InvalidInput: ``facets < 3`` or ``> MAX_FACETS``, ``mu < 0`` or a zero normal.
    """
    if int(facets) != facets or facets < 3:
        raise InvalidInput(f"facets must be an integer >= 3, got {facets}")
    if not math.isfinite(mu) or mu < 0.0:
        raise InvalidInput(f"friction coefficient must be finite and >= 0, got {mu}")
    n = np.asarray(normal, dtype=float)
    nn = np.linalg.norm(n)
    if n.shape != (3,) or not nn > 0.0 or not np.isfinite(nn):
        raise InvalidInput(f"normal must be a finite non-zero (3,) vector, got {normal}")
    if facets > MAX_FACETS:
        raise InvalidInput(f"facets must be <= {MAX_FACETS}, got {facets}")
    return _pyramid(n / nn, float(mu), int(facets))


_FACET_TRIG: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}


def _pyramids(normals: np.ndarray, mu: np.ndarray, facets: int) -> np.ndarray:
    """:func:`friction_pyramid` rows ``(k, facets, 3)`` of ``k`` unit normals, vectorized."""
    trig = _FACET_TRIG.get(facets)
    if trig is None:
        th = 2.0 * np.pi * np.arange(facets) / facets
        trig = (np.cos(th)[None, :, None], np.sin(th)[None, :, None], math.cos(math.pi / facets))
        _FACET_TRIG[facets] = trig
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    # tangents as in _tangents: t1 = ref - (ref . n) n normalised (ref = x, or y if x ~ n)
    ref = np.zeros_like(n)
    use_x = np.abs(n[:, 0]) < 0.9
    ref[use_x, 0] = 1.0
    ref[~use_x, 1] = 1.0
    t1 = ref - np.sum(ref * n, axis=1, keepdims=True) * n
    t1 /= np.sqrt(np.sum(t1 * t1, axis=1, keepdims=True))
    t2 = np.cross(n, t1)
    cone = (np.asarray(mu, dtype=float).reshape(-1, 1) * trig[2]) * n
    return trig[0] * t1[:, None, :] + trig[1] * t2[:, None, :] - cone[:, None, :]


_FRICTION_ROWS: OrderedDict[tuple, tuple[np.ndarray, np.ndarray]] = OrderedDict()
_FRICTION_ROWS_SIZE = 256


def _friction_rows(
    normals: np.ndarray, mu: np.ndarray, facets: int
) -> tuple[np.ndarray, np.ndarray]:
    """Block-diagonal pyramid rows ``(facets k, 3k)`` and normal rows ``(k, 3k)``, cached.

    Keyed on the exact normals, coefficients and facets (stances of one solve share them);
    the arrays are read-only.
    """
    key = (normals.tobytes(), mu.tobytes(), facets)
    hit = _FRICTION_ROWS.get(key)
    if hit is not None:
        _FRICTION_ROWS.move_to_end(key)
        return hit
    k = normals.shape[0]
    diag = np.arange(k)
    blocks = np.zeros((k, facets, k, 3))
    blocks[diag, :, diag, :] = _pyramids(normals, mu, facets)
    rows_n = np.zeros((k, k, 3))
    rows_n[diag, diag, :] = -normals
    hit = (blocks.reshape(k * facets, 3 * k), rows_n.reshape(k, 3 * k))
    for arr in hit:
        arr.flags.writeable = False
    _FRICTION_ROWS[key] = hit
    if len(_FRICTION_ROWS) > _FRICTION_ROWS_SIZE:
        _FRICTION_ROWS.popitem(last=False)
    return hit


def _pyramid(n: np.ndarray, mu: float, facets: int) -> np.ndarray:
    """:func:`friction_pyramid` of one unit normal, unchecked."""
    return _pyramids(n[None, :], np.array([mu]), facets)[0]


#: ``P, q`` of the min-max QP per (variables, regularization) (private: handed out as copies).
_MIN_MAX_COST: dict[tuple[int, float], tuple[np.ndarray, np.ndarray]] = {}
#: Constant parts of the stacked min-max rows per ``(variables, friction rows, torque rows)``
#: (private: handed out as copies).
_STACKED_TEMPLATE: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}
#: Backends :func:`~athlete_opt.qp.solve_stacked` calls directly.
_STACKED = frozenset(("daqp", "proxqp"))


def _point_jacobians(jj: np.ndarray, pt: np.ndarray, gather: tuple) -> np.ndarray:
    """``v_c + w_c x p_i`` ``(3, M)`` of the joint Jacobian columns and points of ``gather``.

    ``jj``: ``(6, nv)`` joint Jacobians (linear rows first); ``pt``: ``(3, k)`` points.
    """
    (iv, ia, ib), (ipa, ipb) = gather[6], gather[7]
    # flat gathers from J^T (C-ordered: J is column-major) and the points: the same entries
    # as jj[rv, cols], jj[ra, cols], pt[pa], ... at half the cost
    jf = jj.T.reshape(-1)
    pf = pt.reshape(-1)
    return jf[iv] + (jf[ia] * pf[ipa] - jf[ib] * pf[ipb])


class _ForceQP:
    """Matrices of the contact-force QP in the scaled variable ``x = f / F0``."""

    def __init__(
        self,
        robot: AthleteModel,
        stance: Stance,
        q: np.ndarray,
        legs: tuple[int, ...],
        mu: np.ndarray,
        min_normal: float,
        facets: int,
        regularization: float,
    ) -> None:
        model, data = robot.model, robot.data
        nv = model.nv
        k = len(legs)
        ids = _RobotIds.of(robot)
        if not ids.lim_ok:
            raise InvalidInput("the robot model has a joint with a non-positive effort limit")
        self.k = k
        self.legs = legs
        # one kinematics pass: gravity, then every Jacobian, frame and wheel axis from it
        self.g = g = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.computeJointJacobians(model, data, q)
        self.weight = ids.weight
        self.f0 = f0 = ids.weight / k
        # Foot Jacobians (translational, world-aligned) from the joint Jacobians in one pass:
        # the linear velocity of foot point p due to joint column c is v_c + w_c x p (world),
        # over the joints supporting the foot frame; for the wheel column (not supporting the
        # fork-fixed foot frame) the same expression is the brake lever a_w x (p - o_w).
        jj = data.J  # (6, nv) world-frame joint Jacobians
        frames, m, index, flat, flat_w = ids.gather(legs)
        # the foot frames only (bitwise what updateFramePlacements gives them, at half the cost)
        place = pin.updateFramePlacement
        pt = np.array([place(model, data, f).translation for f in frames]).T  # (3, k)
        vals = _point_jacobians(jj, pt, index)
        jt = np.zeros((nv, 3 * k))  # tau = g - jt f (only the supporting columns are non-zero)
        jt.flat[flat] = vals[:, :m]
        jw = jt.copy()  # with the locked-wheel brake rows
        jw.flat[flat_w] = vals[:, m:]
        self.jt = jt
        self.wheel_v = ids.wheel_v
        self.jw = jw
        self.rows = ids.rows
        self.lim = ids.lim
        self.inv_lim = ids.inv_lim
        scale, h_norm = ids.scales(k, min_normal)
        # utilisation u = a - B x over the non-base rows (6..nv-1)
        self.a = g[6:] * ids.inv_lim
        self.B = jw[6:] * scale
        # equilibrium (base rows), scaled by the weight
        self.A_eq = jt[:6] * (f0 / ids.weight)
        self.b_eq = g[:6] / ids.weight
        # friction pyramids and minimum normal force
        sel = list(legs)
        self.G_fric, self.G_norm = _friction_rows(stance.normals[sel], mu[sel], facets)
        self.h_norm = h_norm
        self.reg = float(regularization)

    @property
    def h_fric(self) -> np.ndarray:
        """Right-hand side of the friction rows (zeros)."""
        return np.zeros(self.G_fric.shape[0])

    def torque_problem(self) -> Problem:
        """Min sum u_j^2 + reg |x|^2  s.t. equilibrium, friction, min normal, |u_j| <= 1."""
        n = 3 * self.k
        P = 2.0 * (self.B.T @ self.B + self.reg * np.eye(n))
        qv = -2.0 * self.B.T @ self.a
        G = np.vstack([self.G_fric, self.G_norm, self.B, -self.B])
        h = np.concatenate([self.h_fric, self.h_norm, 1.0 + self.a, 1.0 - self.a])
        return Problem(0.5 * (P + P.T), qv, G, h, self.A_eq, self.b_eq)

    def min_max_problem(self) -> Problem:
        """Variables ``[x, t]``: min t + reg |x|^2 s.t. equilibrium, friction, |u_j| <= t."""
        n = 3 * self.k
        P = np.zeros((n + 1, n + 1))
        P.flat[:: n + 2] = 2.0 * self.reg
        P[n, n] = 2.0e-6
        qv = np.zeros(n + 1)
        qv[n] = 1.0
        m = self.B.shape[0]
        nf = self.G_fric.shape[0]
        r0 = nf + self.k
        # rows [friction; min normal; -B x - t <= -a; B x - t <= a], filled in one array
        G = np.empty((r0 + 2 * m, n + 1))
        G[:nf, :n] = self.G_fric
        G[nf:r0, :n] = self.G_norm
        G[:r0, n] = 0.0
        np.negative(self.B, out=G[r0 : r0 + m, :n])
        G[r0 + m :, :n] = self.B
        G[r0:, n] = -1.0
        h = np.empty(r0 + 2 * m)
        h[:nf] = 0.0
        h[nf:r0] = self.h_norm
        np.negative(self.a, out=h[r0 : r0 + m])
        h[r0 + m :] = self.a
        A = np.empty((6, n + 1))
        A[:, :n] = self.A_eq
        A[:, n] = 0.0
        return Problem(P, qv, G, h, A, self.b_eq)

    def min_max_stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """:meth:`min_max_problem` as ``P, q`` and the stacked rows ``[G; A]``, ``[h; b]``.

        The same numbers (the inequality rows first, then the 6 equilibrium rows), in the
        layout :func:`~athlete_opt.qp.solve_stacked` passes to the backend; also the number
        of inequality rows.
        """
        n = 3 * self.k
        key = (n, self.reg)
        hit = _MIN_MAX_COST.get(key)
        if hit is None:
            P = np.zeros((n + 1, n + 1))
            P.flat[:: n + 2] = 2.0 * self.reg
            P[n, n] = 2.0e-6
            qv = np.zeros(n + 1)
            qv[n] = 1.0
            hit = _MIN_MAX_COST[key] = (P, qv)
        m = self.B.shape[0]
        nf = self.G_fric.shape[0]
        r0 = nf + self.k
        r1 = r0 + 2 * m
        # the constant entries (the t column, the zero friction bounds) from a template of
        # this shape, then the blocks of this stance written in place
        tkey = (n, nf, m)
        tmpl = _STACKED_TEMPLATE.get(tkey)
        if tmpl is None:
            t_m = np.zeros((r1 + 6, n + 1))
            t_m[r0:r1, n] = -1.0
            tmpl = _STACKED_TEMPLATE[tkey] = (t_m, np.zeros(r1 + 6))
        M = tmpl[0].copy()
        M[:nf, :n] = self.G_fric
        M[nf:r0, :n] = self.G_norm
        np.negative(self.B, out=M[r0 : r0 + m, :n])
        M[r0 + m : r1, :n] = self.B
        M[r1:, :n] = self.A_eq
        bound = tmpl[1].copy()
        bound[nf:r0] = self.h_norm
        np.negative(self.a, out=bound[r0 : r0 + m])
        bound[r0 + m : r1] = self.a
        bound[r1:] = self.b_eq
        # copies: the problem is handed out (and qpsolvers' daqp wants writable arrays)
        return hit[0].copy(), hit[1].copy(), M, bound, r1

    def forces(self, x: np.ndarray) -> np.ndarray:
        if self.k == _N_LEGS:  # every foot: the same products, no scatter
            return self.f0 * np.asarray(x[: 3 * _N_LEGS]).reshape(_N_LEGS, 3)
        f = np.zeros((_N_LEGS, 3))
        f[self.legs, :] = self.f0 * np.asarray(x[: 3 * self.k]).reshape(self.k, 3)
        return f


def _joint_names(robot: AthleteModel) -> list[str]:
    """Joint name of each velocity index (base rows named ``base``)."""
    return _RobotIds.of(robot).names


def _evaluate(
    robot: AthleteModel, built: _ForceQP, forces: np.ndarray, x: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, str, float]:
    """tau, wheel torque, utilisation, max utilisation, worst joint, residual of ``forces``.

    ``x``: the scaled QP solution ``forces`` come from (the same products, no gather).
    """
    fv = forces[list(built.legs)].ravel() if x is None else built.f0 * x[: 3 * built.k]
    tau = built.g - built.jt @ fv
    full = built.g - built.jw @ fv
    wheel = full[built.wheel_v]
    util = np.zeros(robot.model.nv)
    np.multiply(np.abs(full[6:]), built.inv_lim, out=util[6:])
    j = int(util.argmax())
    res = float(max(map(abs, tau[:6].tolist())))
    return tau, wheel, util, float(util[j]), _joint_names(robot)[j], res


def contact_forces(
    robot: AthleteModel,
    stance: Stance,
    mu: float | np.ndarray | None = None,
    *,
    terrain: Terrain | None = None,
    q: np.ndarray | None = None,
    min_normal: float = 50.0,
    facets: int = 4,
    objective: Literal["min_max", "quadratic"] = "min_max",
    regularization: float = 1e-3,
    solver: str = "proxqp",
    surface_tol: float = 0.2,
) -> ForceResult:
    r"""Contact forces that hold ``stance`` still, within friction and joint torque limits.

    Decision variable: the force ``f_i`` (world frame) the ground exerts on each foot in
    contact, scaled as ``x_i = f_i / F0`` with ``F0 = m g / k`` (``k`` feet in contact). With
    ``g(q)`` the generalized gravity and ``J_i(q)`` the foot Jacobians (translational,
    world-aligned), the generalized forces are ``tau(f) = g - sum_i J_i^T f_i``, and the torque
    utilisation of joint ``j`` is ``u_j(f) = tau_j(f) / limit_j``. The constraints are

    .. math::

        & \tau_{\text{base}}(f) = 0
            \quad\text{(6 rows: forces and moments, i.e. whole-body static equilibrium)} \\
        & F(n_i, \mu_i) f_i \le 0 \quad\text{(inscribed friction pyramid in the frame of
            the terrain normal } n_i\text{)} \\
        & n_i^\top f_i \ge f_{\min}

    and the torque rows run over the 36 leg joints (URDF effort limits) and the 6 locked
    wheels (their brake torque ``wheel_torque``, the moment of the contact force about the
    axle, within the wheel's effort limit; the foot frame is on the fork, so the foot Jacobian
    alone would miss it).

    ``objective="min_max"`` (default): one QP over ``(f, t)``,

    .. math:: \min_{f, t}\ t + \epsilon \textstyle\sum_i |f_i / F_0|^2 + 10^{-6} t^2
              \quad\text{s.t. the constraints above and } |u_j(f)| \le t\ \forall j

    so ``max_utilization`` is the smallest maximum utilisation any force distribution achieves
    (the robot model's torque facts are stated in these terms): ``OK`` if ``t <= 1``,
    ``TORQUE_LIMIT`` if ``t > 1`` (equilibrium with friction exists, only the torque limits
    fail: exactly "infeasible with the torque rows, feasible without"), ``UNSTABLE`` if the
    QP is infeasible (no force distribution within the friction cones balances gravity).

    ``objective="quadratic"``: ``min sum_j u_j^2 + epsilon sum_i |f_i / F0|^2`` subject to the
    constraints and ``|u_j| <= 1``: the least-effort distribution (its largest utilisation is
    in general higher than the min-max one). If infeasible, the min-max QP (no limit on ``t``)
    decides between ``TORQUE_LIMIT`` (returning its forces) and ``UNSTABLE``.

    Both objectives are strictly convex, so the answer is unique and the same on every backend.

    Args:
        robot: the robot model.
        stance: the stance; its ``contacts`` choose the feet that carry load and its
            ``normals`` orient the friction cones.
        mu: Coulomb friction coefficient [-], a number or ``(6,)`` per foot. Default: the
            terrain's friction layer under each foot if ``terrain`` is given, else
            :data:`DEFAULT_MU` (0.5).
        terrain: terrain whose friction layer gives ``mu`` (ignored if ``mu`` is given).
        q: configuration ``(nq,)`` (default ``stance.q``).
        min_normal: minimum normal force per foot in contact [N], >= 0.
        facets: facets of each friction pyramid (>= 3; 4 or 8 are usual).
        objective: ``"min_max"`` (default) or ``"quadratic"``, see above.
        regularization: ``epsilon`` above [-], > 0.
        solver: qpsolvers backend name (``"proxqp"``, ``"daqp"``, ``"osqp"``, ``"clarabel"``).
            A failed solve is re-solved by a second backend (:func:`~athlete_opt.qp.
            confirm_failure`) before ``UNSTABLE`` is reported, so the status does not depend
            on one backend's convergence.
        surface_tol: with ``terrain``, largest distance [m] between a foot in contact and the
            terrain surface under it (``terrain.height_at``; a wheel on a rock edge touches it
            off the interpolated surface, so the default is 0.2 m).

    Returns:
        A :class:`ForceResult` (never None; a failed solve is a status).

    Raises:
        InvalidInput: bad ``mu``, ``min_normal``, ``facets`` (3 to :data:`MAX_FACETS`),
            ``objective``, ``q``, a stance of another robot, or (with ``terrain``) a foot in
            contact more than ``surface_tol`` above or below the terrain.
        UnknownName: ``solver`` is not an installed backend.
    """
    t_build = time.perf_counter()
    check_solver(solver)
    problem = ContactForceProblem(
        robot,
        stance,
        mu,
        terrain=terrain,
        q=q,
        min_normal=min_normal,
        facets=facets,
        objective=objective,
        regularization=regularization,
        surface_tol=surface_tol,
    )
    return _solve(problem, solver, t_build)


def solve_contact_forces(
    problem: ContactForceProblem,
    solver: str = "proxqp",
    *,
    qp: Callable[[Problem], QPOutcome] | StackedWarmStart | None = None,
) -> ForceResult:
    """:func:`contact_forces` of a validated :class:`ContactForceProblem`.

    Args:
        problem: the problem.
        solver: backend name.
        qp: a callable solving the min-max QP (``objective="min_max"``) into a
            :class:`~athlete_opt.qp.QPOutcome` instead of ``solver`` (the warm solver objects
            pass a held, warm-started QP); its failures are re-solved by the referee backend
            (:func:`~athlete_opt.qp.confirm_failure`) as usual. Or a
            :class:`~athlete_opt.qp.StackedWarmStart`: the direct daqp / proxqp path, daqp
            started from the multipliers of the last solve of the same shape.

    Raises:
        InvalidInput: ``problem`` is not a :class:`ContactForceProblem`.
        UnknownName: ``solver`` is not an installed backend.
    """
    t_build = time.perf_counter()
    if not isinstance(problem, ContactForceProblem):
        raise InvalidInput(f"problem must be a ContactForceProblem, got {type(problem).__name__}")
    check_solver(solver)
    return _solve(problem, solver, t_build, qp)


def _solve(
    pb: ContactForceProblem,
    solver: str,
    t_build: float,
    qp: Callable[[Problem], QPOutcome] | StackedWarmStart | None = None,
) -> ForceResult:
    robot, stance, qq, legs, mus = pb.robot, pb.stance, pb.config, pb.legs, pb.mus
    objective = pb.objective
    nv = robot.model.nv
    if not legs:
        g = robot.gravity(qq)
        return ForceResult(
            Status.UNSTABLE,
            np.zeros((_N_LEGS, 3)),
            g,
            np.zeros(_N_LEGS),
            np.full(nv, np.nan),
            math.nan,
            "",
            float(np.max(np.abs(g[:6]))),
            np.full(_N_LEGS, np.nan),
            stance.contacts.copy(),
            solver=solver,
            build_time=time.perf_counter() - t_build,
            message="no foot is in contact: nothing can balance gravity",
        )
    built = _ForceQP(robot, stance, qq, legs, mus, pb.min_normal, pb.facets, pb.regularization)
    out = None
    warm = None
    if isinstance(qp, StackedWarmStart):
        warm, qp = qp, None
    if qp is None and objective == "min_max" and solver in _STACKED:
        # the min-max QP in the backend's own stacked layout, solved directly; anything but a
        # clean solve goes the full way below (same problem, same backend: the same answer)
        P, qv, M, bound, n_ineq = built.min_max_stacked()
        build_time = time.perf_counter() - t_build
        t0 = time.perf_counter()
        sol = solve_stacked(solver, P, qv, M, bound, n_ineq, warm=warm)
        if sol is not None:
            dt = time.perf_counter() - t0
            problem = sol.problem = Problem(
                P,
                qv,
                M[:n_ineq],
                bound[:n_ineq],
                M[n_ineq:],
                bound[n_ineq:],
            )
            out = QPOutcome(sol, Status.OK, "", dt)
    if out is None:
        problem = built.torque_problem() if objective == "quadratic" else built.min_max_problem()
        build_time = time.perf_counter() - t_build
        out = _first_solve(problem, solver, objective, qp)
    solve_time = out.solve_time
    relaxed_problem = relaxed_solution = None

    def result(status: Status, x: np.ndarray | None, message: str) -> ForceResult:
        if x is None:
            forces = np.zeros((_N_LEGS, 3))
            tau = built.g.copy()
            wheel = np.zeros(_N_LEGS)
            util = np.full(nv, np.nan)
            umax, worst, res = math.nan, "", float(np.max(np.abs(tau[:6])))
        else:
            forces = built.forces(x)
            tau, wheel, util, umax, worst, res = _evaluate(robot, built, forces, x)
        return ForceResult(
            status,
            forces,
            tau,
            wheel,
            util,
            umax,
            worst,
            res,
            mus,
            stance.contacts.copy(),
            problem,
            out.solution,
            relaxed_problem,
            relaxed_solution,
            built.f0,
            solver,
            build_time,
            solve_time,
            message,
        )

    if objective == "min_max":
        if out.status is Status.OK:
            r = result(Status.OK, out.solution.x, "")
            if r.max_utilization > 1.0 + 1e-6:
                r.status = Status.TORQUE_LIMIT
                r.message = _torque_message(r)
            return r
        if out.status is Status.INFEASIBLE:
            return result(Status.UNSTABLE, None, _unstable_message(legs, mus, out.message))
        return result(out.status, None, out.message)

    if out.status is Status.OK:
        return result(Status.OK, out.solution.x, "")
    if out.status is not Status.INFEASIBLE:
        return result(out.status, None, out.message)
    # Infeasible: is it the torque rows (TORQUE_LIMIT) or equilibrium itself (UNSTABLE)?
    t0 = time.perf_counter()
    relaxed_problem = built.min_max_problem()
    build_time += time.perf_counter() - t0
    rel = confirm_failure(relaxed_problem, solver, solve_qp_problem(relaxed_problem, solver))
    relaxed_solution = rel.solution
    solve_time += rel.solve_time
    if rel.status is Status.OK:
        r = result(Status.TORQUE_LIMIT, rel.solution.x, "")
        if r.max_utilization > 1.0 + 1e-6:
            r.message = _torque_message(r)
            return r
        # The limits are feasible after all: the first solve failed numerically. Solve again
        # with the backend's default (robust) settings.
        again = solve_qp_problem(problem, solver)
        solve_time += again.solve_time
        if again.status is Status.OK:
            out = again
            relaxed_problem = relaxed_solution = None
            return result(Status.OK, again.solution.x, "")
        r.status = Status.OK
        r.message = f"first solve failed ({out.message}); forces from the min-max QP"
        r.solve_time = solve_time
        return r
    if rel.status is Status.INFEASIBLE:
        return result(Status.UNSTABLE, None, _unstable_message(legs, mus, rel.message))
    return result(rel.status, None, rel.message)


def _first_solve(
    problem: Problem,
    solver: str,
    objective: str,
    qp: Callable[[Problem], QPOutcome] | None,
) -> QPOutcome:
    """The first solve of the contact-force QP (a min-max failure confirmed by the referee)."""
    # proxqp: detect infeasibility fast on the first solve (the torque rows are the usual cause);
    # a false "infeasible" is caught later when the min-max QP finds the limits feasible.
    fast = {"primal_infeasibility_solving": False} if solver == "proxqp" else None
    if qp is not None and objective == "min_max":
        out = qp(problem)
    else:
        out = solve_qp_problem(problem, solver, settings=fast if objective == "quadratic" else None)
    if objective == "min_max":
        out = confirm_failure(problem, solver, out)
    return out


def _torque_message(r: ForceResult) -> str:
    return (
        f"equilibrium needs {r.max_utilization:.2f} x the effort limit of {r.worst_joint} "
        "(best distribution); bring the feet closer to the chassis, change its height or "
        "shift it over the support polygon"
    )


def _unstable_message(legs: tuple[int, ...], mus: np.ndarray, why: str) -> str:
    return (
        f"no contact forces on feet {list(legs)} (friction {np.round(mus[list(legs)], 2).tolist()})"
        f" balance gravity: the CoM is outside the support polygon or the ground is too steep "
        f"for the friction ({why})"
    )
