"""Keep-out discs on the route grid: which cells and edges a disc closes, and which discs block.

A keep-out disc ``(x, y, radius)`` [m] is where a lower planner found the way blocked. On the
cell rule it closes every cell whose centre lies in it (and the cell holding its centre) and
the edges into and out of them; an edge priced by its swept corridor is closed when the
corridor's centre line (a bent corridor: its path) passes within the radius of the disc's
centre, so a gap as wide as the robot stays open past a disc beside it. Arrays are over the
route grid: cells ``(rows, cols)``, directed edges ``(rows, cols, 8)`` in the order of
:data:`athlete_opt.search.NEIGHBOURS` (rows = y).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.route.corridors import HALF_DIRS, Corridors, directed
from athlete_opt.search import K_OF, Budget, GridGraph, at_neighbours
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["KeepOut", "corridor_segments", "discs_crossed", "keep_out_masks", "polyline_distance"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class KeepOut:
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


def keep_out_masks(
    discs: Sequence[Sequence[float]],
    terrain: Terrain,
    centres: FloatArray,
    swept: NDArray[np.bool_],
    corr: Corridors | None,
    cell_size: float,
    cell_of: Callable[[FloatArray, str], tuple[int, int]],
) -> list[KeepOut]:
    """What each keep-out disc ``(x, y, radius)`` closes.

    See the ``keep_out`` of :meth:`~athlete_opt.route.RoutePlanner.plan`.

    Args:
        discs: the discs [m].
        terrain: the route map's terrain (a disc centre on it closes its own cell).
        centres: world ``(x, y)`` [m] of every cell centre ``(rows, cols, 2)``.
        swept: the directed edges priced by their swept corridor
            (:func:`~athlete_opt.route.cost_grid.swept_edges`).
        corr: the swept corridors (None: none).
        cell_size: route cell side [m].
        cell_of: the route cell of a point on the map.

    Raises:
        InvalidInput: a disc is not ``(x, y, radius)`` with finite numbers and a radius >= 0.
    """
    if len(discs) == 0:
        return []
    try:
        d = np.asarray(discs, dtype=float).reshape(-1, 3)
    except (TypeError, ValueError):
        raise InvalidInput("keep_out must be a sequence of (x, y, radius) [m]") from None
    if not np.all(np.isfinite(d)) or np.any(d[:, 2] < 0):
        raise InvalidInput("keep_out discs need finite centres and radii >= 0 [m]")
    swept_cell = swept.any(axis=2)
    seg_a, seg_b = corridor_segments(corr, centres, cell_size)
    out = []
    for x, y, r in d:
        by_cell = np.hypot(centres[..., 0] - x, centres[..., 1] - y) <= r
        if terrain.contains((x, y)):
            by_cell[cell_of(np.array([x, y]), "keep_out")] = True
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
            for key, line in corr.paths.items():
                dist[key] = polyline_distance(line, p)
            edges |= swept & directed(dist <= r, False)
        out.append(KeepOut(by_cell & ~swept_cell, edges, (float(x), float(y), float(r))))
    return out


def corridor_segments(
    corr: Corridors | None, centres: FloatArray, cell_size: float
) -> tuple[FloatArray, FloatArray] | tuple[None, None]:
    """Each undirected edge's swept centre line ``(rows, cols, 4, 2)``: its two ends [m]."""
    if corr is None:
        return None, None
    a = np.empty((*centres.shape[:2], 4, 2))
    b = np.empty((*centres.shape[:2], 4, 2))
    for k, (dr, dc) in enumerate(HALF_DIRS):
        norm = math.hypot(dr, dc)
        shift = np.array([-dr / norm, dc / norm])[None, None, :] * corr.offset[..., k, None]
        a[:, :, k] = centres + shift
        b[:, :, k] = a[:, :, k] + cell_size * np.array([dc, dr], dtype=float)
    return a, b


def discs_crossed(
    free: GridGraph,
    discs: list[KeepOut],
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
    hit = tuple(i for i, m in enumerate(discs) if (m.cells & on).any() or (m.edges & used).any())
    return hit, n_exp


def polyline_distance(line: FloatArray, p: FloatArray) -> float:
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
