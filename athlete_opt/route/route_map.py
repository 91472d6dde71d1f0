"""The route map: the terrain cut into route cells, priced, and refined by what the cameras see.

:class:`RouteMap` holds everything the route search reads
(:class:`~athlete_opt.route.RoutePlanner` is a route map that plans): the grid (cells
``(row, col)``, rows along world y, columns along world x, cell centres from
:attr:`RouteMap.origin` every :attr:`RouteMap.cell_size` metres), each cell's features
(:mod:`~athlete_opt.route.cells`) and class (:mod:`~athlete_opt.route.classes`), on fine
terrain the footprint's swept corridors (:mod:`~athlete_opt.route.sweep`) and the clearance
layer (:mod:`~athlete_opt.route.clearance`), and per objective the cost grid and the directed
edge costs (:mod:`~athlete_opt.route.cost_grid`), computed on first use.

Map updates: :meth:`RouteMap.refine` takes a finer map of part of the area (a camera terrain)
and returns a map (a planner) on the same grid whose covered cells (at least ``min_known`` of
them known) are recomputed from the fine samples by the plane fit
(:func:`~athlete_opt.route.cells.refit_cells`) and, on fine terrain, whose corridors between
them are swept on it; refinements accumulate. The executive refines its route map with every
camera terrain, so the route stops trusting the satellite where the robot has looked.
:meth:`RouteMap.optimistic` opens the unseen cells a coarse map closes by relief alone.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, OffMap, UnknownName
from athlete_opt.route.cells import cell_features, refit_cells
from athlete_opt.route.classes import CellClass, classify
from athlete_opt.route.clearance import ClearanceLayer
from athlete_opt.route.corridors import FINE_RESOLUTION, Corridors
from athlete_opt.route.cost_grid import objective_grid, swept_edges, with_reward
from athlete_opt.route.cost_model import (
    RouteCostModel,
    RouteThresholds,
    corridor_multiplier,
    resolve_thresholds,
)
from athlete_opt.route.layers import fine_layers
from athlete_opt.route.sweep import sweep_corridors
from athlete_opt.search import GridGraph, edge_path_cost
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = ["DEFAULT_CELL_SIZE", "RouteMap", "check_point"]

FloatArray = NDArray[np.float64]

DEFAULT_CELL_SIZE = 5.0
"""Default route cell side [m]: the diameter of the nominal foot circle (2 x 2.5 m), i.e. the
robot's footprint. Terrain coarser than this is used cell for cell."""


_OBJECTIVES = ("time", "distance", "energy")


def check_point(xy: ArrayLike, name: str) -> FloatArray:
    """``xy`` as a finite point ``(2,)`` [m].

    Raises:
        InvalidInput: ``xy`` is not a finite point ``(x, y)`` (the message names it ``name``).
    """
    try:
        p = np.asarray(xy, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a point (x, y) [m], got {xy!r}") from None
    if p.shape != (2,):
        raise InvalidInput(f"{name} must be a point (x, y) [m], got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput(f"{name} must be finite, got {tuple(p.tolist())}")
    return p


class RouteMap:
    """The route grid of a terrain with its features, classes, corridors and costs.

    Built by :class:`~athlete_opt.route.RoutePlanner`, whose arguments it takes (see there);
    :meth:`refine` and :meth:`optimistic` return a new map of the same class and grid.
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
        """The :func:`~athlete_opt.route.layers.fine_layers` of ``fine`` (footprint, climb)."""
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
    def refine(self, observed: Terrain, keep: Sequence[ArrayLike] = ()) -> Self:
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
            A new map of this one's class (a :class:`~athlete_opt.route.RoutePlanner`); this
            one is unchanged. :attr:`observed_mask` says which cells have been refined.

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
        kept = {self._cell_of(check_point(k, "keep"), "keep") for k in keep}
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

    def optimistic(self) -> Self:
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
            A new map of this one's class (this one is unchanged), or this map itself when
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

    def cell_of(self, xy: ArrayLike) -> tuple[int, int]:
        """Route cell ``(row, col)`` containing the point ``xy`` [m].

        Raises:
            OffMap: the point is outside the terrain map.
            InvalidInput: ``xy`` is not a finite point.
        """
        p = check_point(xy, "xy")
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

    def __repr__(self) -> str:
        rows, cols = self.shape
        counts = np.bincount(self._classes.ravel(), minlength=4)
        return (
            f"{type(self).__name__}({rows} x {cols} cells of {self._cell_size:g} m, "
            f"roll {counts[0]}, step {counts[1]}, impassable {counts[2]}, unknown {counts[3]})"
        )
