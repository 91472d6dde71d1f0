"""The route planner's result: :class:`RoutePlan` (cells, world polyline [m], cost, status)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.search import edge_path_cost
from athlete_opt.status import Status

__all__ = ["RoutePlan", "cell_rule_path_cost"]

FloatArray = NDArray[np.float64]

_SQRT2 = math.sqrt(2.0)


@dataclass
class RoutePlan:
    """Result of :meth:`~athlete_opt.route.RoutePlanner.plan`.

    Attributes:
        status: ``OK``, ``NO_PATH`` (start, goal or a waypoint impassable or disconnected; see
            ``blocked``), ``NODE_LIMIT`` or ``TIMEOUT``.
        cells: ``[(row, col), ...]`` from the start cell to the goal cell, through the
            waypoints' cells in order (empty unless ``OK``).
        xy: ``(n, 2)`` polyline [m] from the exact start to the exact goal point: the cells'
            centres, or on fine terrain each edge's swept corridor (its centre line, joined
            where consecutive ones cross); stretches closer than the footprint's half width to
            an obstacle seen on fine terrain are moved off it (at most half a cell; see
            :mod:`athlete_opt.route.clearance`), so it may hold more points than ``cells``.
        cost: sum of the edge costs ``|c_a - c_b| (cost[a] + cost[b]) / 2`` along ``cells`` in
            the objective's units (s, m or kJ); ``inf`` unless ``OK``.
        segment_costs: cost of each leg (start -> waypoint 0 -> ... -> goal).
        nodes_expanded: nodes taken off the open list (``python``) or settled by the last
            bounded Dijkstra run (``csgraph``), summed over the legs.
        solve_time: wall time of :meth:`~athlete_opt.route.RoutePlanner.plan` [s].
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
        return cell_rule_path_cost(self.cost_grid, cells, self.cell_size)

    @property
    def length(self) -> float:
        """Length [m] of the polyline ``xy``."""
        if len(self.xy) < 2:
            return 0.0
        return float(np.sum(np.hypot(*np.diff(self.xy, axis=0).T)))


def cell_rule_path_cost(
    cost: FloatArray, cells: Sequence[tuple[int, int]], cell_size: float
) -> float:
    """Cost of a cell path by the cell rule: ``|c_a - c_b| (cost[a] + cost[b]) / 2`` per edge.

    Raises:
        InvalidInput: two consecutive cells are not 8-neighbours.
    """
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:], strict=True):
        dr, dc = abs(r1 - r0), abs(c1 - c0)
        if max(dr, dc) != 1:
            raise InvalidInput(f"cells {(r0, c0)} and {(r1, c1)} are not 8-neighbours")
        d = cell_size * (_SQRT2 if dr and dc else 1.0)
        total += d * (0.5 * float(cost[r0, c0]) + 0.5 * float(cost[r1, c1]))
    return total
