"""Swept corridors as data: per route edge, what the robot's footprint sweeps between two cells.

:class:`Corridors` holds, for every undirected edge of the route grid (``(rows, cols, 4)``:
edge ``(r, c, k)`` joins cell ``(r, c)`` to ``(r + dr_k, c + dc_k)`` for the directions
:data:`HALF_DIRS`, rows = y), the swept corridor's relief and bowl [m], its lateral offset
[m], whether it was swept, the bent corridors' world polylines [m] and their stretch, and per
cell and direction whether the cell's free part reaches that side. :func:`directed` spreads
per-undirected-edge data over the 8 directed edges of :data:`athlete_opt.search.NEIGHBOURS`.
How the corridors are swept is :mod:`athlete_opt.route.sweep`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.search import K_OF, NEIGHBOURS, at_neighbours

__all__ = ["DIR_OF", "EIGHT", "FINE_RESOLUTION", "HALF_DIRS", "Corridors", "directed"]

FloatArray = NDArray[np.float64]

FINE_RESOLUTION = 0.25
"""Terrain at this resolution [m] or finer (and cells of 3 samples or more) is swept: edge
costs come from the footprint's corridor rather than the cells' classes."""

# the 4 undirected edge directions (d_row, d_col); direction k and its reverse share k's data
HALF_DIRS = ((0, 1), (1, 0), (1, 1), (1, -1))
DIR_OF = {(dr, dc): k for k, (dr, dc) in enumerate(HALF_DIRS)} | {
    (-dr, -dc): k for k, (dr, dc) in enumerate(HALF_DIRS)
}

EIGHT = np.ones((3, 3), dtype=bool)  # 8-connected labelling


@dataclass
class Corridors:
    """Per undirected edge ``(rows, cols, 4)``: what the footprint sweeps from cell to cell.

    Edge ``(r, c, k)`` joins cell ``(r, c)`` to ``(r + dr_k, c + dc_k)`` (see the module
    docstring for the straight and the bent corridors).
    """

    relief: FloatArray  # [m], inf: blocked
    bowl: FloatArray  # [m]
    offset: FloatArray  # [m], along the edge's left normal (straight corridors)
    known: NDArray[np.bool_]  # computed (both cells inside the fine map)
    paths: dict[tuple[int, int, int], FloatArray] = field(default_factory=dict)
    """Bent corridors: world ``(n, 2)`` [m] polyline from cell ``(r, c)`` to its neighbour."""
    stretch: FloatArray | None = None
    """Per edge: its corridor's length over the cell centres' distance, >= 1 (1: straight)."""
    exits: NDArray[np.int8] | None = None
    """Per cell and direction ``(rows, cols, 8)`` (the order of
    :data:`athlete_opt.search.NEIGHBOURS`): 1 where the cell's representative free part reaches the
    side of the cell facing that neighbour (its outer quarter cell; for a diagonal the corner square
    of half a cell, see :func:`~athlete_opt.route.free_space.cell_exits`), 0 where it does not, -1
    not swept. An edge priced by the cell rule (a neighbour the fine map does not cover with it)
    never leaves or enters a swept cell through a side its free part does not reach."""

    spans: FloatArray | None = None
    """Per cell and direction ``(rows, cols, 8, 2)``: for a side (not a corner) its free part
    reaches, the extent [m] along that side (world x for the cell's north and south sides,
    world y for east and west) of the samples it holds there; NaN elsewhere."""

    def __post_init__(self) -> None:
        if self.stretch is None:
            self.stretch = np.ones(self.relief.shape)
        if self.exits is None:
            self.exits = np.full((*self.relief.shape[:2], 8), -1, dtype=np.int8)
        if self.spans is None:
            self.spans = np.full((*self.relief.shape[:2], 8, 2), np.nan)

    def cell_rule_closed(self, tol: float) -> NDArray[np.bool_]:
        """Directed edges ``(rows, cols, 8)`` the cell rule must not use (the module docstring).

        Edge ``(r, c, k)`` is closed when cell ``(r, c)``'s free part does not reach its side
        toward neighbour ``k``, when the neighbour's does not reach its side back, or when
        both were swept (apart) and their free parts' extents along the shared side miss each
        other by more than ``tol`` [m] (their free parts do not touch across it: a wall
        between them).
        """
        walled = self.exits == 0
        closed = walled.copy()
        for k, (dr, dc, _) in enumerate(NEIGHBOURS):
            back = K_OF[(-dr, -dc)]
            closed[..., k] |= at_neighbours(walled[..., back], False)[..., k]
            if dr != 0 and dc != 0:
                continue
            lo = np.stack([at_neighbours(self.spans[..., back, j], np.nan)[..., k] for j in (0, 1)])
            mine = self.spans[..., k, :]
            with np.errstate(invalid="ignore"):
                apart = (lo[0] > mine[..., 1] + tol) | (mine[..., 0] > lo[1] + tol)
            closed[..., k] |= apart
        return closed

    @classmethod
    def empty(cls, shape: tuple[int, int]) -> Corridors:
        """No corridor known on a ``(rows, cols)`` grid."""
        full = (*shape, 4)
        return cls(
            relief=np.full(full, np.inf),
            bowl=np.zeros(full),
            offset=np.zeros(full),
            known=np.zeros(full, dtype=bool),
        )

    def merged(self, new: Corridors) -> Corridors:
        """These corridors with ``new``'s wherever ``new`` knows them."""
        k = new.known
        paths = {e: p for e, p in self.paths.items() if not k[e]}
        paths.update(new.paths)
        return Corridors(
            relief=np.where(k, new.relief, self.relief),
            bowl=np.where(k, new.bowl, self.bowl),
            offset=np.where(k, new.offset, self.offset),
            known=k | self.known,
            paths=paths,
            stretch=np.where(k, new.stretch, self.stretch),
            exits=np.where(new.exits >= 0, new.exits, self.exits),
            spans=np.where((new.exits >= 0)[..., None], new.spans, self.spans),
        )


def directed(arr: FloatArray, fill: Any) -> FloatArray:
    """Per-undirected-edge ``(rows, cols, 4)`` data as per-directed-edge ``(rows, cols, 8)``."""
    rows, cols = arr.shape[:2]
    out = np.full((rows, cols, 8), fill, dtype=arr.dtype)
    for k, (dr, dc, _) in enumerate(NEIGHBOURS):
        j = DIR_OF[(dr, dc)]
        if (dr, dc) in HALF_DIRS:
            out[..., k] = arr[..., j]
        else:  # the edge is stored at the other end
            r0, r1 = max(0, -dr), rows - max(0, dr)
            c0, c1 = max(0, -dc), cols - max(0, dc)
            out[r0:r1, c0:c1, k] = arr[r0 + dr : r1 + dr, c0 + dc : c1 + dc, j]
    return out
