"""Route planner: A* over a coarse cost grid, the robot modelled as one point.

The route planner is the top layer of the planning stack (paper, "Route Planner"): it reads
low-resolution ("satellite") elevation, divides it into cells about the robot's size and gives
each cell a cost per metre: the expected time to cross it by default. Cells the robot can roll
across are cheap, cells that will need stepping are about an order of magnitude dearer, and
cells that are too steep, too rough or hold rises too high to climb are excluded (``inf``).

:class:`RoutePlanner` is a :class:`~athlete_opt.route.route_map.RouteMap` (the terrain cut
into route cells, priced, refined by the cameras) that plans on it: an A* search per leg
(:mod:`athlete_opt.search`) on the objective's edge costs, with the map's edge cells, keep-out
discs (:mod:`~athlete_opt.route.keep_out`) and an impassable start cell handled here, and the
route's points drawn along the swept corridors (:mod:`~athlete_opt.route.polyline`) and kept
off the obstacles seen (:mod:`~athlete_opt.route.clearance`). Cells are ``(row, col)`` with
rows along world y and columns along world x; points are world ``(x, y)`` [m].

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

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.route.classes import CellClass
from athlete_opt.route.clearance import keep_clear
from athlete_opt.route.keep_out import KeepOut, discs_crossed, keep_out_masks
from athlete_opt.route.plan import RoutePlan
from athlete_opt.route.polyline import corridor_points
from athlete_opt.route.route_map import DEFAULT_CELL_SIZE, RouteMap, check_point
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

__all__ = ["AUTO_PYTHON_MAX_CELLS", "DEFAULT_CELL_SIZE", "RoutePlanner"]

FloatArray = NDArray[np.float64]

AUTO_PYTHON_MAX_CELLS = 20_000
"""Grids with at most this many cells use the pure-Python engine under ``engine="auto"``
(below ~100 x 100 cells the compiled engine's fixed costs cancel its speed)."""

_HEURISTICS = ("octile", "euclidean")
_ENGINES = ("auto", "python", "csgraph")


def _check_search(
    heuristic: str, engine: str, max_expansions: int | None, time_limit: float | None
) -> None:
    """Check :meth:`RoutePlanner.plan`'s search settings (see there).

    Raises:
        UnknownName: unknown ``heuristic`` or ``engine``.
        InvalidInput: ``max_expansions`` not a positive integer or ``time_limit`` not a
            positive number of seconds.
    """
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
        raise InvalidInput(f"time_limit must be a positive number of seconds, got {time_limit!r}")


class RoutePlanner(RouteMap):
    """A* route planner over a coarse cost grid (the robot as one point).

    Args:
        terrain: elevation map; satellite-resolution or finer.
        cell_size: route cell side [m]. Default :data:`DEFAULT_CELL_SIZE` (5 m, the robot's
            footprint) when the terrain is finer, the terrain's own resolution when it is
            coarser. The cell is a whole number of terrain cells: ``factor = round(cell_size /
            resolution)``, and :attr:`cell_size` reports the value used.
        cost_model: :class:`~athlete_opt.route.RouteCostModel`; default ``RouteCostModel()``.
        robot: the robot the thresholds come from; None uses the shipped robot's geometry
            constants (no model is loaded).
        edge_margin: cells whose centre is closer than this [m] to the map's edge are
            impassable (the feet would leave the map); default the robot's footprint radius
            (nominal foot radius + wheel radius, 2.75 m for the shipped robot). The start and
            goal cells are exempt.

    The map (grid, features, classes, corridors, costs, :meth:`refine`, :meth:`optimistic`)
    is :class:`~athlete_opt.route.route_map.RouteMap`'s; :meth:`plan` is this class's.

    Raises:
        InvalidInput: ``cell_size`` smaller than the terrain resolution or not finite, a bad
            ``cost_model``, or a grid with fewer than 2 cells.
    """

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
        start = check_point(start_xy, "start_xy")
        goal = check_point(goal_xy, "goal_xy")
        try:
            wps = [check_point(w, f"waypoint {i}") for i, w in enumerate(waypoints)]
        except TypeError:
            raise InvalidInput("waypoints must be a sequence of points (x, y) [m]") from None
        _check_search(heuristic, engine, max_expansions, time_limit)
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

        blocked = self._blocked_point(names, points, cells, inside, discs, grid)
        if blocked is not None:
            return result(Status.NO_PATH, **blocked)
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
        return result(
            Status.OK,
            cells=path_cells,
            xy=self._route_points(path_cells, start, goal),
            cost=float(sum(seg_costs)),
            segment_costs=seg_costs,
            nodes_expanded=expanded,
            message=f"route of {len(path_cells)} cells, cost {sum(seg_costs):.6g}",
        )

    def _blocked_point(
        self,
        names: list[str],
        points: list[FloatArray],
        cells: list[tuple[int, int]],
        inside: list[bool],
        discs: list[KeepOut],
        grid: GridGraph,
    ) -> dict[str, Any] | None:
        """Why the first of ``points`` (start, waypoints, goal) that cannot be routed cannot.

        A point inside a keep-out disc (or in a cell one closes), or in a cell impassable on
        ``grid``: the :class:`RoutePlan` fields ``blocked``, ``message`` (and
        ``blocking_discs``) of that ``NO_PATH``; None when every point can be routed.
        """
        for name, p, c, held in zip(names, points, cells, inside, strict=True):
            if held:
                holding = tuple(i for i, m in enumerate(discs) if m.holds(p, bool(m.cells[c])))
                return {
                    "blocked": name,
                    "blocking_discs": holding,
                    "message": (
                        f"{name} ({p[0]:.4g}, {p[1]:.4g}) m lies inside a keep-out disc (or a "
                        f"cell {c} one closes); remove that disc or move the point"
                    ),
                }
            if not np.isfinite(grid.cost[c]):
                why = CellClass(int(self._classes[c])).name.lower()
                return {
                    "blocked": name,
                    "message": (
                        f"{name} ({p[0]:.4g}, {p[1]:.4g}) m lies in cell {c}, which is "
                        f"{why} (slope {math.degrees(self._features['slope'][c]):.1f} deg, "
                        f"relief {self._features['relief'][c]:.3g} m); move it to a passable cell"
                    ),
                }
        return None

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
        shared cell, else halfway between their ends there. Without corridors the points are
        the cell centres. The first and last points are ``start`` and ``goal``. Where the
        cameras have seen obstacles, stretches closer than the footprint's half width (and
        half the corridor margin) to one are moved off it by at most half a cell, within the
        part of the map the footprint fits in (:func:`~athlete_opt.route.clearance.keep_clear`).
        """
        centres = self.cell_center(np.array(cells)).reshape(-1, 2)
        xy = corridor_points(self._corr, cells, centres, start, goal, self._cell_size)
        if self._clearance is not None:
            need = self.footprint_radius + 0.5 * self._model.corridor_margin
            x0, x1, y0, y1 = self._terrain.bounds
            em = self.edge_margin
            box = (x0 + em, x1 - em, y0 + em, y1 - em)
            xy = keep_clear(xy, self._clearance, need, 0.5 * self._cell_size, box)
        return xy
