r"""The step NLP, generated once and reused: one parametric ``nlpsol`` per leg shape.

Building an NLP and letting CasADi generate its derivatives cost more than solving it (about
0.3 s against 0.2 s for one step, with ipopt's limited-memory Hessian). Here everything that
changes from one step to the next enters one generated solver as a number:

* the chassis placement and the leg's mounting on it: the parameter ``base`` (a ``4 x 4``
  placement, see :func:`leg_base`), so the six identical legs of the robot share one solver
  (a leg with another link geometry gets its own);
* the terrain: a window of ``W x W`` B-spline control points around the swing
  (:func:`terrain_window`), so one solver serves every terrain. The ipopt solver reads it
  through a callback (:class:`_TerrainCallback`: heights and slopes of every stage's points in
  one call per evaluation of a compiled C loop, :mod:`~athlete_opt.trajectory.spline_kernel`,
  or, without a compiler, of numpy, the last result kept); fatrop, which differentiates the
  look-up itself,
  gets the window's ``1.4 x 10^5`` numbers as parameters;
* the seed the cost pulls towards, the acceleration scaling and the cost weights: parameters;
* the start and goal, joint, velocity and acceleration limits and the duration's range (or its
  fixed value): variable bounds;
* which clearance constraints are imposed and with which margin, the vertical lift-off and
  touch-down knots and the intervals with torque limits: constraint bounds, infinite where a
  constraint is off.

**Terrain model.** A uniform bicubic B-spline with a knot every cell (de Boor, "A Practical
Guide to Splines", 1978). On the cell ``[x_i, x_{i+1}] x [y_j, y_{j+1}]`` with local
coordinates ``(u, v)`` in ``[0, 1]``::

    z = sum_{a, b = 0..3} B_a(u) B_b(v) C[j - 1 + b, i - 1 + a]

with ``B_0 = (1 - u)^3 / 6``, ``B_1 = (3u^3 - 6u^2 + 4) / 6``, ``B_2 = (-3u^3 + 3u^2 + 3u + 1)
/ 6``, ``B_3 = u^3 / 6``. The control points ``C`` are the terrain heights (unknown cells filled
by :func:`~athlete_opt.trajectory.collision.fill_unknown`) through a 3 x 3 maximum filter, so
the spline lies on or above the bilinear interpolation of the grid everywhere (on a cell, the
weights of the two nearer control points of each axis dominate the linear weights, and each
control point is at least the height of the grid nodes next to it): a clearance constraint on
it is conservative, and it does not ring at a ledge's edge as an interpolating spline does.
Unlike ``casadi.interpolant("bspline")`` it needs no fit (5 s for a 14 m x 10 m map at 5 cm).
The 16 control points of a cell come from one table look-up (a parametric ``"linear"``
``casadi.interpolant`` evaluated at the cell's integer indices returns the stored values
exactly), the polynomial is plain SX.

**Derivatives.** A clearance row is ``c = z(q) - h(x(q), y(q)) - r``; its Jacobian row is
formed as ``dz - h_x dx - h_y dy`` with the spline's slope in closed form, so automatic
differentiation never runs through the look-up. The Hessian of the Lagrangian is exact for the
cost, the dynamics and the foot rows and includes the clearance rows' kinematic curvature
(``d2z - h_x d2x - h_y d2y``); it leaves out the terrain's own curvature and that of the torque
rows (a Gauss-Newton-like approximation; the RNEA's Hessian would cost more than the rest of
the solve). All derivatives are generated for one stage and assembled (MX) for the ``N``
stages.

**Layout** (stage-wise): ``w = (X_0, U_0, X_1, U_1, ..., X_N)`` with ``X_k = (q_k, v_k, T)``
(13) and ``U_k = a_k`` (6); stage ``k < N`` holds the gap-closing constraint ``X_{k+1} -
F(X_k, U_k) = 0`` first, then its path rows: the foot position (3), the clearances of the
``P`` points at the knot and at the middle of the interval (``2 P``), and, in the solver
variant with torque rows, the joint torques at both ends of the interval (12).

The stage functions are mapped over the ``N`` stages (ipopt). Their Jacobian and Hessian blocks
(about 6700 operations each) are compiled to machine code once per machine when a C compiler is
there (:mod:`~athlete_opt.trajectory.compiled`; the same numbers, bitwise), about ten times
faster than CasADi's virtual machine. The generated solvers are kept per process
(:func:`get_step_solver`); the first costs about 0.15 s (plus, once per machine, the
compilation: about 12 s of CPU for the two variants, with and without torque rows).

**Free rows.** A step constrains only some rows (the clearances near the terrain, the vertical
lift-off and touch-down, the torques where they matter); the others have two infinite bounds.
ipopt would keep each as an inequality with a free slack in its KKT system at every iteration,
so :meth:`StepSolver.solve` hands ipopt an ``nlpsol`` of the bounded rows only (its functions
are rows of the full ones: the same NLP, about 25% faster), one per set of bounded rows, cached
(steps of a sequence share a few sets; a new one costs about 15 ms). The full solver stays as
:attr:`StepSolver.solver`.
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np
from scipy.ndimage import maximum_filter

from athlete_opt.errors import InvalidInput
from athlete_opt.robot import N_LEGS
from athlete_opt.trajectory import compiled
from athlete_opt.trajectory.collision import fill_unknown
from athlete_opt.trajectory.compiled import compiled_functions
from athlete_opt.trajectory.kinematics import LegKinematics, base_matrix, leg_kinematics
from athlete_opt.trajectory.spline_kernel import evaluate, spline_kernel

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.terrain import Terrain

__all__ = [
    "NU",
    "NX",
    "WINDOW",
    "ClearancePoint",
    "StepSolver",
    "TerrainWindow",
    "clearance_points",
    "get_step_solver",
    "leg_base",
    "terrain_heights",
    "terrain_window",
]

#: Size of a stage's state ``(q, v, T)`` and control ``a``.
NX, NU = 13, 6
#: Nodes per side of the terrain window the solver sees.
WINDOW = 96
#: Rows of a stage's foot and torque blocks.
_FOOT, _TORQUE = 3, 12
_CELLS = (WINDOW - 1) * (WINDOW - 1) * 16

_POINTS: dict[tuple, tuple[Any, tuple[ClearancePoint, ...]]] = {}
_HEIGHTS: dict[int, tuple[Any, np.ndarray, np.ndarray]] = {}
_SOLVERS: dict[tuple, tuple[Any, StepSolver]] = {}
_CACHE = 4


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
    key = (id(robot), i, int(thigh_points), int(shin_points), int(wheel_points))
    hit = _POINTS.get(key)
    if hit is not None and hit[0] is robot:
        return list(hit[1])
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
    _POINTS[key] = (robot, tuple(out))
    return out


def terrain_heights(terrain: Terrain) -> tuple[np.ndarray, np.ndarray]:
    """The filled heights of ``terrain`` and its B-spline control points (cached, last 4).

    Returns ``(heights (rows, cols), control (rows + 2, cols + 2))``: ``control[j + 1, i + 1]``
    belongs to the grid node ``(x_i, y_j)``; it is the 3 x 3 maximum of the filled heights, the
    border repeated one node outwards.
    """
    hit = _HEIGHTS.get(id(terrain))
    if hit is not None and hit[0] is terrain:
        return hit[1], hit[2]
    heights = fill_unknown(terrain)
    ctrl = np.pad(maximum_filter(heights, size=3, mode="nearest"), 1, mode="edge")
    if len(_HEIGHTS) >= _CACHE:
        _HEIGHTS.pop(next(iter(_HEIGHTS)))
    _HEIGHTS[id(terrain)] = (terrain, heights, ctrl)
    return heights, ctrl


@dataclass(frozen=True)
class TerrainWindow:
    """The terrain as the solver sees it: ``WINDOW x WINDOW`` nodes of B-spline control points.

    Attributes:
        origin: ``(x, y)`` of node ``(0, 0)`` [m], world frame.
        cell: node spacing [m] (the terrain's resolution, or a multiple of it for a wide swing).
        table: ``((WINDOW - 1)^2 * 16,)``: the 16 control points of each cell, cell ``(i, j)``
            at ``16 (i + (WINDOW - 1) j)``, control point ``(a, b)`` at ``4 b + a``.
        top: the highest control point [m].
    """

    origin: tuple[float, float]
    cell: float
    table: np.ndarray
    top: float

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] of the window."""
        span = (WINDOW - 1) * self.cell
        x0, y0 = self.origin
        return (x0, x0 + span, y0, y0 + span)

    def height(self, xy: np.ndarray) -> np.ndarray:
        """Spline heights ``(k,)`` [m] at points ``(k, 2)`` (numpy; the solver's model)."""
        xy = np.atleast_2d(np.asarray(xy, float))
        if spline_kernel() is not None:
            return self._height_slope(xy)[:, 0]
        s = (xy - np.asarray(self.origin)) / self.cell
        c = np.clip(np.floor(s), 0, WINDOW - 2).astype(int)
        u, v = (s - c).T
        cells = self.table.reshape(WINDOW - 1, WINDOW - 1, 4, 4)[c[:, 1], c[:, 0]]  # [b, a]
        bu, bv = np.array(_basis(u)), np.array(_basis(v))  # (4, k)
        return np.einsum("ak,bk,kba->k", bu, bv, cells)

    def height_slope(self, xy: np.ndarray, curvature: bool = False) -> np.ndarray:
        """``(3, k)``: spline heights [m] and slopes ``dz/dx``, ``dz/dy`` at points ``(2, k)``.

        The numbers the generated ipopt solver reads through its terrain callback. With
        ``curvature``, ``(6, k)``: the second derivatives ``z_xx, z_xy, z_yy`` [1/m] follow.
        """
        return self._height_slope(np.asarray(xy, float).T, curvature).T

    def _height_slope(self, pts: np.ndarray, curvature: bool = False) -> np.ndarray:
        """:meth:`height_slope` of points ``(k, 2)``, as ``(k, 3)`` (or ``(k, 6)``).

        Without ``curvature``, by the compiled loop of
        :mod:`~athlete_opt.trajectory.spline_kernel` when there is one (the same arithmetic).
        """
        fn = None if curvature else spline_kernel()
        if fn is not None:
            out = np.empty((len(pts), 3))
            evaluate(fn, self, WINDOW, np.ascontiguousarray(pts, dtype=float), out)
            return out
        s = (pts - np.asarray(self.origin)) / self.cell
        c = np.clip(np.floor(s), 0, WINDOW - 2).astype(int)
        u, v = (s - c).T
        cells = self.table.reshape(-1, 4, 4)[c[:, 0] + (WINDOW - 1) * c[:, 1]]  # (k, b, a)
        bu, du = np.array(_basis(u)).T, np.array(_dbasis(u)).T  # (k, 4)
        bv, dv = np.array(_basis(v)).T, np.array(_dbasis(v)).T
        row = np.einsum("kba,ka->kb", cells, bu)  # the u-polynomial of each row b
        drow = np.einsum("kba,ka->kb", cells, du)
        cols = [
            np.einsum("kb,kb->k", row, bv),
            np.einsum("kb,kb->k", drow, bv) / self.cell,
            np.einsum("kb,kb->k", row, dv) / self.cell,
        ]
        if curvature:
            c2 = self.cell * self.cell
            ddrow = np.einsum("kba,ka->kb", cells, np.array(_ddbasis(u)).T)
            cols += [
                np.einsum("kb,kb->k", ddrow, bv) / c2,
                np.einsum("kb,kb->k", drow, dv) / c2,
                np.einsum("kb,kb->k", row, np.array(_ddbasis(v)).T) / c2,
            ]
        return np.stack(cols, axis=1)


class _TerrainCallback(ca.Callback):
    """``(2, k) xy -> (3, k)`` heights and slopes of the current :class:`TerrainWindow`.

    The generated ipopt solver reads the terrain through this (one call per function
    evaluation, every stage at once), so the window is not a parameter vector of ``~1.4 x
    10^5`` numbers copied at every evaluation; :meth:`StepSolver.solve` sets ``window`` first.
    """

    def __init__(self, name: str, k: int) -> None:
        ca.Callback.__init__(self)
        self.k = int(k)
        self.window: TerrainWindow | None = None
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._kernel = spline_kernel()
        self.construct(name, {"enable_fd": False})

    def get_n_in(self) -> int:
        return 1

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(2, self.k)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(3, self.k)

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg: list, res: list) -> int:
        # column-major (2, k) in, (3, k) out: point-major rows (k, 2) -> (k, 3), no copies.
        # ipopt evaluates g, its Jacobian and the Hessian at the same point: keep the last
        xy = np.frombuffer(arg[0], dtype=np.float64)
        out = np.frombuffer(res[0], dtype=np.float64)
        if self._kernel is not None:  # compiled: cheaper than comparing with the last call
            evaluate(self._kernel, self._window(), WINDOW, xy, out)
            return 0
        if self._last is None or not np.array_equal(xy, self._last[0]):
            self._last = (xy.copy(), self._window()._height_slope(xy.reshape(-1, 2)).ravel())
        out[:] = self._last[1]
        return 0

    def _window(self) -> TerrainWindow:
        if self.window is None:
            raise RuntimeError("StepSolver: no terrain window set (call StepSolver.solve)")
        return self.window

    def has_jacobian(self) -> bool:
        return True

    def get_jacobian(self, name: str, inames: list, onames: list, opts: dict) -> ca.Function:
        # CasADi asks for it when it forms the Lagrangian's gradient (nlp_grad), which the
        # solver does not use (calc_lam_x / calc_lam_p are off); it is exact all the same
        self._jac = _TerrainJacobian(name, self)
        return self._jac


class _TerrainJacobian(ca.Callback):
    """Jacobian ``(3 k, 2 k)`` of :class:`_TerrainCallback` (a point's rows on its columns)."""

    def __init__(self, name: str, parent: _TerrainCallback) -> None:
        ca.Callback.__init__(self)
        self.parent = parent
        k = parent.k
        p = np.repeat(np.arange(k), 6)
        self._rows = (3 * p + np.tile([0, 0, 1, 1, 2, 2], k)).tolist()
        self._cols = (2 * p + np.tile([0, 1, 0, 1, 0, 1], k)).tolist()
        self._sp = ca.Sparsity.triplet(3 * k, 2 * k, self._rows, self._cols)
        self.construct(name, {"enable_fd": False})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 1

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return (
            ca.Sparsity.dense(2, self.parent.k) if i == 0 else ca.Sparsity.dense(3, self.parent.k)
        )

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._sp

    def eval(self, arg: list) -> list:
        z = self.parent._window().height_slope(np.asarray(arg[0]), curvature=True)
        # d(z, z_x, z_y) / d(x, y) per point: (z_x, z_y), (z_xx, z_xy), (z_xy, z_yy)
        vals = np.stack([z[1], z[2], z[3], z[4], z[4], z[5]], axis=1).ravel()
        n, m = 3 * self.parent.k, 2 * self.parent.k
        return [ca.DM.triplet(self._rows, self._cols, ca.DM(vals), n, m)]


def terrain_window(terrain: Terrain, bounds: tuple[float, float, float, float]) -> TerrainWindow:
    """The :class:`TerrainWindow` covering ``bounds`` = ``(xmin, xmax, ymin, ymax)`` [m].

    At the terrain's resolution when ``WINDOW`` nodes span the bounds; else every ``f``-th node
    with control points ``3 x 3``-maxima of the ``(2 f + 1) x (2 f + 1)``-maxima of the heights
    (still on or above the terrain). Nodes off the map repeat its border.
    """
    heights, ctrl = terrain_heights(terrain)
    r = float(terrain.resolution)
    xmin, xmax, ymin, ymax = bounds
    span = max(xmax - xmin, ymax - ymin)
    f = max(1, math.ceil(span / ((WINDOW - 3) * r) - 1e-9))
    if f > 1:
        coarse = maximum_filter(heights, size=2 * f + 1, mode="nearest")[::f, ::f]
        ctrl = np.pad(maximum_filter(coarse, size=3, mode="nearest"), 1, mode="edge")
    x_first, y_first = float(terrain.x[0]), float(terrain.y[0])
    cell = f * r
    cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    half = 0.5 * (WINDOW - 1) * cell
    i0 = int(round((cx - half - x_first) / cell))  # node index of the window's first node
    j0 = int(round((cy - half - y_first) / cell))
    # control nodes -1 .. WINDOW of the window, padded index = node index + 1, clamped
    ii = np.clip(np.arange(i0 - 1, i0 + WINDOW + 1) + 1, 0, ctrl.shape[1] - 1)
    jj = np.clip(np.arange(j0 - 1, j0 + WINDOW + 1) + 1, 0, ctrl.shape[0] - 1)
    block = ctrl[np.ix_(jj, ii)]
    win = np.lib.stride_tricks.sliding_window_view(block, (4, 4))  # (W-1, W-1, 4, 4) [b, a]
    table = np.ascontiguousarray(win[: WINDOW - 1, : WINDOW - 1]).reshape(-1)
    return TerrainWindow(
        origin=(x_first + i0 * cell, y_first + j0 * cell),
        cell=cell,
        table=table,
        top=float(block.max()),
    )


def _basis(u: Any) -> list[Any]:
    """The uniform cubic B-spline basis on ``[0, 1]`` (numpy or CasADi)."""
    u2 = u * u
    u3 = u2 * u
    return [
        (1 - u) * (1 - u) * (1 - u) / 6,
        (3 * u3 - 6 * u2 + 4) / 6,
        (-3 * u3 + 3 * u2 + 3 * u + 1) / 6,
        u3 / 6,
    ]


def _dbasis(u: Any) -> list[Any]:
    """Derivatives of :func:`_basis`."""
    u2 = u * u
    return [-(1 - u) * (1 - u) / 2, (9 * u2 - 12 * u) / 6, (-9 * u2 + 6 * u + 3) / 6, u2 / 2]


def _ddbasis(u: Any) -> list[Any]:
    """Second derivatives of :func:`_basis`."""
    return [1 - u, 3 * u - 2, -3 * u + 1, u]


def _terrain_functions() -> tuple[ca.Function, ca.Function]:
    """``look(ij (2, k), table) -> (16, k)`` and ``poly(uv (2, 1), c (16, 1)) -> (z, z_u, z_v)``."""
    grid = np.arange(WINDOW - 1, dtype=float)
    look = ca.interpolant(
        "terrain_cells", "linear", [grid, grid], 16, {"lookup_mode": ["exact", "exact"]}
    )
    uv, c = ca.SX.sym("uv", 2), ca.SX.sym("c", 16)
    bu, bv, du, dv = _basis(uv[0]), _basis(uv[1]), _dbasis(uv[0]), _dbasis(uv[1])
    z = zu = zv = 0
    for b in range(4):
        row = sum(bu[a] * c[4 * b + a] for a in range(4))
        drow = sum(du[a] * c[4 * b + a] for a in range(4))
        z, zu, zv = z + bv[b] * row, zu + bv[b] * drow, zv + dv[b] * row
    poly = ca.Function("terrain_poly", [uv, c], [ca.vertcat(z, zu, zv)])
    return look, poly


def leg_base(
    robot: AthleteModel, kin: LegKinematics, template: LegKinematics, chassis: Any
) -> np.ndarray:
    """``(4, 4)`` base placement that makes ``template``'s chain sit where ``kin``'s leg is.

    ``B_eff = B_chassis P_leg P_template^{-1}``, ``P`` the root joint's placement on the chassis.
    """
    b = base_matrix(chassis)
    if kin is template:
        return b
    return b @ _placement(kin) @ np.linalg.inv(_placement(template))


def _placement(kin: LegKinematics) -> np.ndarray:
    r, p = kin._placement[kin._chain[0]]
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, p
    return m


def _signature(kin: LegKinematics, points: list[ClearancePoint]) -> tuple:
    """What makes two legs' NLPs the same, up to the root placement (rounded to 1e-9)."""

    def rnd(a: Any) -> tuple:
        return tuple(np.round(np.asarray(a, float).ravel(), 9).tolist())

    chain = kin._chain
    pos = {j: k for k, j in enumerate(chain)}
    parts: list[Any] = []
    for k, j in enumerate(chain):
        parts.append((k, pos.get(kin._parent[j], -1), kin._axis[j], j in kin._slot))
        if k > 0:
            parts.append(rnd(kin._placement[j][0]) + rnd(kin._placement[j][1]))
        m, c, ic = kin._inertia[j]
        parts.append((round(m, 9),) + rnd(c) + rnd(ic))
    foot = kin._frames[f"leg{kin.leg}_foot"]
    parts.append((pos[foot[0]],) + rnd(foot[1]) + rnd(foot[2]))
    for p in points:
        parts.append((p.link, pos[p.joint]) + rnd(p.offset) + (round(p.radius, 9),))
    parts.append(rnd(kin.gravity_vector))
    return tuple(parts)


@dataclass(frozen=True)
class _Layout:
    """Where each stage's variables and constraint blocks are in ``w`` and ``g``."""

    knots: int
    points: int
    torques: bool = True

    @property
    def stage_rows(self) -> int:
        return NX + _FOOT + 2 * self.points + (_TORQUE if self.torques else 0)

    def x(self, k: int) -> slice:
        s = k * (NX + NU)
        return slice(s, s + NX)

    def u(self, k: int) -> slice:
        s = k * (NX + NU) + NX
        return slice(s, s + NU)

    @property
    def n_w(self) -> int:
        return self.knots * (NX + NU) + NX

    @property
    def n_g(self) -> int:
        return self.knots * self.stage_rows

    def rows(self, k: int) -> dict[str, slice]:
        s = k * self.stage_rows
        p = self.points
        return {
            "dyn": slice(s, s + NX),
            "foot": slice(s + NX, s + NX + _FOOT),
            "knot": slice(s + NX + _FOOT, s + NX + _FOOT + p),
            "mid": slice(s + NX + _FOOT + p, s + NX + _FOOT + 2 * p),
            "torque": slice(s + NX + _FOOT + 2 * p, s + self.stage_rows),
        }


class StepSolver:
    """The generated step NLP of one leg shape (see the module docstring).

    Args:
        kin: the :class:`LegKinematics` whose chain the expressions use (the template).
        points: the template leg's clearance points.
        knots: ``N``.
        solver: ``"ipopt"`` or ``"fatrop"`` (fatrop generates its own exact derivatives).
        options: the CasADi plugin options (with the solver's own under its name).
        torques: with torque rows (else the solver has none, and is cheaper).

    Attributes:
        layout: the variable and constraint layout.
        solver: the ``casadi.nlpsol`` of every row (fatrop's; for ipopt, :meth:`solve` runs
            one of the bounded rows only, the same NLP).
        last_solver: the ``nlpsol`` of the last :meth:`solve`.
        build_time: generation time [s] (with the one-time compilation, when it happens).
        compiled: True if the Jacobian and Hessian blocks run as machine code
            (:mod:`~athlete_opt.trajectory.compiled`; ipopt only), False if in CasADi's
            virtual machine (the same arithmetic).
        compile_note: why not, or ``"compiled"``.
        stage_geometry: ``Function(X (13, N), U (6, N), base) -> (foot (3, N), points (3, 2 P
            N), torques (12, N))``: the geometry of every stage (see :meth:`values`).
    """

    def __init__(
        self,
        kin: LegKinematics,
        points: list[ClearancePoint],
        knots: int,
        solver: str,
        options: dict[str, Any],
        torques: bool = True,
    ) -> None:
        t0 = time.perf_counter()
        n, npt = int(knots), len(points)
        self.kin, self.name = kin, solver
        self.layout = lay = _Layout(n, npt, bool(torques))
        look, poly = _terrain_functions()
        # ---- one stage, SX: x_k, u_k, x_{k+1}, base
        xs, us, x1 = ca.SX.sym("x", NX), ca.SX.sym("u", NU), ca.SX.sym("x1", NX)
        b = ca.SX.sym("base", 4, 4)
        q, v, t = xs[:6], xs[6:12], xs[12]
        h = t / n
        q1 = q + h * v + 0.5 * h * h * us
        v1 = v + h * us
        qm = q + 0.5 * h * v + 0.125 * h * h * us
        offsets = [(p.joint, p.offset) for p in points]
        radius = ca.DM(np.tile([p.radius for p in points], 2))
        foot = kin.frame_position(q, b, f"leg{kin.leg}_foot")
        pw = ca.horzcat(kin.joint_points(q, b, offsets), kin.joint_points(qm, b, offsets))
        tau = ca.vertcat(kin.rnea(q, v, us, b), kin.rnea(q1, v1, us, b))
        dyn = x1 - ca.vertcat(q1, v1, t)
        z = pw[2, :].T
        hz, gx, gy = ca.SX.sym("h", 2 * npt), ca.SX.sym("gx", 2 * npt), ca.SX.sym("gy", 2 * npt)
        rows = [dyn, foot, z - hz - radius] + ([tau] if torques else [])
        lin = [dyn, foot, z - gx * pw[0, :].T - gy * pw[1, :].T - radius]
        lin += [tau] if torques else []
        zvar = ca.vertcat(xs, us, x1)
        pts_f = ca.Function("stage_points", [xs, us, b], [pw[:2, :]])
        g_f = ca.Function("stage_g", [xs, us, x1, b, hz], [ca.vertcat(*rows)])
        j_f = ca.Function(
            "stage_jac", [xs, us, x1, b, gx, gy], [ca.jacobian(ca.vertcat(*lin), zvar)]
        )
        geo_f = ca.Function("stage_geometry", [xs, us, b], [foot, pw, tau])
        # cost and Hessian of the stage Lagrangian (no torque curvature, no terrain curvature)
        qref, ainv, wts = ca.SX.sym("qref", 6), ca.SX.sym("ainv", 6), ca.SX.sym("wts", 2)
        cost = h * ca.sumsqr(us * ainv) + wts[0] * ca.sumsqr(q - qref)
        cost_f = ca.Function("stage_cost", [xs, us, qref, ainv, wts], [cost])
        lam_f = ca.SX.sym("lam_f")
        lam = ca.SX.sym("lam", NX + _FOOT + 2 * npt)
        lag = lam_f * cost + ca.dot(lam, ca.vertcat(*lin[:3]))
        xu = ca.vertcat(xs, us)
        h_f = ca.Function(
            "stage_hess",
            [xs, us, x1, b, gx, gy, qref, ainv, wts, lam_f, lam],
            [ca.triu(ca.hessian(lag, xu)[0])],
        )
        # ---- the N stages, MX
        self._table = solver != "ipopt"  # fatrop differentiates the terrain look-up itself
        self.compiled, self.compile_note = False, "fatrop: not compiled"
        if not self._table:  # machine code for the derivative blocks, if a compiler is there
            # (g itself stays differentiable: CasADi forms the Lagrangian's gradient from it)
            done = compiled_functions([j_f, h_f])
            self.compile_note = compiled.LAST_ERROR or "compiled"
            if done is not None:
                j_f, h_f = done
                self.compiled = True
        w = ca.MX.sym("w", lay.n_w)
        pb = ca.MX.sym("p_base", 16)
        pq = ca.MX.sym("p_qref", 6 * n)
        pa = ca.MX.sym("p_ainv", 6)
        pws = ca.MX.sym("p_weights", 2)  # (w_s, w_T)
        base = ca.reshape(pb, 4, 4)
        if self._table:
            pt = ca.MX.sym("p_window", 3)  # origin x, y [m], cell [m]
            ptab = ca.MX.sym("p_table", _CELLS)
            p = ca.vertcat(pb, pq, pa, pws, pt, ptab)
        else:
            p = ca.vertcat(pb, pq, pa, pws)
        lam_f_mx, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", lay.n_g)
        f = pws[1] * w[lay.x(0)][12]
        if self._table:

            def terrain(xy: Any) -> tuple[Any, Any, Any]:
                s = (xy - ca.repmat(pt[:2], 1, xy.shape[1])) / pt[2]
                c = ca.fmin(ca.fmax(ca.floor(s), 0), WINDOW - 2)
                cells = look(c, ptab)  # (16, k)
                zz = poly.map(xy.shape[1])(s - c, cells)  # (3, k)
                return zz[0, :].T, zz[1, :].T / pt[2], zz[2, :].T / pt[2]

            g_all, j_all, h_all = [], [], []
            for k in range(n):
                xk, uk, xk1 = w[lay.x(k)], w[lay.u(k)], w[lay.x(k + 1)]
                hk, gxk, gyk = terrain(pts_f(xk, uk, base))
                g_all.append(g_f(xk, uk, xk1, base, hk))
                jk = j_f(xk, uk, xk1, base, gxk, gyk)
                c0 = lay.x(k).start
                j_all.append(
                    ca.horzcat(ca.MX(jk.shape[0], c0), jk, ca.MX(jk.shape[0], lay.n_w - c0 - 32))
                )
                qk = pq[6 * k : 6 * k + 6]
                f = f + cost_f(xk, uk, qk, pa, pws)
                r = lay.rows(k)
                lk = lam_g[r["dyn"].start : r["mid"].stop]
                h_all.append(h_f(xk, uk, xk1, base, gxk, gyk, qk, pa, pws, lam_f_mx, lk))
            g = ca.vertcat(*g_all)
            jac = ca.vertcat(*j_all)
        else:
            # every stage at once: mapped stage functions, one terrain call per evaluation
            m = 2 * npt
            self._terrain = _TerrainCallback("terrain_window", m * n)
            stages = ca.reshape(w[: n * (NX + NU)], NX + NU, n)
            xk, uk = stages[:NX, :], stages[NX:, :]
            xk1 = ca.horzcat(xk[:, 1:], w[n * (NX + NU) :])
            qk = ca.reshape(pq, 6, n)
            hz = self._terrain(pts_f.map(n)(xk, uk, base))  # (3, 2 P N), stage k at m k ..
            hk, gxk, gyk = (ca.reshape(hz[i, :], m, n) for i in range(3))
            rows_k = lay.stage_rows
            g = ca.reshape(g_f.map(n)(xk, uk, xk1, base, hk), rows_k * n, 1)
            jm = j_f.map(n)(xk, uk, xk1, base, gxk, gyk)  # (rows, 32 N)
            j_all = []
            for k in range(n):
                c0 = lay.x(k).start
                jk = jm[:, 32 * k : 32 * k + 32]
                j_all.append(ca.horzcat(ca.MX(rows_k, c0), jk, ca.MX(rows_k, lay.n_w - c0 - 32)))
            jac = ca.vertcat(*j_all)
            f = f + ca.sum2(cost_f.map(n)(xk, uk, qk, pa, pws))
            lam_st = ca.reshape(lam_g, lay.stage_rows, n)[: NX + _FOOT + m, :]
            hm = h_f.map(n)(xk, uk, xk1, base, gxk, gyk, qk, pa, pws, lam_f_mx, lam_st)
            h_all = [hm[:, (NX + NU) * k : (NX + NU) * (k + 1)] for k in range(n)]
        h_all.append(ca.MX(NX, NX))
        nlp = {"x": w, "p": p, "f": f, "g": g}
        opts = dict(options)
        # the multipliers are not used; their gradient function (through the terrain table)
        # would cost more to generate than the rest of the solver
        opts.setdefault("calc_lam_p", False)
        opts.setdefault("calc_lam_x", False)
        self._rows: OrderedDict[bytes, Any] = OrderedDict()  # ipopt: solvers by finite rows
        if solver == "ipopt":
            opts["ipopt"] = dict(opts.get("ipopt", {}))
            opts["ipopt"].setdefault("hessian_approximation", "exact")
            self._row_opts = dict(opts)
            self._f_fun = ca.Function("f", [w, p], [f])
            self._g_fun = ca.Function("g", [w, p], [g])
            opts["jac_g"] = ca.Function("jac_g", [w, p], [g, jac], ["x", "p"], ["g", "jac_g_x"])
            opts["hess_lag"] = ca.Function(
                "hess_lag",
                [w, p, lam_f_mx, lam_g],
                [ca.diagcat(*h_all)],
                ["x", "p", "lam_f", "lam_g"],
                ["triu_hess_gamma_x_x"],
            )
            self._jac_fun, self._hess_fun = opts["jac_g"], opts["hess_lag"]
        else:
            eq = np.zeros(lay.n_g, bool)
            for k in range(n):
                eq[lay.rows(k)["dyn"]] = True
            opts["equality"] = eq.tolist()
        self.solver = ca.nlpsol("step_nlp", solver, nlp, opts)
        self.last_solver = self.solver
        self._lock = threading.Lock()
        self.n_p = int(p.numel())
        # numeric geometry of every stage (the terrain is added in numpy)
        self.stage_geometry = geo_f.map(n)
        self._radius = np.tile([p.radius for p in points], 2)
        self.build_time = time.perf_counter() - t0

    def parameters(
        self,
        base: np.ndarray,
        qref: np.ndarray,
        amax: np.ndarray,
        ws: float,
        wt: float,
        window: TerrainWindow,
    ) -> np.ndarray:
        """The parameter vector: base, seed ``(N, 6)``, limits ``(6,)``, weights.

        For fatrop the terrain window too; ipopt reads it through a callback (:meth:`solve`).
        """
        parts = [
            np.asarray(base, float).ravel(order="F"),
            np.asarray(qref, float)[: self.layout.knots].ravel(),
            1.0 / np.asarray(amax, float),
            [float(ws), float(wt)],
        ]
        if self._table:
            parts += [[window.origin[0], window.origin[1], window.cell], window.table]
        return np.concatenate(parts)

    def values(
        self, x: np.ndarray, u: np.ndarray, base: np.ndarray, window: TerrainWindow
    ) -> np.ndarray:
        """The path rows ``(3 + 2 P + 12, N)`` at states ``x`` ``(N+1, 13)``, controls ``u``."""
        n, npt = self.layout.knots, self.layout.points
        foot, pw, tau = self.stage_geometry(x[:n].T, u.T, np.asarray(base, float))
        pw = np.asarray(pw.full()).reshape(3, 2 * npt, n, order="F").transpose(0, 2, 1)
        ground = window.height(pw[:2].reshape(2, -1).T).reshape(n, 2 * npt)
        clear = pw[2] - ground - self._radius[None, :]  # (N, 2P)
        return np.concatenate([np.asarray(foot.full()), clear.T, np.asarray(tau.full())])

    def solve(
        self, x0, lbx, ubx, lbg, ubg, p, window: TerrainWindow | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Run the solver; returns the primal solution ``w`` and the solver's stats.

        ``window``: the terrain, required by the ipopt variant (fatrop's is in ``p``). ipopt
        solves the NLP of the rows of ``g`` with a finite bound only (:meth:`_row_solver`; the
        rows with two infinite bounds constrain nothing); :attr:`last_solver` is the ``nlpsol``
        that ran.
        """
        if not self._table and window is None:
            raise InvalidInput("the ipopt step solver needs the terrain window")
        with self._lock:  # one solve at a time: the callback holds this solve's window
            nlpsol = self.solver
            if not self._table:
                self._terrain.window, self._terrain._last = window, None
                rows = np.flatnonzero(np.isfinite(lbg) | np.isfinite(ubg))
                nlpsol = self._row_solver(rows)
                lbg, ubg = np.asarray(lbg, float)[rows], np.asarray(ubg, float)[rows]
            self.last_solver = nlpsol
            try:
                sol = nlpsol(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, p=p)
            finally:
                if not self._table:
                    self._terrain.window, self._terrain._last = None, None
            return np.asarray(sol["x"], float).ravel(), dict(nlpsol.stats())

    def _row_solver(self, rows: np.ndarray) -> Any:
        """The ipopt ``nlpsol`` of the rows ``rows`` of ``g`` (cached, the last 64 sets).

        A row with two infinite bounds constrains nothing, but ipopt keeps it as an inequality
        with a free slack, in its linear systems at every iteration (about 450 of the 800 rows
        of a step). This solver has only the others: the same NLP, the same functions (its
        Jacobian, Hessian and constraints are rows of the full ones), about 25% faster; one
        costs about 15 ms to make, and a sequence of steps repeats a few row sets.
        """
        key = rows.astype(np.int64).tobytes()
        hit = self._rows.get(key)
        if hit is not None:
            self._rows.move_to_end(key)
            return hit
        lay, sel = self.layout, rows.astype(int).tolist()
        w, p = ca.MX.sym("w", lay.n_w), ca.MX.sym("p", self.n_p)
        lam_f, lam = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", len(sel))
        g, jac = self._jac_fun(w, p)
        scatter = ca.DM.triplet(sel, list(range(len(sel))), ca.DM.ones(len(sel)), lay.n_g, len(sel))
        opts = dict(self._row_opts)
        opts["jac_g"] = ca.Function(
            "jac_g", [w, p], [g[sel], jac[sel, :]], ["x", "p"], ["g", "jac_g_x"]
        )
        opts["hess_lag"] = ca.Function(
            "hess_lag",
            [w, p, lam_f, lam],
            [self._hess_fun(w, p, lam_f, ca.mtimes(scatter, lam))],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )
        nlp = {"x": w, "p": p, "f": self._f_fun(w, p), "g": self._g_fun(w, p)[sel]}
        built = ca.nlpsol("step_nlp_rows", "ipopt", nlp, opts)
        if len(self._rows) >= 64:
            self._rows.popitem(last=False)
        self._rows[key] = built
        return built


_TEMPLATES: dict[tuple, tuple[Any, LegKinematics, tuple, LegKinematics]] = {}


def _template(
    robot: AthleteModel, kin: LegKinematics, points: list[ClearancePoint]
) -> tuple[tuple, LegKinematics]:
    """``(signature, template leg)`` of ``kin`` with ``points`` (cached per robot and leg)."""
    key = (id(robot), id(kin), tuple(points))
    hit = _TEMPLATES.get(key)
    if hit is not None and hit[0] is robot and hit[1] is kin:
        return hit[2], hit[3]
    sig = _signature(kin, points)
    template = kin
    for j in range(N_LEGS):
        other = leg_kinematics(robot, j)
        if other is kin or _signature(other, clearance_points(robot, j)) == sig:
            template = other
            break
    if len(_TEMPLATES) >= 4 * N_LEGS:
        _TEMPLATES.pop(next(iter(_TEMPLATES)))
    _TEMPLATES[key] = (robot, kin, sig, template)
    return sig, template


def get_step_solver(
    robot: AthleteModel,
    kin: LegKinematics,
    points: list[ClearancePoint],
    knots: int,
    solver: str,
    options: dict[str, Any],
    torques: bool = True,
) -> tuple[StepSolver, LegKinematics]:
    """The cached :class:`StepSolver` of ``kin``'s leg shape (the last 4 kept).

    Returns ``(solver, template)``: ``template`` is the leg whose chain the solver's expressions
    use; pass :func:`leg_base` of it as the ``base`` parameter.
    """
    sig, template = _template(robot, kin, points)
    key = (id(robot), sig, int(knots), solver, bool(torques), repr(sorted(options.items())))
    hit = _SOLVERS.get(key)
    if hit is not None and hit[0] is robot:
        return hit[1], template
    built = StepSolver(
        template, clearance_points(robot, template.leg), knots, solver, options, torques
    )
    if len(_SOLVERS) >= _CACHE:
        _SOLVERS.pop(next(iter(_SOLVERS)))
    _SOLVERS[key] = (robot, built)
    return built, template
