"""Route planner: A* over a coarse cost grid, the robot modelled as one point.

The route planner is the top layer of the planning stack (paper, "Route Planner"): it reads
low-resolution ("satellite") elevation, divides it into cells about the robot's size and gives
each cell a cost per metre: the expected time to cross it by default. Cells the robot can roll
across are cheap, cells that will need stepping are about an order of magnitude dearer, and
cells that are too steep, too rough or hold rises too high to climb are excluded (``inf``).

The planner is assembled from the concepts of this package: the cell features
(:mod:`~athlete_opt.route.cells`), the cost model and its thresholds
(:mod:`~athlete_opt.route.cost_model`), the cell classes (:mod:`~athlete_opt.route.classes`),
on fine terrain the footprint's swept corridors (:mod:`~athlete_opt.route.sweep`) and the
clearance layer (:mod:`~athlete_opt.route.clearance`), the cost grids
(:mod:`~athlete_opt.route.cost_grid`), keep-out discs (:mod:`~athlete_opt.route.keep_out`), the
search engines (:mod:`athlete_opt.search`) and the result (:mod:`~athlete_opt.route.plan`).
Cells are ``(row, col)`` with rows along world y and columns along world x; points are world
``(x, y)`` [m].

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
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, OffMap, UnknownName
from athlete_opt.route.cells import cell_features, refit_cells
from athlete_opt.route.classes import CellClass, classify
from athlete_opt.route.clearance import ClearanceLayer, keep_clear
from athlete_opt.route.corridors import FINE_RESOLUTION, Corridors
from athlete_opt.route.cost_grid import objective_grid, swept_edges, with_reward
from athlete_opt.route.cost_model import (
    RouteCostModel,
    RouteThresholds,
    corridor_multiplier,
    resolve_thresholds,
)
from athlete_opt.route.keep_out import KeepOut, discs_crossed, keep_out_masks
from athlete_opt.route.layers import fine_layers
from athlete_opt.route.plan import RoutePlan
from athlete_opt.route.polyline import corridor_points
from athlete_opt.route.sweep import sweep_corridors
from athlete_opt.search import (
    K_OF,
    NEIGHBOURS,
    Budget,
    GridGraph,
    astar_csgraph,
    astar_grid,
    at_neighbours,
    edge_path_cost,
)
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = ["AUTO_PYTHON_MAX_CELLS", "DEFAULT_CELL_SIZE", "RoutePlanner"]

FloatArray = NDArray[np.float64]

DEFAULT_CELL_SIZE = 5.0
"""Default route cell side [m]: the diameter of the nominal foot circle (2 x 2.5 m), i.e. the
robot's footprint. Terrain coarser than this is used cell for cell."""

AUTO_PYTHON_MAX_CELLS = 20_000
"""Grids with at most this many cells use the pure-Python engine under ``engine="auto"``
(below ~100 x 100 cells the compiled engine's fixed costs cancel its speed)."""

_OBJECTIVES = ("time", "distance", "energy")
_HEURISTICS = ("octile", "euclidean")
_ENGINES = ("auto", "python", "csgraph")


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
        self._thresholds = resolve_thresholds(cost_model, robot)
        self._features = cell_features(terrain, factor)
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
        self._corr: Corridors | None = None
        self._clearance: ClearanceLayer | None = None
        if res <= FINE_RESOLUTION:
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
    def _layers(self, fine: Terrain) -> dict[str, FloatArray]:
        """:func:`fine_layers` of ``fine`` with the planner's footprint and climb limit."""
        t = self._thresholds
        return fine_layers(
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
    ) -> Corridors:
        """The corridors of the edges between ``cells`` (None: all) that ``fine`` covers."""
        t = self._thresholds
        return sweep_corridors(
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
        """:func:`~athlete_opt.route.cost_model.corridor_multiplier` with this planner's model."""
        return corridor_multiplier(relief, bowl, self._thresholds, self._model)

    def _classify(self) -> NDArray[np.int8]:
        return classify(self._features, self._thresholds, self._model, self._corr)

    def _grid(self, objective: str, reward: ArrayLike | None) -> GridGraph:
        if objective not in _OBJECTIVES:
            raise UnknownName("objective", objective, _OBJECTIVES)
        if objective not in self._grids:
            cost, edges = objective_grid(
                objective,
                self._features,
                self._classes,
                self._thresholds,
                self._model,
                self._corr,
                self._cell_size,
            )
            self._grids[objective] = GridGraph(cost, self._cell_size, edges)
        base = self._grids[objective]
        if reward is None:
            return base
        return with_reward(base, reward, self._cell_size, self._corr)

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
        cells = [
            (int(rr[i, j]), int(cc[i, j]), centres[i, j])
            for i, j in zip(*np.nonzero(touch), strict=True)
            if (int(rr[i, j]), int(cc[i, j])) not in kept
        ]
        feats, mask, updated = refit_cells(
            self._features, self._observed, observed, cells, h, n_side, self._model.min_known
        )
        out = copy.copy(self)
        out._features = feats
        out._observed = mask
        if res <= FINE_RESOLUTION and updated.any():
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
            old = Corridors.empty(self.shape) if self._corr is None else self._corr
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

    def _swept_edges(self) -> NDArray[np.bool_]:
        """Directed edges ``(rows, cols, 8)`` priced by their swept corridor (not the cell rule)."""
        return swept_edges(self._corr, self._classes)

    def _keep_out_masks(self, discs: Sequence[Sequence[float]]) -> list[KeepOut]:
        """What each keep-out disc ``(x, y, radius)`` closes (see :meth:`plan`'s ``keep_out``)."""
        if len(discs) == 0:
            return []
        return keep_out_masks(
            discs,
            self._terrain,
            self._cell_centres(),
            self._swept_edges(),
            self._corr,
            self._cell_size,
            self._cell_of,
        )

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
                        hit, n_free = discs_crossed(free, discs, cells[k], cells[k + 1], search)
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
