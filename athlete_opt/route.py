"""Route planner: A* over a coarse cost grid, the robot modelled as one point.

The route planner is the top layer of the planning stack (paper, "Route Planner"): it reads
low-resolution ("satellite") elevation, divides it into cells about the robot's size and gives
each cell a cost per metre: the expected time to cross it by default. Cells the robot can roll
across are cheap, cells that will need stepping are about an order of magnitude dearer, and
cells that are too steep, too rough or hold rises too high to climb are excluded (``inf``).

Cell features (per cell, from the terrain cells inside it):

* ``slope`` [rad]: inclination of the least-squares plane ``z = a + b x + c y`` fitted to the
  heights of the cell's terrain samples, ``atan(hypot(b, c))``.
* ``relief`` [m]: peak-to-trough range of the residuals about that plane. A slope is not relief;
  a rock, a ledge or a ditch is. A step of height ``h`` crossing the cell gives a relief of
  about ``h``.

When the terrain is finer than the cell (a block of ``factor x factor`` terrain cells per route
cell, ``factor >= 3``) the plane is fitted to the block's own samples. When the terrain is
already coarse (``factor`` 1 or 2: satellite data, no sample inside the cell) a quadratic
surface is fitted to the 5 x 5 neighbourhood of block means around the cell instead: its
gradient at the centre gives the slope and the range of the residuals of the inner 3 x 3 the
relief, so the curvature of smooth hills is not mistaken for relief while cliffs and rubble
through the cell still are.

Thresholds (documented in :class:`RouteThresholds`, derived from the robot where possible):

* rollable: ``relief <= roll_height = wheel_radius / 2`` (a wheel rolls over a bump up to
  about half its radius) and ``slope <= roll_slope`` (25 deg: traction reserve of the wheels).
* steppable: ``relief <= step_height - step_margin``, where ``step_height`` is the highest
  ledge the legs can climb, :attr:`athlete_opt.reach_limits.ReachLimits.climb` (0.90 m for the
  shipped robot: see :func:`athlete_opt.reach_limits.reach_limits` for the derivation from
  the leg geometry) and ``step_margin`` (0.05 m) keeps rises the lower planners could take only with
  no margin left out of the route, and
  ``slope <= max_slope`` (35 deg, the design goal) and ``tan(slope) <=`` the lowest friction
  coefficient in the cell (the robot could not stand on steeper ground).
* impassable otherwise.
* unknown: fewer than ``min_known`` (half) of the cell's terrain samples are known, or the
  plane is undetermined. Policy ``RouteCostModel.unknown``: ``"step"`` (default: priced like a
  stepping cell, so the route avoids unknown ground when a known detour is cheap but is not
  blocked by gaps in the data), ``"impassable"`` or ``"roll"``.

Cost per metre of each objective (``c_roll``, ``c_step``; ``inf`` on impassable cells):

* ``"time"`` [s/m]: ``c = (1 + k_slope tan(slope)) / v_roll``, times
  ``step_factor (1 + clip((relief - roll_height) / (step_height - roll_height), 0, 1))`` on
  stepping cells (10x to 20x by default), times ``slippery_factor`` on slippery cells.
* ``"distance"`` [m/m]: 1 on every passable cell.
* ``"energy"`` [kJ/m]: ``m g (c_rr + tan(slope)) / 1000`` (rolling resistance plus climbing
  along the fall line), with the same stepping and slippery multipliers as ``"time"``. Hills
  are therefore dearer than flat ground even when they are rollable.
* an optional ``reward`` layer (same units as the objective, per cell, >= 0) is subtracted:
  ``c' = max(c - reward, 0)``; it never drives a cost below zero and never opens an impassable
  cell.

Map updates: :meth:`RoutePlanner.refine` takes a finer map of part of the area (a camera
terrain) and returns a planner on the same grid whose covered cells (at least ``min_known`` of
them known) are recomputed from the fine samples by the plane fit above; refinements
accumulate. The executive refines its route map with every camera terrain, so the route stops
trusting the satellite where the robot has looked.

The search is A* on the 8-connected grid. The edge cost between neighbours ``a`` and ``b`` is::

    w(a, b) = |centre(a) - centre(b)| * (cost[a] + cost[b]) / 2

so a plan's cost can be recomputed from its cells and checked with any shortest-path code. The
heuristic is ``d(v, goal) * min(cost)`` where ``d`` is the Euclidean or (default) the octile
centre distance. Both are admissible and consistent: every edge costs at least its length
times the cheapest cell cost, any 8-connected path between two cells is at least as long as
their octile distance (the exact grid distance without obstacles), which is at least their
Euclidean distance, and ``d`` obeys the triangle inequality. Octile is tighter, so it expands
fewer nodes; it is the default.

Two engines run the same search:

* ``"python"``: heapq A* with flat integer indices on a grid padded with an ``inf`` border,
  costs as Python lists, a ``bytearray`` closed set.
* ``"csgraph"``: A* as Dijkstra on reduced costs ``w'(a, b) = w(a, b) - h(a) + h(b) >= 0``
  (the classical equivalence for a consistent ``h``), solved by
  :func:`scipy.sparse.csgraph.dijkstra` with a distance ``limit`` that doubles until the goal
  is settled, so only the nodes A* would look at are explored. Compiled, it wins on large grids.

``"auto"`` (default) uses ``"python"`` up to :data:`AUTO_PYTHON_MAX_CELLS` cells and
``"csgraph"`` beyond. Measured on the benchmark's satellite maps (2 shared cores, +-30 %):
100 x 100 both ~0.02 s; 300 x 300 python 0.12-0.19 s, csgraph 0.04-0.11 s; 1000 x 1000 python
~0.6-0.9 s (136k expansions), csgraph 0.19-0.35 s warm and ~0.56 s for the first plan, against
0.73-0.96 s for scipy's Dijkstra (graph build + solve) on the same graph
(``benchmarks/bench_route.py``). Pure-Python A* alone does not beat the compiled baseline on a
million cells; the compiled A* does.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, OffMap, UnknownName
from athlete_opt.reach_limits import reach_limits
from athlete_opt.route_clearance import ClearanceLayer, keep_clear
from athlete_opt.route_sweep import (  # swept corridors (directional edge costs on fine terrain)
    _DIR_OF,
    _FINE_RESOLUTION,
    _HALF_DIRS,
    _Corridors,
    _corridors,
    _fine_layers,
    corridor_points,
)
from athlete_opt.search import (
    K_OF,
    NEIGHBOURS,
    Budget,
    GridGraph,
    astar_csgraph,
    astar_grid,
    at_neighbours,
    cell_edges,
    edge_path_cost,
)
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = [
    "AUTO_PYTHON_MAX_CELLS",
    "CellClass",
    "DEFAULT_CELL_SIZE",
    "RouteCostModel",
    "RoutePlan",
    "RoutePlanner",
    "RouteThresholds",
]

FloatArray = NDArray[np.float64]

DEFAULT_CELL_SIZE = 5.0
"""Default route cell side [m]: the diameter of the nominal foot circle (2 x 2.5 m), i.e. the
robot's footprint. Terrain coarser than this is used cell for cell."""

AUTO_PYTHON_MAX_CELLS = 20_000
"""Grids with at most this many cells use the pure-Python engine under ``engine="auto"``
(below ~100 x 100 cells the compiled engine's fixed costs cancel its speed)."""

_SQRT2 = math.sqrt(2.0)
_OBJECTIVES = ("time", "distance", "energy")
_HEURISTICS = ("octile", "euclidean")
_ENGINES = ("auto", "python", "csgraph")
_UNKNOWN_POLICIES = ("step", "impassable", "roll")


class CellClass(IntEnum):
    """Traversability class of a route cell."""

    ROLL = 0  # the wheels roll across it
    STEP = 1  # some legs will have to step
    IMPASSABLE = 2  # too steep, too rough, or rises too high to climb
    UNKNOWN = 3  # not enough elevation data (priced by RouteCostModel.unknown)


@dataclass(frozen=True)
class RouteCostModel:
    """Parameters of the route cell costs (see the module docstring for the formulas).

    ``None`` fields are derived from the robot (or from the shipped robot's numbers when the
    planner gets no robot).

    Attributes:
        roll_speed: rolling speed on flat ground [m/s]; default the wheel velocity limit times
            the wheel radius (4 rad/s x 0.25 m = 1.0 m/s).
        step_factor: cost multiplier of a stepping cell at the rolling limit [-] (the paper's
            "order of magnitude"); it grows linearly to twice that at ``step_height``.
        slope_time_factor: ``k_slope`` [-], the slow-down on slopes: ``1 + k tan(slope)``.
        max_slope: steepest passable slope [rad] (design goal 35 deg).
        roll_slope: steepest slope rolled without stepping [rad].
        roll_height: largest relief rolled over [m]; default ``wheel_radius / 2``.
        step_height: largest relief (rise) the legs can climb [m]; default
            :attr:`athlete_opt.reach_limits.ReachLimits.climb`.
        step_margin: a relief within this of ``step_height`` [m] is impassable too (>= 0):
            the chassis planner takes a rise at the limit with no reach margin left, and a
            measured relief is uncertain by a few centimetres (camera noise, the plane fit).
            The margin also closes cells that hold only a piece of such a rise, so a gap
            narrower than two cells between such rises can vanish from the grid.
        unknown: policy for unknown cells: ``"step"``, ``"impassable"`` or ``"roll"``.
        min_known: fraction of a cell's terrain samples that must be known [-], in (0, 1].
        slippery_factor: cost multiplier of cells that are mostly slippery [-], >= 1.
        bowl_height: footprint-scale depression [m] (fine terrain only, see
            :func:`_fine_layers`) above which the robot sits in a bowl it must climb out of;
            default ``roll_height``.
        bowl_factor: a bowl costs this many times a stepping rise of the same depth [-], >= 1
            (a rock is one foot's step, a bowl is work for all six).
        corridor_margin: lateral clearance [m] (in total) a swept corridor keeps beyond the
            footprint's diameter: on fine terrain a gap is passable when it is at least
            ``2 footprint_radius + corridor_margin`` wide, wherever it lies on the grid.
        rolling_resistance: ``c_rr`` of the energy objective [-].
        gravity: gravitational acceleration of the energy objective [m/s^2].
        mass: robot mass of the energy objective [kg]; default the model's (850 kg).
    """

    roll_speed: float | None = None
    step_factor: float = 10.0
    slope_time_factor: float = 0.5
    max_slope: float = math.radians(35.0)
    roll_slope: float = math.radians(25.0)
    roll_height: float | None = None
    step_height: float | None = None
    step_margin: float = 0.05
    unknown: str = "step"
    min_known: float = 0.5
    slippery_factor: float = 2.0
    bowl_height: float | None = None
    bowl_factor: float = 3.0
    corridor_margin: float = 0.5
    rolling_resistance: float = 0.15
    gravity: float = 9.81
    mass: float | None = None

    def __post_init__(self) -> None:
        def num(name: str, *, positive: bool = False, nonneg: bool = False) -> None:
            v = getattr(self, name)
            if v is None:
                return
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise InvalidInput(f"RouteCostModel.{name} must be a number, got {v!r}")
            if not math.isfinite(v):
                raise InvalidInput(f"RouteCostModel.{name} must be finite, got {v}")
            if positive and v <= 0:
                raise InvalidInput(f"RouteCostModel.{name} must be > 0, got {v}")
            if nonneg and v < 0:
                raise InvalidInput(f"RouteCostModel.{name} must be >= 0, got {v}")

        for name in ("roll_speed", "step_factor", "roll_height", "step_height", "gravity", "mass"):
            num(name, positive=True)
        num("bowl_height", positive=True)
        num("bowl_factor", positive=True)
        if self.bowl_factor < 1.0:
            raise InvalidInput(f"bowl_factor must be >= 1, got {self.bowl_factor}")
        for name in ("slope_time_factor", "rolling_resistance", "step_margin", "corridor_margin"):
            num(name, nonneg=True)
        num("max_slope", positive=True)
        num("roll_slope", nonneg=True)
        num("min_known", positive=True)
        num("slippery_factor", positive=True)
        if self.max_slope >= 0.5 * math.pi:
            raise InvalidInput(f"max_slope must be < pi/2 rad, got {self.max_slope}")
        if self.roll_slope > self.max_slope:
            raise InvalidInput(
                f"roll_slope ({self.roll_slope:.4g} rad) must not exceed max_slope "
                f"({self.max_slope:.4g} rad)"
            )
        if self.min_known > 1.0:
            raise InvalidInput(f"min_known must be in (0, 1], got {self.min_known}")
        if self.slippery_factor < 1.0:
            raise InvalidInput(f"slippery_factor must be >= 1, got {self.slippery_factor}")
        if self.step_factor < 1.0:
            raise InvalidInput(f"step_factor must be >= 1, got {self.step_factor}")
        if self.unknown not in _UNKNOWN_POLICIES:
            raise UnknownName("unknown-cell policy", self.unknown, _UNKNOWN_POLICIES)
        if (
            self.roll_height is not None
            and self.step_height is not None
            and self.step_height <= self.roll_height
        ):
            raise InvalidInput(
                f"step_height ({self.step_height} m) must exceed roll_height ({self.roll_height} m)"
            )


@dataclass(frozen=True)
class RouteThresholds:
    """The resolved classification thresholds and cost constants of a planner.

    Attributes:
        roll_height: largest relief rolled over [m] (``wheel_radius / 2``).
        step_height: the legs' climbable ledge height [m]; cells whose relief exceeds
            ``step_height - RouteCostModel.step_margin`` are impassable.
        roll_slope: steepest slope rolled [rad].
        max_slope: steepest passable slope [rad].
        roll_speed: rolling speed [m/s].
        mass: robot mass [kg].
        source: ``"robot"`` when derived from an :class:`~athlete_opt.robot.AthleteModel`,
            ``"default"`` when from the shipped robot's constants.
    """

    roll_height: float
    step_height: float
    roll_slope: float
    max_slope: float
    roll_speed: float
    mass: float
    source: str


@dataclass
class RoutePlan:
    """Result of :meth:`RoutePlanner.plan`.

    Attributes:
        status: ``OK``, ``NO_PATH`` (start, goal or a waypoint impassable or disconnected; see
            ``blocked``), ``NODE_LIMIT`` or ``TIMEOUT``.
        cells: ``[(row, col), ...]`` from the start cell to the goal cell, through the
            waypoints' cells in order (empty unless ``OK``).
        xy: ``(n, 2)`` polyline [m] from the exact start to the exact goal point: the cells'
            centres, or on fine terrain each edge's swept corridor (its centre line, joined
            where consecutive ones cross); stretches closer than the footprint's half width to
            an obstacle seen on fine terrain are moved off it (at most half a cell; see
            :mod:`athlete_opt.route_clearance`), so it may hold more points than ``cells``.
        cost: sum of the edge costs ``|c_a - c_b| (cost[a] + cost[b]) / 2`` along ``cells`` in
            the objective's units (s, m or kJ); ``inf`` unless ``OK``.
        segment_costs: cost of each leg (start -> waypoint 0 -> ... -> goal).
        nodes_expanded: nodes taken off the open list (``python``) or settled by the last
            bounded Dijkstra run (``csgraph``), summed over the legs.
        solve_time: wall time of :meth:`RoutePlanner.plan` [s].
        objective: the objective optimised.
        engine: the search engine used.
        start_xy, goal_xy: the query points [m].
        waypoints: ``(k, 2)`` waypoints [m].
        blocked: what stopped the search when ``NO_PATH``: ``"start"``, ``"goal"`` or
            ``"waypoint i"`` (that point's cell is impassable, or it cannot be reached from the
            previous point); None otherwise.
        message: human-readable explanation.
        cost_grid: the cost grid searched (rows = y, cols = x; read-only).
        cell_size: route cell side [m].
        origin: world ``(x, y)`` [m] of the centre of cell ``(0, 0)``.
        edge_costs: ``(rows, cols, 8)`` cost of each directed edge searched, to the
            neighbour ``(dr, dc)`` in the order E, W, N, S, NE, NW, SE, SW (rows = y): on
            fine terrain the footprint's swept corridor, else the cell rule.
        blocking_discs: when ``NO_PATH`` because of the ``keep_out`` discs, the indices into
            ``keep_out`` of the discs to relax: those holding the start, the goal or a
            waypoint, or, when only the discs separate two points (without any disc a route
            exists), the discs the cheapest disc-free route crosses; ``()`` otherwise (also
            when the terrain itself separates them).
    """

    status: Status
    cells: list[tuple[int, int]]
    xy: FloatArray
    cost: float
    segment_costs: list[float]
    nodes_expanded: int
    solve_time: float
    objective: str
    engine: str
    start_xy: FloatArray
    goal_xy: FloatArray
    waypoints: FloatArray
    blocked: str | None = None
    message: str = ""
    cost_grid: FloatArray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    cell_size: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)
    edge_costs: FloatArray = field(default_factory=lambda: np.zeros((0, 0, 8)), repr=False)
    blocking_discs: tuple[int, ...] = ()

    @property
    def success(self) -> bool:
        """True when ``status`` is ``OK``."""
        return self.status.success

    def cost_of(self, cells: Sequence[tuple[int, int]]) -> float:
        """Cost of another cell path on this plan's :attr:`cost_grid` (keep-out discs included).

        The same edge costs as :attr:`cost` (:attr:`edge_costs`); ``inf`` if the path takes
        an impassable edge.

        Raises:
            InvalidInput: a cell outside the grid, or two consecutive cells that are not
                8-neighbours.
        """
        rows, cols = self.cost_grid.shape
        for r, c in cells:
            if not (0 <= r < rows and 0 <= c < cols):
                raise InvalidInput(f"cell {(r, c)} is outside the {rows} x {cols} route grid")
        if self.edge_costs.shape[:2] == (rows, cols):
            return edge_path_cost(self.edge_costs, cells)
        return _path_cost(self.cost_grid, cells, self.cell_size)

    @property
    def length(self) -> float:
        """Length [m] of the polyline ``xy``."""
        if len(self.xy) < 2:
            return 0.0
        return float(np.sum(np.hypot(*np.diff(self.xy, axis=0).T)))


# ---------------------------------------------------------------------------------------------
# cell features
# ---------------------------------------------------------------------------------------------


_CHUNK = 32_768
"""Columns per chunk of the vectorised plane fits (keeps temporaries in cache)."""


def _plane_fit(samples: FloatArray, xs: FloatArray, ys: FloatArray) -> tuple[FloatArray, ...]:
    """Least-squares plane per column of ``samples`` ``(k, n)`` (NaN = missing).

    ``xs, ys`` ``(k,)`` are the samples' local coordinates [m]. Returns ``(slope [rad], relief
    [m], valid)`` per column. Samples sit on axis 0 so that every reduction is an elementwise
    pass, and columns are processed in chunks so that the temporaries stay small.
    """
    n_col = samples.shape[1]
    slope = np.empty(n_col)
    relief = np.empty(n_col)
    valid = np.empty(n_col, dtype=bool)
    for a in range(0, n_col, _CHUNK):
        b = min(n_col, a + _CHUNK)
        slope[a:b], relief[a:b], valid[a:b] = _plane_fit_chunk(samples[:, a:b], xs, ys)
    return slope, relief, valid


def _plane_fit_chunk(samples: FloatArray, xs: FloatArray, ys: FloatArray) -> tuple[FloatArray, ...]:
    w = np.isfinite(samples)
    wf = w.astype(float)
    zf = np.where(w, samples, 0.0)
    n = wf.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mx = np.dot(xs, wf) / n
        my = np.dot(ys, wf) / n
        mz = zf.sum(axis=0) / n
        cxx = np.dot(xs * xs, wf) / n - mx * mx
        cyy = np.dot(ys * ys, wf) / n - my * my
        cxy = np.dot(xs * ys, wf) / n - mx * my
        cxz = np.dot(xs, zf) / n - mx * mz
        cyz = np.dot(ys, zf) / n - my * mz
        det = cxx * cyy - cxy * cxy
        scale = np.maximum(cxx * cyy, 1e-300)
        valid = (n >= 3) & (det > 1e-9 * scale)
        b = np.where(valid, (cyy * cxz - cxy * cyz) / det, 0.0)
        c = np.where(valid, (cxx * cyz - cxy * cxz) / det, 0.0)
        a = mz - b * mx - c * my
        resid = samples - (a[None, :] + xs[:, None] * b[None, :] + ys[:, None] * c[None, :])
    hi = np.where(w, resid, -np.inf).max(axis=0)
    lo = np.where(w, resid, np.inf).min(axis=0)
    relief = np.where(valid, hi - lo, np.nan)
    slope = np.where(valid, np.arctan(np.hypot(b, c)), np.nan)
    return slope, relief, valid


def _quadratic_fit(z: FloatArray, cs: float) -> tuple[FloatArray, ...]:
    """Quadratic least-squares surface over each cell's 5 x 5 neighbourhood of ``z``.

    ``z = a + b x + c y + d x^2 + e x y + f y^2`` (``x, y`` [m] from the cell's centre, spacing
    ``cs``; the border is edge-replicated). Returns per cell ``(slope = atan(hypot(b, c))
    [rad], relief = residual range [m], valid)``; cells whose window has fewer than 9 known
    heights are invalid. The relief is taken over the inner 3 x 3 samples, where the smooth
    (cubic and higher) terms of a hill are small: hills are absorbed, cliffs and rubble through
    the cell are not.
    """
    nr, nc = z.shape
    loc = np.arange(-2, 3) * cs
    xs = np.tile(loc, 5)
    ys = np.repeat(loc, 5)
    v = np.stack([np.ones(25), xs, ys, xs * xs, xs * ys, ys * ys], axis=1)  # (25, 6)
    pinv = np.linalg.pinv(v)  # (6, 25)
    inner = np.array([5 * (2 + dr) + 2 + dc for dr in (-1, 0, 1) for dc in (-1, 0, 1)])
    padded = np.pad(z, 2, mode="edge")
    slope = np.empty(nr * nc)
    relief = np.empty(nr * nc)
    valid = np.empty(nr * nc, dtype=bool)
    rows_per = max(1, _CHUNK // max(nc, 1))
    for r0 in range(0, nr, rows_per):
        r1 = min(nr, r0 + rows_per)
        win = np.stack(
            [
                padded[r0 + 2 + dr : r1 + 2 + dr, 2 + dc : 2 + dc + nc]
                for dr in range(-2, 3)
                for dc in range(-2, 3)
            ]
        ).reshape(25, -1)
        out = slice(r0 * nc, r1 * nc)
        w = np.isfinite(win)
        full = w.all(axis=0)
        coef = pinv @ np.where(w, win, 0.0)
        res = win - v @ coef
        sl = np.arctan(np.hypot(coef[1], coef[2]))
        rl = res[inner].max(axis=0) - res[inner].min(axis=0)
        ok = full.copy()
        part = np.flatnonzero(~full & (w.sum(axis=0) >= 9))
        if part.size:
            wf = w[:, part].astype(float)
            zf = np.where(w[:, part], win[:, part], 0.0)
            m = np.einsum("kn,ki,kj->nij", wf, v, v)
            rhs = np.einsum("kn,ki->ni", zf, v)
            good = np.abs(np.linalg.det(m)) > 1e-9 * cs**12
            cf = np.zeros((part.size, 6))
            if good.any():
                cf[good] = np.linalg.solve(m[good], rhs[good][..., None])[..., 0]
            rp = (win[:, part] - v @ cf.T)[inner]
            wi = w[:, part][inner]
            hi = np.where(wi, rp, -np.inf).max(axis=0)
            lo = np.where(wi, rp, np.inf).min(axis=0)
            sl[part] = np.arctan(np.hypot(cf[:, 1], cf[:, 2]))
            rl[part] = hi - lo
            ok[part] = good
        slope[out] = np.where(ok, sl, np.nan)
        relief[out] = np.where(ok, rl, np.nan)
        valid[out] = ok
    return slope, relief, valid


def _cell_features(terrain: Terrain, factor: int) -> dict[str, FloatArray]:
    """Per-cell features of ``terrain`` cut in ``factor x factor`` blocks.

    A trailing partial block reuses the last ``factor`` terrain rows / columns.
    """
    z = np.asarray(terrain.elevation, dtype=float)
    rows, cols = z.shape
    f = factor
    nr, nc = -(-rows // f), -(-cols // f)
    res = terrain.resolution

    # block i covers terrain rows [start_i, start_i + fr): a trailing partial block reuses the
    # last fr rows (it overlaps its neighbour) so that every block has a full set of samples
    fr, fc = min(f, rows), min(f, cols)
    ri = np.minimum(np.arange(nr) * f, rows - fr)[:, None] + np.arange(fr)[None, :]
    ci = np.minimum(np.arange(nc) * f, cols - fc)[:, None] + np.arange(fc)[None, :]

    def blocks(a: np.ndarray) -> np.ndarray:
        """``(fr * fc, nr, nc)``: each block's samples on axis 0."""
        if f == 1:
            return a[None]
        g = a[ri[:, :, None, None], ci[None, None, :, :]]  # (nr, fr, nc, fc)
        return g.transpose(1, 3, 0, 2).reshape(fr * fc, nr, nc)

    zb = blocks(z)
    known = np.isfinite(zb)
    n_known = known.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_z = np.where(n_known > 0, np.where(known, zb, 0.0).sum(axis=0) / n_known, np.nan)
    known_fraction = n_known / zb.shape[0]
    with np.errstate(invalid="ignore"):
        span = np.where(
            n_known > 0,
            np.where(known, zb, -np.inf).max(axis=0) - np.where(known, zb, np.inf).min(axis=0),
            np.nan,
        )
    min_friction = blocks(np.asarray(terrain.friction, dtype=float)).min(axis=0)
    slippery_fraction = blocks(np.asarray(terrain.slippery, dtype=bool)).mean(axis=0)

    if f >= 3:
        xs = np.tile((np.arange(fc) - 0.5 * (fc - 1)) * res, fr)  # sample (i, j): x from j
        ys = np.repeat((np.arange(fr) - 0.5 * (fr - 1)) * res, fc)  # and y from i
        slope, relief, valid = _plane_fit(zb.reshape(fr * fc, nr * nc), xs, ys)
    else:
        slope, relief, valid = _quadratic_fit(mean_z, f * res)
    return {
        "elevation": mean_z,
        "slope": slope.reshape(nr, nc),
        "relief": relief.reshape(nr, nc),
        "known_fraction": known_fraction,
        "span": span,
        "plane_valid": valid.reshape(nr, nc),
        "min_friction": min_friction,
        "slippery_fraction": slippery_fraction,
    }


def _default_reach_climb(robot: AthleteModel | None) -> tuple[float, float]:
    """``(roll_height, climb)`` [m] from the robot (or the shipped robot's constants)."""
    lim = reach_limits(robot)
    return lim.roll_height, lim.climb


# ---------------------------------------------------------------------------------------------
# the planner
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _KeepOut:
    """What one keep-out disc closes on a route grid.

    Attributes:
        cells: ``(rows, cols)`` cells closed whole (cells with no swept edge).
        edges: ``(rows, cols, 8)`` directed edges closed.
        disc: ``(x, y, radius)`` [m].
    """

    cells: NDArray[np.bool_]
    edges: NDArray[np.bool_]
    disc: tuple[float, float, float]

    def holds(self, p: FloatArray, cell_closed: bool) -> bool:
        """True if the point ``p`` lies in the disc or in a cell it closes whole."""
        x, y, r = self.disc
        return cell_closed or math.hypot(p[0] - x, p[1] - y) <= r


def _pad_of(dr: int, dc: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Padding that places the cells with an in-grid neighbour at ``(dr, dc)`` in the grid."""
    return ((max(0, -dr), max(0, dr)), (max(0, -dc), max(0, dc)))


def _point(xy: ArrayLike, name: str) -> FloatArray:
    try:
        p = np.asarray(xy, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a point (x, y) [m], got {xy!r}") from None
    if p.shape != (2,):
        raise InvalidInput(f"{name} must be a point (x, y) [m], got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput(f"{name} must be finite, got {tuple(p.tolist())}")
    return p


class RoutePlanner:
    """A* route planner over a coarse cost grid (the robot as one point).

    Args:
        terrain: elevation map; satellite-resolution or finer.
        cell_size: route cell side [m]. Default :data:`DEFAULT_CELL_SIZE` (5 m, the robot's
            footprint) when the terrain is finer, the terrain's own resolution when it is
            coarser. The cell is a whole number of terrain cells: ``factor = round(cell_size /
            resolution)``, and :attr:`cell_size` reports the value used.
        cost_model: :class:`RouteCostModel`; default ``RouteCostModel()``.
        robot: the robot the thresholds come from; None uses the shipped robot's geometry
            constants (no model is loaded).
        edge_margin: cells whose centre is closer than this [m] to the map's edge are
            impassable (the feet would leave the map); default the robot's footprint radius
            (nominal foot radius + wheel radius, 2.75 m for the shipped robot). The start and
            goal cells are exempt.

    Raises:
        InvalidInput: ``cell_size`` smaller than the terrain resolution or not finite, a bad
            ``cost_model``, or a grid with fewer than 2 cells.
    """

    def __init__(
        self,
        terrain: Terrain,
        cell_size: float | None = None,
        cost_model: RouteCostModel | None = None,
        robot: AthleteModel | None = None,
        edge_margin: float | None = None,
    ) -> None:
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        if edge_margin is None:
            if robot is not None:
                edge_margin = robot.NOMINAL_FOOT_RADIUS + robot.leg.wheel_radius
            else:
                edge_margin = 2.5 + 0.25  # shipped robot: hexagon radius + wheel radius
        if not (isinstance(edge_margin, (int, float)) and math.isfinite(edge_margin)) or (
            edge_margin < 0
        ):
            raise InvalidInput(f"edge_margin must be a length >= 0 [m], got {edge_margin!r}")
        self.edge_margin = float(edge_margin)
        if cost_model is None:
            cost_model = RouteCostModel()
        if not isinstance(cost_model, RouteCostModel):
            raise InvalidInput(
                f"cost_model must be a RouteCostModel, got {type(cost_model).__name__}"
            )
        res = terrain.resolution
        if cell_size is None:
            factor = max(1, int(math.floor(DEFAULT_CELL_SIZE / res + 1e-9)))
        else:
            try:
                cs = float(cell_size)
            except (TypeError, ValueError):
                raise InvalidInput(f"cell_size must be a number [m], got {cell_size!r}") from None
            if not math.isfinite(cs) or cs <= 0:
                raise InvalidInput(f"cell_size must be a finite positive length [m], got {cs}")
            if cs < res * (1 - 1e-9):
                raise InvalidInput(
                    f"cell_size {cs:g} m is finer than the terrain resolution {res:g} m; pass "
                    f"cell_size >= {res:g} m (or None)"
                )
            factor = max(1, int(round(cs / res)))
        self._terrain = terrain
        self._factor = factor
        self._cell_size = factor * res
        self._model = cost_model
        self._thresholds = self._resolve(cost_model, robot)
        self._features = _cell_features(terrain, factor)
        shape = self._features["slope"].shape
        if shape[0] * shape[1] < 2:
            raise InvalidInput(
                f"cell_size {self._cell_size:g} m leaves a {shape[0]} x {shape[1]} route grid; "
                "use a smaller cell_size"
            )
        off = 0.5 * (factor - 1) * res
        self._origin = (terrain.origin[0] + off, terrain.origin[1] + off)
        if robot is not None:
            self.footprint_radius = float(robot.NOMINAL_FOOT_RADIUS + robot.leg.wheel_radius)
        else:
            self.footprint_radius = 2.5 + 0.25
        self._corr: _Corridors | None = None
        self._clearance: ClearanceLayer | None = None
        if res <= _FINE_RESOLUTION:
            layers = self._layers(terrain)
            if factor >= 3:
                self._corr = self._sweep(terrain, layers=layers)
            self._clearance = ClearanceLayer.over_grid(self._origin, self._cell_size, shape)
            self._clearance.update(layers["obstacle"], layers["known"], terrain.origin, res)
        self._classes = self._classify()
        self._edge = self._edge_mask()  # constant: computed once
        self._grids: dict[str, GridGraph] = {}
        self._observed = np.zeros(self._classes.shape, dtype=bool)

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _resolve(model: RouteCostModel, robot: AthleteModel | None) -> RouteThresholds:
        roll_h, climb = _default_reach_climb(robot)
        if robot is not None:
            v_wheel = float(robot.velocity_limit[robot.wheel_v_index(0)])
            speed = v_wheel * robot.leg.wheel_radius
            mass = robot.mass
            source = "robot"
        else:
            speed = 4.0 * 0.25  # shipped robot: wheel velocity limit 4 rad/s, radius 0.25 m
            mass = 850.0
            source = "default"
        roll_h = roll_h if model.roll_height is None else float(model.roll_height)
        step_h = climb if model.step_height is None else float(model.step_height)
        if step_h - model.step_margin <= roll_h:
            raise InvalidInput(
                f"step_height ({step_h:.4g} m) less step_margin ({model.step_margin:.4g} m) "
                f"must exceed roll_height ({roll_h:.4g} m)"
            )
        return RouteThresholds(
            roll_height=roll_h,
            step_height=step_h,
            roll_slope=float(model.roll_slope),
            max_slope=float(model.max_slope),
            roll_speed=speed if model.roll_speed is None else float(model.roll_speed),
            mass=mass if model.mass is None else float(model.mass),
            source=source,
        )

    def _layers(self, fine: Terrain) -> dict[str, FloatArray]:
        """:func:`_fine_layers` of ``fine`` with the planner's footprint and climb limit."""
        t = self._thresholds
        return _fine_layers(
            fine,
            self.footprint_radius,
            t.step_height - self._model.step_margin,
            math.tan(t.roll_slope),
        )

    def _sweep(
        self,
        fine: Terrain,
        cells: NDArray[np.bool_] | None = None,
        layers: dict[str, FloatArray] | None = None,
    ) -> _Corridors:
        """The corridors of the edges between ``cells`` (None: all) that ``fine`` covers."""
        t = self._thresholds
        return _corridors(
            fine,
            self._origin,
            self._cell_size,
            self._features["slope"].shape,
            self.footprint_radius,
            self._model.corridor_margin,
            t.step_height - self._model.step_margin,
            t.roll_slope,
            self._price,
            cells,
            layers,
        )

    def _price(self, relief: FloatArray, bowl: FloatArray) -> FloatArray:
        """Cost multiplier of a corridor: step over its ``relief``, climb out of its ``bowl``.

        ``step_factor (1 + clip((relief - roll_height) / (step_height - roll_height), 0, 1))``
        once the relief needs a step, ``bowl_factor`` times that for a bowl deeper than
        ``bowl_height`` (``inf`` when blocked), the larger of the two; 1 when it rolls.
        """
        t, m = self._thresholds, self._model
        span = t.step_height - t.roll_height
        with np.errstate(invalid="ignore"):
            step = np.where(
                relief <= t.roll_height,
                1.0,
                m.step_factor * (1.0 + np.clip((relief - t.roll_height) / span, 0.0, 1.0)),
            )
            bh = t.roll_height if m.bowl_height is None else float(m.bowl_height)
            bowl_m = np.where(
                bowl <= bh,
                1.0,
                m.step_factor * m.bowl_factor * (1.0 + np.clip((bowl - bh) / span, 0.0, 1.0)),
            )
        return np.where(np.isfinite(relief), np.maximum(step, bowl_m), np.inf)

    def _directed(self, arr: FloatArray, fill: Any) -> FloatArray:
        """Per-undirected-edge ``(rows, cols, 4)`` data as per-directed-edge ``(rows, cols, 8)``."""
        rows, cols = arr.shape[:2]
        out = np.full((rows, cols, 8), fill, dtype=arr.dtype)
        for k, (dr, dc, _) in enumerate(NEIGHBOURS):
            j = _DIR_OF[(dr, dc)]
            if (dr, dc) in _HALF_DIRS:
                out[..., k] = arr[..., j]
            else:  # the edge is stored at the other end
                r0, r1 = max(0, -dr), rows - max(0, dr)
                c0, c1 = max(0, -dc), cols - max(0, dc)
                out[r0:r1, c0:c1, k] = arr[r0 + dr : r1 + dr, c0 + dc : c1 + dc, j]
        return out

    def _corridor_mult(self) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Directed corridor multipliers ``(rows, cols, 8)`` and where they are known."""
        c = self._corr
        assert c is not None
        mult = self._directed(self._price(c.relief, c.bowl), np.inf)
        known = self._directed(c.known, False)
        return mult, known

    def _classify(self) -> NDArray[np.int8]:
        cls = self._classify_cells()
        if self._corr is None or not self._corr.known.any():
            return cls
        # on fine terrain a cell is what its best swept corridor is: a piece of a ridge in a
        # cell does not close it when the robot's width fits past it
        mult, known = self._corridor_mult()
        slope = self._features["slope"]
        t = self._thresholds
        with np.errstate(invalid="ignore"):
            steep = (slope > t.max_slope) | (
                np.tan(np.where(np.isfinite(slope), slope, 0.0)) > self._features["min_friction"]
            )
            best = np.where(known, mult, np.inf).min(axis=2)
            step = (best > 1.0) | (slope > t.roll_slope)
        has = self._corridor_classed(known, best) & (cls != CellClass.UNKNOWN)
        new = np.where(step, CellClass.STEP, CellClass.ROLL).astype(np.int8)
        new[~np.isfinite(best) | steep] = CellClass.IMPASSABLE
        return np.where(has, new, cls).astype(np.int8)

    def _corridor_classed(self, known: NDArray[np.bool_], best: FloatArray) -> NDArray[np.bool_]:
        """Cells classed and priced by their best swept corridor rather than their features.

        A cell with a swept corridor, unless every corridor swept so far is blocked while some
        of its edges are not swept yet (the camera map ended inside the neighbour): those
        edges are unknown, not blocked, so such a cell keeps its features' class and price.
        """
        rows, cols = known.shape[:2]
        in_grid = np.stack(
            [
                np.pad(np.ones((rows - abs(dr), cols - abs(dc)), dtype=bool), _pad_of(dr, dc))
                for dr, dc, _ in NEIGHBOURS
            ],
            axis=2,
        )
        partial = (known != in_grid).any(axis=2)
        return known.any(axis=2) & ~(partial & ~np.isfinite(best))

    def _classify_cells(self) -> NDArray[np.int8]:
        f = self._features
        t = self._thresholds
        slope, relief = f["slope"], f["relief"]
        unknown = (f["known_fraction"] < self._model.min_known) | ~f["plane_valid"]
        with np.errstate(invalid="ignore"):
            imp = (slope > t.max_slope) | (relief > t.step_height - self._model.step_margin)
            imp |= np.tan(np.where(np.isfinite(slope), slope, 0.0)) > f["min_friction"]
            step = (relief > t.roll_height) | (slope > t.roll_slope)
        cls = np.full(slope.shape, CellClass.ROLL, dtype=np.int8)
        cls[step] = CellClass.STEP
        cls[imp] = CellClass.IMPASSABLE
        cls[unknown] = CellClass.UNKNOWN
        return cls

    def _objective_grid(self, objective: str) -> tuple[FloatArray, FloatArray]:
        f = self._features
        t = self._thresholds
        m = self._model
        cls = self._classes
        slope = np.where(np.isfinite(f["slope"]), f["slope"], 0.0)
        relief = np.where(np.isfinite(f["relief"]), f["relief"], 0.0)
        tan = np.tan(slope)
        step_mult = m.step_factor * (
            1.0 + np.clip((relief - t.roll_height) / (t.step_height - t.roll_height), 0.0, 1.0)
        )
        slip = np.where(f["slippery_fraction"] > 0.5, m.slippery_factor, 1.0)
        if objective == "time":
            base = (1.0 + m.slope_time_factor * tan) / t.roll_speed
            unknown_cost = {"step": m.step_factor, "roll": 1.0}.get(m.unknown, math.inf)
            unknown_cost /= t.roll_speed
        elif objective == "energy":
            base = t.mass * m.gravity * (m.rolling_resistance + tan) / 1000.0
            e0 = t.mass * m.gravity * m.rolling_resistance / 1000.0
            unknown_cost = {"step": m.step_factor * e0, "roll": e0}.get(m.unknown, math.inf)
        else:  # distance
            base = np.ones_like(slope)
            unknown_cost = 1.0 if m.unknown in ("step", "roll") else math.inf
            step_mult = np.ones_like(slope)
            slip = np.ones_like(slope)
        roll_cost = base * slip
        cost = np.where(cls == CellClass.STEP, roll_cost * step_mult, roll_cost)
        cost = np.where(cls == CellClass.IMPASSABLE, math.inf, cost)
        cost = np.where(cls == CellClass.UNKNOWN, unknown_cost, cost)
        corridor = None
        if self._corr is not None and self._corr.known.any():
            mult, known = self._corridor_mult()
            with np.errstate(invalid="ignore"):
                slope_step = np.where(f["slope"] > t.roll_slope, m.step_factor, 1.0)
                steep = (f["slope"] > t.max_slope) | (np.tan(slope) > f["min_friction"])
            if objective == "distance":
                mult = np.where(np.isfinite(mult), 1.0, math.inf)
                slope_step = np.ones_like(slope_step)
            unknown = cls == CellClass.UNKNOWN
            best = np.where(known, mult, np.inf).min(axis=2)
            has = self._corridor_classed(known, best) & ~unknown
            cell_mult = np.maximum(best, slope_step)
            cost = np.where(has & (cls != CellClass.IMPASSABLE), roll_cost * cell_mult, cost)
            corridor = (mult, known, np.where(steep, math.inf, roll_cost), slope_step, unknown)
        cost = np.ascontiguousarray(cost, dtype=float)
        cost.flags.writeable = False
        edges = cell_edges(cost, self._cell_size)
        if corridor is not None:
            mult, known, b, sm, unknown = corridor
            nb_b = at_neighbours(b, math.inf)
            nb_sm = at_neighbours(sm, 1.0)
            nb_unknown = at_neighbours(unknown, True)
            lengths = np.array([d for _, _, d in NEIGHBOURS]) * self._cell_size
            with np.errstate(invalid="ignore"):
                e = lengths * 0.5 * (b[..., None] + nb_b)
                e = e * np.maximum(mult, 0.5 * (sm[..., None] + nb_sm))
                e = e * self._directed(self._corr.stretch, 1.0)  # a bent corridor's length
            use = known & ~unknown[..., None] & ~nb_unknown
            edges = np.where(use, e, edges)
            # the cell rule: the robot leaves and enters a swept cell within its free part
            shut = self._corr.cell_rule_closed(0.125 * self._cell_size)
            edges = np.where(~use & shut, math.inf, edges)
        edges.flags.writeable = False
        return cost, edges

    def _grid(self, objective: str, reward: ArrayLike | None) -> GridGraph:
        if objective not in _OBJECTIVES:
            raise UnknownName("objective", objective, _OBJECTIVES)
        if objective not in self._grids:
            cost, edges = self._objective_grid(objective)
            self._grids[objective] = GridGraph(cost, self._cell_size, edges)
        base = self._grids[objective]
        if reward is None:
            return base
        try:
            r = np.asarray(reward, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput("reward must be an array of numbers") from None
        if r.shape != base.cost.shape:
            raise InvalidInput(
                f"reward must have the cost grid's shape {base.cost.shape} (rows = y, cols = x),"
                f" got {r.shape}"
            )
        if not np.all(np.isfinite(r)) or np.any(r < 0):
            raise InvalidInput("reward must be finite and >= 0 in every cell")
        cost = np.where(np.isfinite(base.cost), np.maximum(base.cost - r, 0.0), math.inf)
        cost.flags.writeable = False
        if self._corr is None or not self._corr.known.any():
            return GridGraph(cost, self._cell_size)  # the cell rule on the rewarded cells
        # a swept edge loses the mean reward of its two cells per metre, never below zero
        lengths = np.array([d for _, _, d in NEIGHBOURS]) * self._cell_size
        rr = lengths * 0.5 * (r[..., None] + at_neighbours(r, 0.0))
        edges = np.where(np.isfinite(base.edges), np.maximum(base.edges - rr, 0.0), math.inf)
        return GridGraph(cost, self._cell_size, edges)

    # ------------------------------------------------------------------ map updates
    def refine(self, observed: Terrain, keep: Sequence[ArrayLike] = ()) -> RoutePlanner:
        """A planner on the same grid whose cells ``observed`` covers use its data instead.

        ``observed`` is a finer map of part of the area (a camera terrain: NaN where unseen).
        Every route cell with at least ``min_known`` of its extent known in ``observed`` gets
        its features recomputed from the observed samples inside it (plane fit: ``slope``,
        ``relief``; ``elevation``) and is classified again; ``min_friction`` and
        ``slippery_fraction`` take the worse of the old value and the observed one (a camera
        map carries the default friction, not a measurement). The other cells keep theirs.
        Refinements accumulate: ``p.refine(a).refine(b)`` holds ``b`` where ``b`` covers a cell
        and ``a`` elsewhere. The grid, the thresholds and the edge mask do not change, so
        routes and costs of the two planners compare cell for cell.

        Args:
            observed: the finer terrain (its resolution at most a third of :attr:`cell_size`).
            keep: points (x, y) [m] whose cells keep their current features (e.g. the cell the
                robot stands in, which it has shown to be passable).

        Returns:
            A new :class:`RoutePlanner`; this one is unchanged. :attr:`observed_mask` says
            which cells have been refined.

        Raises:
            InvalidInput: ``observed`` is not a :class:`~athlete_opt.terrain.Terrain` or is too
                coarse to fit a plane in a cell.
        """
        if not isinstance(observed, Terrain):
            raise InvalidInput(f"observed must be a Terrain, got {type(observed).__name__}")
        res = observed.resolution
        cs = self._cell_size
        n_side = int(round(cs / res))
        if n_side < 3:
            raise InvalidInput(
                f"observed resolution {res:g} m is too coarse for {cs:g} m route cells: pass a "
                f"terrain finer than {cs / 3:.3g} m"
            )
        kept = {self._cell_of(_point(k, "keep"), "keep") for k in keep}
        h = 0.5 * cs
        x0, x1, y0, y1 = observed.bounds
        # only the block of cells the observed map's bounds overlap (cheap on a large grid)
        ox, oy = self._origin
        rows, cols = self.shape
        c_lo = max(0, int(math.floor((x0 - ox + h) / cs)))
        c_hi = min(cols - 1, int(math.ceil((x1 - ox - h) / cs)))
        r_lo = max(0, int(math.floor((y0 - oy + h) / cs)))
        r_hi = min(rows - 1, int(math.ceil((y1 - oy - h) / cs)))
        rr, cc = np.mgrid[r_lo : r_hi + 1, c_lo : c_hi + 1]
        centres = self.cell_center(np.stack([rr, cc], axis=-1))
        touch = (
            (centres[..., 0] + h > x0)
            & (centres[..., 0] - h < x1)
            & (centres[..., 1] + h > y0)
            & (centres[..., 1] - h < y1)
        )
        z = np.where(observed.known, np.asarray(observed.elevation, dtype=float), np.nan)
        fric = np.asarray(observed.friction, dtype=float)
        slip = np.asarray(observed.slippery, dtype=bool)
        xs_all, ys_all = np.asarray(observed.x), np.asarray(observed.y)
        feats = {k: np.array(v, copy=True) for k, v in self._features.items()}
        mask = np.array(self._observed, copy=True)
        updated = np.zeros(self.shape, dtype=bool)
        min_known = self._model.min_known
        for i, j in zip(*np.nonzero(touch), strict=True):
            r, c = int(rr[i, j]), int(cc[i, j])
            if (r, c) in kept:
                continue
            cx, cy = centres[i, j]
            ix = np.flatnonzero((xs_all >= cx - h) & (xs_all < cx + h))
            iy = np.flatnonzero((ys_all >= cy - h) & (ys_all < cy + h))
            if ix.size == 0 or iy.size == 0:
                continue
            block = z[np.ix_(iy, ix)]
            known = np.isfinite(block)
            if known.sum() < min_known * n_side * n_side:
                continue
            lx, ly = np.meshgrid(xs_all[ix] - cx, ys_all[iy] - cy)
            slope, relief, valid = _plane_fit(block.reshape(-1, 1), lx.reshape(-1), ly.reshape(-1))
            if not valid[0]:
                continue
            feats["slope"][r, c] = slope[0]
            feats["relief"][r, c] = relief[0]
            feats["plane_valid"][r, c] = True
            feats["known_fraction"][r, c] = min(1.0, known.sum() / (n_side * n_side))
            feats["elevation"][r, c] = float(np.nanmean(block))
            feats["span"][r, c] = float(np.nanmax(block) - np.nanmin(block))
            # cameras see shape, not grip: friction and slipperiness only ever get worse
            seen_mu = float(fric[np.ix_(iy, ix)][known].min())
            seen_slip = float(slip[np.ix_(iy, ix)][known].mean())
            feats["min_friction"][r, c] = min(float(feats["min_friction"][r, c]), seen_mu)
            feats["slippery_fraction"][r, c] = max(
                float(feats["slippery_fraction"][r, c]), seen_slip
            )
            mask[r, c] = True
            updated[r, c] = True
        out = copy.copy(self)
        out._features = feats
        out._observed = mask
        if res <= _FINE_RESOLUTION and updated.any():
            # the corridors between cells the cameras now cover are swept on the camera map,
            # and the obstacles the cameras saw replace the clearance layer's there
            layers = out._layers(observed)
            new = out._sweep(observed, updated, layers)
            lay = (
                ClearanceLayer.over_grid(self._origin, cs, self.shape)
                if self._clearance is None
                else self._clearance.copy()
            )
            lay.update(layers["obstacle"], layers["known"], observed.origin, res)
            out._clearance = lay
            old = _Corridors.empty(self.shape) if self._corr is None else self._corr
            out._corr = old.merged(new)
        out._classes = out._classify()
        out._grids = {}
        return out

    def optimistic(self) -> RoutePlanner:
        """The planner with the unseen cells that the coarse map closes by relief alone open.

        On a coarse map (a satellite map of 2 m samples and 4 m cells) a cell's relief is the
        residual range of a quadratic fit over the inner 3 x 3 cells of a 5 x 5 window
        (12 m for 4 m cells): a cell beside a crater or a hill inherits its relief, and a
        rollable slope out of a ridge's gap reads as a wall. A cell the cameras have not
        refined (not in :attr:`observed_mask`), with no swept corridor, that is impassable by
        its relief only (not its slope or its friction) and whose own samples span no more than
        the climb limit plus what a rollable slope rises across the cell's diagonal (a cliff
        through the cell spans more) is classed STEP here, priced as the hardest step (its
        relief clipped to the climb limit): a route that must cross it goes to look, and the
        cameras' refinement then closes it again or opens it for good.

        Returns:
            A new :class:`RoutePlanner` (this one is unchanged), or this planner itself when
            no cell is closed that way.
        """
        f, t = self._features, self._thresholds
        climb = t.step_height - self._model.step_margin
        slope = np.where(np.isfinite(f["slope"]), f["slope"], 0.0)
        swept = (
            np.zeros(self.shape, dtype=bool) if self._corr is None else self._corr.known.any(axis=2)
        )
        with np.errstate(invalid="ignore"):
            by_relief = (f["relief"] > climb) & (slope <= t.max_slope)
            by_relief &= np.tan(slope) <= f["min_friction"]
            rise = climb + math.sqrt(2.0) * self._cell_size * math.tan(t.roll_slope)
            by_relief &= f["span"] <= rise
        closed = (self._classes == CellClass.IMPASSABLE) & by_relief & ~self._observed & ~swept
        if not closed.any():
            return self
        feats = dict(self._features)
        feats["relief"] = np.where(closed, climb, f["relief"])
        out = copy.copy(self)
        out._features = feats
        out._classes = out._classify()
        out._grids = {}
        return out

    @property
    def swept_mask(self) -> NDArray[np.bool_]:
        """Cells ``(rows, cols)`` with at least one edge priced by its swept corridor."""
        return self._swept_edges().any(axis=2)

    @property
    def observed_mask(self) -> NDArray[np.bool_]:
        """Cells whose features come from :meth:`refine` rather than the original terrain."""
        return self._observed

    # ------------------------------------------------------------------ geometry
    @property
    def terrain(self) -> Terrain:
        """The terrain the grid was built from."""
        return self._terrain

    @property
    def cell_size(self) -> float:
        """Route cell side [m]."""
        return self._cell_size

    @property
    def factor(self) -> int:
        """Terrain cells per route cell side [-]."""
        return self._factor

    @property
    def origin(self) -> tuple[float, float]:
        """World ``(x, y)`` [m] of the centre of route cell ``(0, 0)``."""
        return self._origin

    @property
    def shape(self) -> tuple[int, int]:
        """Route grid shape ``(rows, cols)`` (rows = y, cols = x)."""
        return tuple(self._classes.shape)  # type: ignore[return-value]

    @property
    def cost_grid(self) -> FloatArray:
        """Cost per metre of the default ``"time"`` objective [s/m], ``inf`` = impassable."""
        return self._grid("time", None).cost

    def cost_grid_for(self, objective: str = "time", reward: ArrayLike | None = None) -> FloatArray:
        """Cost grid of ``objective``, optionally with a ``reward`` layer subtracted.

        Units: ``"time"`` [s/m], ``"distance"`` [-], ``"energy"`` [kJ/m]. The reward is
        subtracted and the result clipped at 0; impassable cells stay ``inf``.

        Raises:
            UnknownName: unknown objective.
            InvalidInput: ``reward`` of the wrong shape, negative or not finite.
        """
        return self._grid(objective, reward).cost

    @property
    def cell_class(self) -> NDArray[np.int8]:
        """Per-cell :class:`CellClass` codes ``(rows, cols)``."""
        return self._classes

    @property
    def features(self) -> dict[str, FloatArray]:
        """Per-cell features ``(rows, cols)``.

        Keys: ``elevation`` (mean [m]), ``slope`` [rad], ``relief`` [m], ``known_fraction``,
        ``min_friction``, ``slippery_fraction`` and ``plane_valid``.
        """
        return dict(self._features)

    @property
    def thresholds(self) -> RouteThresholds:
        """The resolved thresholds and constants (see :class:`RouteThresholds`)."""
        return self._thresholds

    @property
    def cost_model(self) -> RouteCostModel:
        """The cost model."""
        return self._model

    def cell_center(self, cell: tuple[int, int] | ArrayLike) -> FloatArray:
        """World ``(x, y)`` [m] of the centre of ``cell = (row, col)`` (or ``(n, 2)`` cells)."""
        c = np.asarray(cell, dtype=float)
        xy = np.stack(
            [
                self._origin[0] + c[..., 1] * self._cell_size,
                self._origin[1] + c[..., 0] * self._cell_size,
            ],
            axis=-1,
        )
        return xy

    def _cell_centres(self) -> FloatArray:
        """World ``(x, y)`` of every cell centre, ``(rows, cols, 2)``."""
        rows, cols = np.indices(self.shape)
        return self.cell_center(np.stack([rows, cols], axis=-1))

    def _edge_mask(self) -> NDArray[np.bool_]:
        """Cells whose centre is closer than :attr:`edge_margin` to the map's edge."""
        c = self._cell_centres()
        x0, x1, y0, y1 = self._terrain.bounds
        d = np.minimum.reduce([c[..., 0] - x0, x1 - c[..., 0], c[..., 1] - y0, y1 - c[..., 1]])
        return d < self.edge_margin

    def _keep_out_mask(self, discs: Sequence[Sequence[float]]) -> NDArray[np.bool_]:
        """Cells ``(rows, cols)`` a keep-out disc ``(x, y, radius)`` closes (see :meth:`plan`)."""
        masks = self._keep_out_masks(discs)
        if not masks:
            return np.zeros(self.shape, dtype=bool)
        return np.logical_or.reduce([m.cells for m in masks])

    def _swept_edges(self) -> NDArray[np.bool_]:
        """Directed edges ``(rows, cols, 8)`` priced by their swept corridor (not the cell rule).

        The same edges as :meth:`_objective_grid` prices by the corridor: known, between two
        cells that are not UNKNOWN.
        """
        if self._corr is None or not self._corr.known.any():
            return np.zeros((*self.shape, 8), dtype=bool)
        unknown = self._classes == CellClass.UNKNOWN
        known = self._directed(self._corr.known, False)
        return known & ~unknown[..., None] & ~at_neighbours(unknown, True)

    def _keep_out_masks(self, discs: Sequence[Sequence[float]]) -> list[_KeepOut]:
        """What each keep-out disc ``(x, y, radius)`` closes (see :meth:`plan`'s ``keep_out``)."""
        if len(discs) == 0:
            return []
        try:
            d = np.asarray(discs, dtype=float).reshape(-1, 3)
        except (TypeError, ValueError):
            raise InvalidInput("keep_out must be a sequence of (x, y, radius) [m]") from None
        if not np.all(np.isfinite(d)) or np.any(d[:, 2] < 0):
            raise InvalidInput("keep_out discs need finite centres and radii >= 0 [m]")
        centres = self._cell_centres()
        swept = self._swept_edges()
        swept_cell = swept.any(axis=2)
        seg_a, seg_b = self._corridor_segments()
        out = []
        for x, y, r in d:
            by_cell = np.hypot(centres[..., 0] - x, centres[..., 1] - y) <= r
            if self._terrain.contains((x, y)):
                by_cell[self._cell_of(np.array([x, y]), "keep_out")] = True
            # the cell rule's edges: into or out of a cell the disc covers
            edges = (by_cell[..., None] | at_neighbours(by_cell, False)) & ~swept
            if seg_a is not None:
                # a swept edge: where its centre line (the corridor the footprint was swept
                # along) passes within the radius of the disc's centre
                p = np.array([x, y])
                ab = seg_b - seg_a
                u = np.clip(
                    np.einsum("...i,...i", p - seg_a, ab)
                    / np.maximum(np.einsum("...i,...i", ab, ab), 1e-12),
                    0.0,
                    1.0,
                )
                dist = np.linalg.norm(seg_a + u[..., None] * ab - p, axis=-1)
                # a bent corridor runs along its own path through the free space, not the
                # straight line: its distance is the path's
                for key, line in self._corr.paths.items():
                    dist[key] = _polyline_distance(line, p)
                edges |= swept & self._directed(dist <= r, False)
            out.append(_KeepOut(by_cell & ~swept_cell, edges, (float(x), float(y), float(r))))
        return out

    def _corridor_segments(self) -> tuple[FloatArray, FloatArray] | tuple[None, None]:
        """Each undirected edge's swept centre line ``(rows, cols, 4, 2)``: its two ends [m]."""
        if self._corr is None:
            return None, None
        centres = self._cell_centres()
        a = np.empty((*self.shape, 4, 2))
        b = np.empty((*self.shape, 4, 2))
        for k, (dr, dc) in enumerate(_HALF_DIRS):
            norm = math.hypot(dr, dc)
            shift = (
                np.array([-dr / norm, dc / norm])[None, None, :] * self._corr.offset[..., k, None]
            )
            a[:, :, k] = centres + shift
            b[:, :, k] = a[:, :, k] + self._cell_size * np.array([dc, dr], dtype=float)
        return a, b

    def cell_of(self, xy: ArrayLike) -> tuple[int, int]:
        """Route cell ``(row, col)`` containing the point ``xy`` [m].

        Raises:
            OffMap: the point is outside the terrain map.
            InvalidInput: ``xy`` is not a finite point.
        """
        p = _point(xy, "xy")
        return self._cell_of(p, "xy")

    def _cell_of(self, p: FloatArray, name: str) -> tuple[int, int]:
        if not self._terrain.contains(p):
            xmin, xmax, ymin, ymax = self._terrain.bounds
            raise OffMap(
                f"{name} ({p[0]:.4g}, {p[1]:.4g}) m is off the map (x in [{xmin:.4g}, "
                f"{xmax:.4g}] m, y in [{ymin:.4g}, {ymax:.4g}] m); pass a point on the terrain"
            )
        res = self._terrain.resolution
        ox, oy = self._terrain.origin
        rows, cols = self.shape
        col = int(math.floor((p[0] - (ox - 0.5 * res)) / self._cell_size))
        row = int(math.floor((p[1] - (oy - 0.5 * res)) / self._cell_size))
        return (min(max(row, 0), rows - 1), min(max(col, 0), cols - 1))

    def path_cost(self, cells: Sequence[tuple[int, int]], objective: str = "time") -> float:
        """Cost of a cell path: the sum of its edge costs (:meth:`edge_costs`).

        Raises:
            InvalidInput: two consecutive cells are not 8-neighbours.
        """
        return edge_path_cost(self._grid(objective, None).edges, cells)

    def edge_costs(self, objective: str = "time") -> FloatArray:
        """Cost of every directed edge ``(rows, cols, 8)`` in the objective's units.

        Edge ``k`` of cell ``(r, c)`` goes to ``(r + dr, c + dc)`` for ``(dr, dc)`` in the
        order E, W, N, S, NE, NW, SE, SW (``(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1),
        (-1, 1), (-1, -1)``; rows = y). On fine terrain the cost of the footprint's swept
        corridor (``length x mean roll cost of the two cells x the corridor's multiplier``),
        else the cell rule ``length (cost[a] + cost[b]) / 2``; ``inf`` = no edge.

        Raises:
            UnknownName: unknown objective.
        """
        return self._grid(objective, None).edges

    # ------------------------------------------------------------------ planning
    def plan(
        self,
        start_xy: ArrayLike,
        goal_xy: ArrayLike,
        waypoints: Sequence[ArrayLike] = (),
        objective: str = "time",
        reward: ArrayLike | None = None,
        *,
        heuristic: str = "octile",
        engine: str = "auto",
        max_expansions: int | None = None,
        time_limit: float | None = None,
        keep_out: Sequence[Sequence[float]] = (),
        leave_start: bool = False,
    ) -> RoutePlan:
        """Plan the cheapest route from ``start_xy`` through ``waypoints`` to ``goal_xy``.

        Each leg (start -> waypoint 0 -> ... -> goal) is an independent A* search between the
        points' cells, so the concatenation is optimal among routes that visit the waypoints'
        cells in order.

        Args:
            start_xy: start point (x, y) [m].
            goal_xy: goal point (x, y) [m].
            waypoints: points (x, y) [m] to visit in order.
            objective: ``"time"`` (default), ``"distance"`` or ``"energy"``.
            reward: optional per-cell reward (``(rows, cols)``, objective units per metre,
                >= 0) subtracted from the cost (clipped at 0).
            heuristic: ``"octile"`` (default) or ``"euclidean"`` centre distance times the
                cheapest cell cost; both admissible.
            engine: ``"auto"``, ``"python"`` or ``"csgraph"`` (see the module docstring).
            max_expansions: node budget over all legs (None: unlimited) -> ``NODE_LIMIT``.
            time_limit: wall-time budget [s] (None: unlimited) -> ``TIMEOUT``.
            keep_out: discs ``(x, y, radius)`` [m] the route must avoid (where the lower
                planners found the way blocked). An edge priced by its swept corridor (fine
                terrain) is closed when the corridor's centre line passes within the radius
                of the disc's centre: a disc closes the corridors through it and no other, so
                a gap as wide as the robot stays open past a disc beside it. Elsewhere (the
                cell rule) every cell whose centre lies in a disc, and the cell containing its
                centre, is impassable. A point inside a disc (or in a cell one closes) is
                ``NO_PATH``; when only the discs separate two points,
                :attr:`RoutePlan.blocking_discs` says which ones.
            leave_start: the robot is in the start cell, so it can leave it: an impassable
                start cell (not one in a keep-out disc) is priced like the dearest passable
                cell of the grid instead of making the plan ``NO_PATH``.

        Returns:
            A :class:`RoutePlan`.

        Raises:
            OffMap: the start, the goal or a waypoint is off the terrain map.
            InvalidInput: a point is malformed, a budget is not positive, or ``reward`` is bad.
            UnknownName: unknown ``objective``, ``heuristic`` or ``engine``.
        """
        t0 = time.perf_counter()
        start = _point(start_xy, "start_xy")
        goal = _point(goal_xy, "goal_xy")
        try:
            wps = [_point(w, f"waypoint {i}") for i, w in enumerate(waypoints)]
        except TypeError:
            raise InvalidInput("waypoints must be a sequence of points (x, y) [m]") from None
        if heuristic not in _HEURISTICS:
            raise UnknownName("heuristic", heuristic, _HEURISTICS)
        if engine not in _ENGINES:
            raise UnknownName("engine", engine, _ENGINES)
        if max_expansions is not None and (
            isinstance(max_expansions, bool)
            or int(max_expansions) != max_expansions
            or max_expansions < 1
        ):
            raise InvalidInput(f"max_expansions must be a positive integer, got {max_expansions!r}")
        if time_limit is not None and not (
            isinstance(time_limit, (int, float)) and math.isfinite(time_limit) and time_limit > 0
        ):
            raise InvalidInput(
                f"time_limit must be a positive number of seconds, got {time_limit!r}"
            )
        names = ["start", *[f"waypoint {i}" for i in range(len(wps))], "goal"]
        points = [start, *wps, goal]
        cells = [self._cell_of(p, "start_xy" if k == 0 else names[k]) for k, p in enumerate(points)]
        base_grid = self._grid(objective, reward)
        discs = self._keep_out_masks(keep_out)
        kept = np.zeros(self.shape, dtype=bool)
        kept_edges = np.zeros((*self.shape, 8), dtype=bool)
        for m in discs:
            kept |= m.cells
            kept_edges |= m.edges
        inside = [
            any(m.holds(p, bool(m.cells[c])) for m in discs)
            for p, c in zip(points, cells, strict=True)
        ]
        edge = self._edge.copy()
        for c in (cells[0], cells[-1]):
            edge[c] = False
        s0 = cells[0]
        free_start = bool(
            leave_start
            and not inside[0]
            and (not np.isfinite(base_grid.cost[s0]) or not np.isfinite(base_grid.edges[s0]).any())
        )
        grid = self._masked(base_grid, kept | edge, s0 if free_start else None, kept_edges)
        if engine == "auto":
            engine = "python" if grid.cost.size <= AUTO_PYTHON_MAX_CELLS else "csgraph"

        def result(status: Status, **kw: Any) -> RoutePlan:
            base: dict[str, Any] = {
                "status": status,
                "cells": [],
                "xy": np.zeros((0, 2)),
                "cost": math.inf,
                "segment_costs": [],
                "nodes_expanded": 0,
                "objective": objective,
                "engine": engine,
                "start_xy": start,
                "goal_xy": goal,
                "waypoints": np.array(wps).reshape(-1, 2),
                "cost_grid": grid.cost,
                "cell_size": self._cell_size,
                "origin": self._origin,
                "edge_costs": grid.edges,
            }
            base.update(kw)
            return RoutePlan(solve_time=time.perf_counter() - t0, **base)

        for name, p, c, held in zip(names, points, cells, inside, strict=True):
            if held:
                holding = tuple(i for i, m in enumerate(discs) if m.holds(p, bool(m.cells[c])))
                return result(
                    Status.NO_PATH,
                    blocked=name,
                    blocking_discs=holding,
                    message=(
                        f"{name} ({p[0]:.4g}, {p[1]:.4g}) m lies inside a keep-out disc (or a "
                        f"cell {c} one closes); remove that disc or move the point"
                    ),
                )
            if not np.isfinite(grid.cost[c]):
                why = CellClass(int(self._classes[c])).name.lower()
                return result(
                    Status.NO_PATH,
                    blocked=name,
                    message=(
                        f"{name} ({p[0]:.4g}, {p[1]:.4g}) m lies in cell {c}, which is "
                        f"{why} (slope {math.degrees(self._features['slope'][c]):.1f} deg, "
                        f"relief {self._features['relief'][c]:.3g} m); move it to a passable cell"
                    ),
                )
        budget = Budget(max_expansions, time_limit)
        search = astar_grid if engine == "python" else astar_csgraph
        path_cells: list[tuple[int, int]] = [cells[0]]
        seg_costs: list[float] = []
        expanded = 0
        for k in range(len(cells) - 1):
            a, b = grid.pindex(cells[k]), grid.pindex(cells[k + 1])
            path, n_exp, status = search(grid, a, b, heuristic, budget)
            expanded += n_exp
            if status is not Status.OK or path is None:
                if status is Status.NO_PATH:
                    msg = (
                        f"{names[k + 1]} cell {cells[k + 1]} cannot be reached from {names[k]} "
                        f"cell {cells[k]}: impassable cells separate them"
                    )
                    hit: tuple[int, ...] = ()
                    if discs:
                        free = self._masked(base_grid, edge, s0 if free_start else None)
                        hit, n_free = self._discs_crossed(
                            free, discs, cells[k], cells[k + 1], search
                        )
                        expanded += n_free
                    if hit:
                        d = np.asarray(keep_out, dtype=float).reshape(-1, 3)
                        listed = ", ".join(
                            f"{i} ({d[i, 0]:.1f}, {d[i, 1]:.1f}) r {d[i, 2]:.2f} m" for i in hit
                        )
                        msg = (
                            f"{names[k + 1]} cell {cells[k + 1]} cannot be reached from "
                            f"{names[k]} cell {cells[k]}: only the keep-out discs separate them "
                            f"(the cheapest route without discs crosses disc {listed}); relax "
                            "those discs"
                        )
                    return result(
                        status,
                        blocked=names[k + 1],
                        message=msg,
                        nodes_expanded=expanded,
                        blocking_discs=hit,
                    )
                msg = (
                    f"search stopped on its {'node' if status is Status.NODE_LIMIT else 'time'} "
                    f"budget after {expanded} expansions (leg {k}: {names[k]} -> {names[k + 1]});"
                    " raise max_expansions / time_limit"
                )
                return result(status, message=msg, nodes_expanded=expanded)
            leg = [grid.unpindex(p) for p in path]
            seg_costs.append(edge_path_cost(grid.edges, leg))
            path_cells.extend(leg[1:])
        xy = self._route_points(path_cells, start, goal)
        if self._clearance is not None:
            need = self.footprint_radius + 0.5 * self._model.corridor_margin
            x0, x1, y0, y1 = self._terrain.bounds
            em = self.edge_margin
            box = (x0 + em, x1 - em, y0 + em, y1 - em)
            xy = keep_clear(xy, self._clearance, need, 0.5 * self._cell_size, box)
        return result(
            Status.OK,
            cells=path_cells,
            xy=xy,
            cost=float(sum(seg_costs)),
            segment_costs=seg_costs,
            nodes_expanded=expanded,
            message=f"route of {len(path_cells)} cells, cost {sum(seg_costs):.6g}",
        )

    def _masked(
        self,
        grid: GridGraph,
        bad: NDArray[np.bool_],
        free_start: tuple[int, int] | None,
        closed: NDArray[np.bool_] | None = None,
    ) -> GridGraph:
        """``grid`` with the ``bad`` cells (and every edge into them) and ``closed`` edges shut.

        ``free_start``: a start cell the robot stands in, left by the cell rule at the price of
        the dearest passable cell (see :meth:`plan`'s ``leave_start``); None: none.
        ``closed``: directed edges ``(rows, cols, 8)`` to close (the keep-out discs'), after
        the start cell's.
        """
        if not bad.any() and free_start is None and (closed is None or not closed.any()):
            return grid
        cost = np.where(bad, math.inf, grid.cost)
        edges = np.array(grid.edges, copy=True)
        edges[bad] = math.inf
        edges[at_neighbours(bad, False)] = math.inf
        if free_start is not None:
            finite = grid.cost[np.isfinite(grid.cost)]
            cost[free_start] = float(finite.max()) if finite.size else 1.0
            # out of (and back into) the start cell by the cell rule
            r0, c0 = free_start
            for k, (dr, dc, d) in enumerate(NEIGHBOURS):
                r1, c1 = r0 + dr, c0 + dc
                if 0 <= r1 < cost.shape[0] and 0 <= c1 < cost.shape[1]:
                    w = d * self._cell_size * 0.5 * (cost[free_start] + cost[r1, c1])
                    edges[r0, c0, k] = w
                    edges[r1, c1, K_OF[(-dr, -dc)]] = w
        if closed is not None:
            edges[closed] = math.inf
        cost.flags.writeable = False
        return GridGraph(cost, self._cell_size, edges)

    @staticmethod
    def _discs_crossed(
        free: GridGraph,
        discs: list[_KeepOut],
        a: tuple[int, int],
        b: tuple[int, int],
        search: Any,
    ) -> tuple[tuple[int, ...], int]:
        """The discs the cheapest ``a -> b`` route on ``free`` (no discs) crosses, expansions.

        Empty when ``b`` cannot be reached without the discs either (the terrain separates
        them). The search has its own node budget of the grid's size (it settles each cell at
        most once), so the report never depends on the caller's budget or on the clock.
        """
        budget = Budget(free.cost.size + 1, None)
        path, n_exp, status = search(free, free.pindex(a), free.pindex(b), "octile", budget)
        if status is not Status.OK or path is None:
            return (), n_exp
        cells = [free.unpindex(p) for p in path]
        on = np.zeros(free.cost.shape, dtype=bool)
        used = np.zeros((*free.cost.shape, 8), dtype=bool)
        for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:], strict=True):
            on[r0, c0] = on[r1, c1] = True
            used[r0, c0, K_OF[(r1 - r0, c1 - c0)]] = True
        hit = tuple(
            i for i, m in enumerate(discs) if (m.cells & on).any() or (m.edges & used).any()
        )
        return hit, n_exp

    def _route_points(
        self, cells: list[tuple[int, int]], start: FloatArray, goal: FloatArray
    ) -> FloatArray:
        """The route polyline ``(n, 2)`` [m]: each edge along its own swept corridor.

        An edge whose corridor is offset from the cell centres' line (a gap off the grid) runs
        along that corridor's centre line, the line the footprint was swept along. Two
        consecutive corridors meet where their centre lines cross, if that is inside their
        shared cell, else halfway between their ends there (:func:`keep_clear` then keeps the
        joint off obstacles). Without corridors the points are the cell centres. The first and
        last points are ``start`` and ``goal``.
        """
        centres = self.cell_center(np.array(cells)).reshape(-1, 2)
        return corridor_points(self._corr, cells, centres, start, goal, self._cell_size)

    def __repr__(self) -> str:
        rows, cols = self.shape
        counts = np.bincount(self._classes.ravel(), minlength=4)
        return (
            f"RoutePlanner({rows} x {cols} cells of {self._cell_size:g} m, roll {counts[0]}, "
            f"step {counts[1]}, impassable {counts[2]}, unknown {counts[3]})"
        )


def _polyline_distance(line: FloatArray, p: FloatArray) -> float:
    """Distance [m] from the point ``p`` to the polyline ``line`` ``(n, 2)``."""
    a, b = line[:-1], line[1:]
    if len(a) == 0:
        return float(np.hypot(*(line[0] - p)))
    ab = b - a
    u = np.clip(
        np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
        0.0,
        1.0,
    )
    return float(np.linalg.norm(a + u[:, None] * ab - p, axis=1).min())


def _path_cost(cost: FloatArray, cells: Sequence[tuple[int, int]], cell_size: float) -> float:
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:], strict=True):
        dr, dc = abs(r1 - r0), abs(c1 - c0)
        if max(dr, dc) != 1:
            raise InvalidInput(f"cells {(r0, c0)} and {(r1, c1)} are not 8-neighbours")
        d = cell_size * (_SQRT2 if dr and dc else 1.0)
        total += d * (0.5 * float(cost[r0, c0]) + 0.5 * float(cost[r1, c1]))
    return total
