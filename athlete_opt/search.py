"""A* engines shared by the route and chassis planners.

* Grid engines (the route planner's): an 8-connected grid of directed edge costs
  (:class:`GridGraph`), searched by :func:`astar_grid` (heapq A* with flat integer indices on
  a grid padded with an ``inf`` border) or :func:`astar_csgraph` (A* as Dijkstra on reduced
  costs ``w'(a, b) = w(a, b) - h(a) + h(b) >= 0``, the classical equivalence for a consistent
  ``h``, solved by :func:`scipy.sparse.csgraph.dijkstra` with a distance limit). The
  heuristic is the octile (or Euclidean) centre distance times the cheapest edge cost per
  metre: admissible and consistent.
* :func:`astar_lazy`: A* over integer states whose successors (and their costs) are computed
  on demand by a callback (the chassis planner's lattice, whose primitive costs are computed
  in tiles only where the search goes).

Budgets count expansions (:class:`Budget`); a wall-clock limit only when asked.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.status import Status

__all__ = [
    "NEIGHBOURS",
    "Budget",
    "GridGraph",
    "LazyResult",
    "astar_csgraph",
    "astar_grid",
    "astar_lazy",
    "at_neighbours",
    "cell_edges",
    "edge_path_cost",
]

FloatArray = NDArray[np.float64]

_SQRT2 = math.sqrt(2.0)
_CHUNK = 32_768
# the 8 neighbour offsets (d_row, d_col) and their length in cells
NEIGHBOURS = (
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (1, 1, _SQRT2),
    (1, -1, _SQRT2),
    (-1, 1, _SQRT2),
    (-1, -1, _SQRT2),
)
"""The 8 neighbour offsets ``(d_row, d_col)`` and their length in cells (E, W, N, S, NE, NW,
SE, SW; rows = y)."""


def at_neighbours(a: np.ndarray, fill: Any) -> np.ndarray:
    """``(rows, cols, 8)``: the value of ``a`` at neighbour ``NEIGHBOURS[k]`` (``fill`` off it)."""
    rows, cols = a.shape
    pad = np.full((rows + 2, cols + 2), fill, dtype=a.dtype)
    pad[1:-1, 1:-1] = a
    return np.stack(
        [pad[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols] for dr, dc, _ in NEIGHBOURS], axis=-1
    )


def cell_edges(cost: FloatArray, cell_size: float) -> FloatArray:
    """Edge costs ``(rows, cols, 8)`` of the cell rule ``|c_a - c_b| (cost[a] + cost[b]) / 2``.

    Neighbour ``k`` is ``NEIGHBOURS[k]``; edges leaving the grid are ``inf``.
    """
    rows, cols = cost.shape
    pad = np.full((rows + 2, cols + 2), np.inf)
    pad[1:-1, 1:-1] = cost
    out = np.empty((rows, cols, 8))
    for k, (dr, dc, d) in enumerate(NEIGHBOURS):
        nb = pad[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        out[..., k] = d * cell_size * 0.5 * (cost + nb)
    return out


class GridGraph:
    """One cost grid prepared for both engines (lazily).

    ``cost`` is the per-metre cell cost (what plots and messages show); ``edges`` ``(rows,
    cols, 8)`` the cost of each directed edge to neighbour ``NEIGHBOURS[k]`` (default the
    cell rule of :func:`cell_edges`), which is what the search adds up.
    """

    def __init__(self, cost: FloatArray, cell_size: float, edges: FloatArray | None = None) -> None:
        self.cost = cost
        self.rows, self.cols = cost.shape
        self.width = self.cols + 2  # padded with an inf border
        self.cell_size = cell_size
        self.edges = cell_edges(cost, cell_size) if edges is None else edges
        lengths = np.array([d for _, _, d in NEIGHBOURS]) * cell_size
        per_m = self.edges / lengths
        finite = per_m[np.isfinite(per_m)]
        self.cmin = float(finite.min()) if finite.size else math.inf
        self._ecost: list[float] | None = None
        self._padded_edges: FloatArray | None = None
        self._struct: tuple[np.ndarray, np.ndarray] | None = None

    def pindex(self, rc: tuple[int, int]) -> int:
        """Padded flat index of cell ``(row, col)``."""
        return (rc[0] + 1) * self.width + rc[1] + 1

    def unpindex(self, p: int) -> tuple[int, int]:
        """Cell ``(row, col)`` of a padded flat index."""
        r, c = divmod(p, self.width)
        return (r - 1, c - 1)

    @property
    def padded_edges(self) -> FloatArray:
        """``(N, 8)`` edge costs over the padded grid (``inf`` on and into the border)."""
        if self._padded_edges is None:
            pad = np.full((self.rows + 2, self.width, 8), np.inf)
            pad[1:-1, 1:-1] = self.edges
            self._padded_edges = pad.reshape(-1, 8)
        return self._padded_edges

    @property
    def size(self) -> int:
        """Number of padded states."""
        return (self.rows + 2) * self.width

    @property
    def ecost(self) -> list[float]:
        """:attr:`padded_edges` flattened to a list (the pure-Python engine's lookups)."""
        if self._ecost is None:
            self._ecost = self.padded_edges.ravel().tolist()
        return self._ecost

    @property
    def struct(self) -> tuple[np.ndarray, np.ndarray]:
        """Neighbour table ``(N, 8)`` int32 and the reduced-cost buffer ``(N, 8)``.

        The table is clipped at the border (those edges are ``inf`` anyway); the buffer is
        reused by every plan.
        """
        if self._struct is None:
            n = self.size
            offs = np.array([dr * self.width + dc for dr, dc, _ in NEIGHBOURS], dtype=np.int32)
            nb = np.arange(n, dtype=np.int32)[:, None] + offs[None, :]
            edge = self.width + 1  # only the first and last rows can leave [0, n)
            np.clip(nb[:edge], 0, n - 1, out=nb[:edge])
            np.clip(nb[-edge:], 0, n - 1, out=nb[-edge:])
            self._struct = (nb, np.empty((n, 8)))
        return self._struct

    def heuristic_array(self, goal: int, heuristic: str) -> FloatArray:
        """``h`` [cost units] over the padded grid for goal padded index ``goal``."""
        gr, gc = divmod(goal, self.width)
        dr = np.abs(np.arange(self.rows + 2, dtype=float) - gr)[:, None]
        dc = np.abs(np.arange(self.width, dtype=float) - gc)[None, :]
        if heuristic == "octile":
            d = (dr + dc) + (_SQRT2 - 2.0) * np.minimum(dr, dc)
        else:
            d = np.hypot(dr, dc)
        return (d * (self.cmin * self.cell_size)).ravel()


class Budget:
    """Expansion and time limits shared by the legs of one plan."""

    def __init__(self, max_expansions: int | None, time_limit: float | None) -> None:
        self.left = math.inf if max_expansions is None else int(max_expansions)
        self.deadline = math.inf if time_limit is None else time.perf_counter() + time_limit


def astar_grid(
    grid: GridGraph, start: int, goal: int, heuristic: str, budget: Budget, weight: float = 1.0
) -> tuple[list[int] | None, int, Status]:
    """Pure-Python A*; returns (padded path or None, expansions, status).

    ``weight > 1`` inflates the heuristic (weighted A*: a valid, possibly suboptimal path, used
    for the upper bound of the compiled engine); closed nodes are never re-opened.
    """
    cs = grid.cell_size
    width = grid.width
    ecost = grid.ecost
    neighbours = tuple((dr * width + dc, k) for k, (dr, dc, _) in enumerate(NEIGHBOURS))
    n = grid.size
    inf = math.inf
    g = [inf] * n
    closed = bytearray(n)
    parent: dict[int, int] = {}
    gr, gc = divmod(goal, width)
    scale = grid.cmin * cs * weight
    octile = heuristic == "octile"
    k2 = (_SQRT2 - 2.0) * scale
    hypot = math.hypot
    push, pop = heapq.heappush, heapq.heappop
    g[start] = 0.0
    heap: list[tuple[float, int]] = [(0.0, start)]
    expanded = 0
    left = budget.left
    deadline = budget.deadline
    while heap:
        _, u = pop(heap)
        if closed[u]:
            continue
        closed[u] = 1
        expanded += 1
        if u == goal:
            break
        if expanded > left:
            budget.left = 0
            return None, expanded, Status.NODE_LIMIT
        if not expanded & 1023 and time.perf_counter() > deadline:
            return None, expanded, Status.TIMEOUT
        gu = g[u]
        base = 8 * u
        for off, k in neighbours:
            v = u + off
            # closed nodes already hold their optimal g (consistent h): the test below fails
            ng = gu + ecost[base + k]
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                r, c = divmod(v, width)
                dr = r - gr if r > gr else gr - r
                dc = c - gc if c > gc else gc - c
                if octile:
                    h = scale * (dr + dc) + k2 * (dr if dr < dc else dc)
                else:
                    h = scale * hypot(dr, dc)
                push(heap, (ng + h, v))
    else:
        budget.left -= expanded
        return None, expanded, Status.NO_PATH
    budget.left -= expanded
    path = [goal]
    while path[-1] != start:
        path.append(parent[path[-1]])
    path.reverse()
    return path, expanded, Status.OK


def astar_csgraph(
    grid: GridGraph, start: int, goal: int, heuristic: str, budget: Budget
) -> tuple[list[int] | None, int, Status]:
    """A* as Dijkstra on reduced costs ``w - h(u) + h(v)``, compiled (scipy).

    A weighted A* (``weight = 1.5``, a few thousand expansions on open terrain) first gives a
    path of cost ``UB >= C*``; one bounded Dijkstra with ``limit = UB - h(start)`` then
    settles exactly the nodes with ``g + h <= UB``, which contain every optimal path. If the
    weighted search runs out of its share of the budget, the limit doubles from a small value
    until the goal is settled (disconnection: no finite edge leaves the settled set).
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n = grid.size
    share = Budget(None, None)
    share.left = min(budget.left, max(20_000, n // 20))
    share.deadline = budget.deadline
    ub_path, expanded, status = astar_grid(grid, start, goal, heuristic, share, weight=1.5)
    if status is Status.TIMEOUT:
        return None, expanded, status
    if status is Status.NO_PATH:  # exhausted the start's component: disconnected
        budget.left -= expanded
        return None, expanded, status
    nb, red = grid.struct
    h = grid.heuristic_array(goal, heuristic)
    cs = grid.cell_size
    w = grid.padded_edges
    # reduced costs w(u, v) - h(u) + h(v); inf where there is no edge
    for a in range(0, n, _CHUNK):
        b = min(n, a + _CHUNK)
        red[a:b] = w[a:b] - h[a:b, None] + h[nb[a:b]]
    np.maximum(red, 0.0, out=red)  # rounding: reduced costs are >= 0 in exact arithmetic
    indptr = np.arange(0, 8 * n + 1, 8, dtype=np.int32)
    graph = csr_matrix((red.ravel(), nb.ravel(), indptr), shape=(n, n))
    if ub_path is not None:
        ub = padded_path_cost(grid, ub_path)
        limit = (ub - h[start]) * (1.0 + 1e-9) + 1e-9 * ub
    else:
        limit = max(0.05 * h[start], grid.cmin * cs, 1e-9)
    while True:
        if time.perf_counter() > budget.deadline:
            return None, expanded, Status.TIMEOUT
        dist, pred = dijkstra(
            graph, directed=True, indices=start, limit=limit, return_predecessors=True
        )
        settled = np.isfinite(dist)
        n_settled = int(np.count_nonzero(settled))
        if settled[goal]:
            break
        if expanded + n_settled > budget.left:
            budget.left = 0
            return None, expanded + n_settled, Status.NODE_LIMIT
        rows = np.flatnonzero(settled)
        if not bool((np.isfinite(red[rows]) & ~settled[nb[rows]]).any()):
            budget.left -= expanded + n_settled
            return None, expanded + n_settled, Status.NO_PATH
        limit *= 2.0
    expanded += n_settled
    budget.left -= expanded
    path = [goal]
    while path[-1] != start:
        path.append(int(pred[path[-1]]))
    path.reverse()
    return path, expanded, Status.OK


def padded_path_cost(grid: GridGraph, path: list[int]) -> float:
    return edge_path_cost(grid.edges, [grid.unpindex(p) for p in path])


# ---------------------------------------------------------------------------------------------

K_OF = {(dr, dc): k for k, (dr, dc, _) in enumerate(NEIGHBOURS)}


def edge_path_cost(edges: FloatArray, cells: Sequence[tuple[int, int]]) -> float:
    """Sum of the directed edge costs ``edges[a][k(a -> b)]`` along a cell path."""
    total = 0.0
    for (r0, c0), (r1, c1) in zip(cells[:-1], cells[1:], strict=True):
        k = K_OF.get((r1 - r0, c1 - c0))
        if k is None:
            raise InvalidInput(f"cells {(r0, c0)} and {(r1, c1)} are not 8-neighbours")
        total += float(edges[r0, c0, k])
    return total


@dataclass
class LazyResult:
    """Result of :func:`astar_lazy`.

    Attributes:
        goal: the goal state reached, or -1.
        status: ``OK``, ``NO_PATH``, ``NODE_LIMIT`` or ``TIMEOUT``.
        expansions: states taken off the open list.
        parent: state -> the state it was reached from.
        tag: state -> the tag of the edge it was reached by.
        best: ``(h, g, state)`` of the expanded state with the smallest ``h`` (then ``g``).
    """

    goal: int
    status: Status
    expansions: int
    parent: dict[int, int] = field(default_factory=dict)
    tag: dict[int, Any] = field(default_factory=dict)
    best: tuple[float, float, int] = (math.inf, 0.0, -1)

    def path(self, state: int) -> list[int]:
        """States from the start to ``state``."""
        chain = [state]
        while chain[-1] in self.parent:
            chain.append(self.parent[chain[-1]])
        chain.reverse()
        return chain


def astar_lazy(
    start: int,
    h_start: float,
    successors: Callable[[int], Iterable[tuple[int, float, float, Any]]],
    is_goal: Callable[[int], bool],
    n_states: int,
    budget: Budget,
) -> LazyResult:
    """A* over states ``0 .. n_states - 1`` whose out-edges come from ``successors(u)``.

    ``successors(u)`` yields ``(v, cost, h_v, tag)`` (``cost >= 0``, ``h`` consistent); the
    open list is ordered by ``g + h``, then ``h``. Closed states are never re-opened.
    """
    inf = math.inf
    g = [inf] * n_states
    closed = bytearray(n_states)
    res = LazyResult(goal=-1, status=Status.NO_PATH, expansions=0)
    parent, tag = res.parent, res.tag
    g[start] = 0.0
    heap: list[tuple[float, float, int]] = [(h_start, h_start, start)]
    push, pop = heapq.heappush, heapq.heappop
    expanded = 0
    left, deadline = budget.left, budget.deadline
    best = (h_start, 0.0, start)
    while heap:
        _, hu, u = pop(heap)
        if closed[u]:
            continue
        closed[u] = 1
        expanded += 1
        if is_goal(u):
            res.goal, res.status = u, Status.OK
            break
        gu = g[u]
        if hu < best[0] or (hu == best[0] and gu < best[1]):
            best = (hu, gu, u)
        if expanded > left:
            res.status = Status.NODE_LIMIT
            break
        if not expanded & 127 and time.perf_counter() > deadline:
            res.status = Status.TIMEOUT
            break
        for v, c, hv, t in successors(u):
            ng = gu + c
            if ng < g[v]:
                g[v] = ng
                parent[v] = u
                tag[v] = t
                push(heap, (ng + hv, hv, v))
    res.expansions = expanded
    res.best = best
    budget.left -= expanded
    return res
