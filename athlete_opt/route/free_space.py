"""The route cells on a fine map: their samples, windows and representative free parts.

A route cell covers a block of fine-terrain samples (its *core*); its *window* is the core
grown by half a cell on every side. Within the window the robot's free space (samples where
the footprint and its margin fit) is labelled into 8-connected parts, and the part holding
most of the core's samples is the cell's representative part (see
:mod:`athlete_opt.route.sweep`). :func:`cell_exits` says which sides of the cell that part
reaches. Sample indices are the fine terrain's (rows = y); extents are world metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from athlete_opt.route.corridors import EIGHT
from athlete_opt.search import NEIGHBOURS
from athlete_opt.terrain import Terrain

__all__ = ["CellWindows", "cell_exits", "cell_windows"]

FloatArray = NDArray[np.float64]


@dataclass
class CellWindows:
    """The route cells on a fine map: their samples, windows and representative free parts."""

    lo_r: NDArray[np.intp]  # per route row: first sample row of the cell (its core)
    hi_r: NDArray[np.intp]  # per route row: one past the last
    lo_c: NDArray[np.intp]
    hi_c: NDArray[np.intp]
    band: int  # window = core grown by this many samples on every side
    nrow: int
    ncol: int
    rep: NDArray[np.bool_]  # per sample: in its cell's representative free part
    has: NDArray[np.bool_]  # per cell: has a representative part

    def window(self, r: int, c: int) -> tuple[int, int, int, int]:
        """Sample rows ``[r0, r1)`` and columns ``[c0, c1)`` of cell ``(r, c)``'s window."""
        b = self.band
        return (
            max(0, int(self.lo_r[r]) - b),
            min(self.nrow, int(self.hi_r[r]) + b),
            max(0, int(self.lo_c[c]) - b),
            min(self.ncol, int(self.hi_c[c]) + b),
        )

    def core(self, r: int, c: int) -> tuple[slice, slice]:
        """The samples of cell ``(r, c)`` itself."""
        return slice(int(self.lo_r[r]), int(self.hi_r[r])), slice(
            int(self.lo_c[c]), int(self.hi_c[c])
        )


def cell_windows(
    free: NDArray[np.bool_],
    terrain: Terrain,
    origin: tuple[float, float],
    cell_size: float,
    cells: NDArray[np.bool_],
) -> CellWindows:
    """Each of ``cells``' representative free part (see the module docstring)."""
    from scipy.ndimage import label

    res = terrain.resolution
    tx0, ty0 = terrain.origin
    nrow, ncol = free.shape
    rows, cols = cells.shape
    h = 0.5 * cell_size
    cx = origin[0] + np.arange(cols) * cell_size
    cy = origin[1] + np.arange(rows) * cell_size

    def bounds(centre: FloatArray, t0: float, n: int) -> tuple[NDArray[np.intp], ...]:
        lo = np.ceil((centre - h - t0) / res - 1e-9).astype(np.intp)
        hi = np.ceil((centre + h - t0) / res - 1e-9).astype(np.intp)
        return np.clip(lo, 0, n), np.clip(hi, 0, n)

    lo_c, hi_c = bounds(cx, tx0, ncol)
    lo_r, hi_r = bounds(cy, ty0, nrow)
    band = max(1, int(round(h / res)))
    win = CellWindows(
        lo_r,
        hi_r,
        lo_c,
        hi_c,
        band,
        nrow,
        ncol,
        np.zeros(free.shape, dtype=bool),
        np.zeros(cells.shape, dtype=bool),
    )
    for r, c in zip(*np.nonzero(cells), strict=True):
        r0, r1, c0, c1 = win.window(r, c)
        sr, sc = win.core(r, c)
        if not free[sr, sc].any():
            continue
        lab, _ = label(free[r0:r1, c0:c1], structure=EIGHT)
        core = lab[sr.start - r0 : sr.stop - r0, sc.start - c0 : sc.stop - c0]
        counts = np.bincount(core.ravel())
        counts[0] = 0
        k = int(np.argmax(counts))  # the first of the largest: raster order
        win.rep[sr, sc] = core == k
        win.has[r, c] = True
    return win


def cell_exits(
    win: CellWindows, cells: NDArray[np.bool_], terrain: Terrain, need: float
) -> tuple[NDArray[np.int8], FloatArray]:
    """Per cell of ``cells`` (in raster order) and direction: its free part reaches that side.

    Returns ``(n, 8)`` of 0/1 and ``(n, 8, 2)`` extents [m] along the side (see
    :attr:`~athlete_opt.route.corridors.Corridors.exits` and
    :attr:`~athlete_opt.route.corridors.Corridors.spans`); the side is the core's outer quarter cell
    (at least one sample) toward the neighbour, for a diagonal the corner square of half a cell, at
    most ``need / sqrt(2)`` (``need``: the free space's clearance [m]): two free parts in the two
    corner squares at a corner are then within ``2 need`` of each other, so no rock lies between
    them.
    """
    res = terrain.resolution
    corner = max(1, int(math.floor(need / (math.sqrt(2.0) * res))))
    tx0, ty0 = terrain.origin
    exits, spans = [], []
    for r, c in zip(*np.nonzero(cells), strict=True):
        sr, sc = win.core(r, c)
        core = win.rep[sr, sc]
        n_r, n_c = core.shape
        row = np.zeros(8, dtype=np.int8)
        span = np.full((8, 2), np.nan)
        if core.size and win.has[r, c]:
            for k, (dr, dc, _) in enumerate(NEIGHBOURS):
                diag = dr != 0 and dc != 0
                qr = max(1, min(n_r // 2, corner) if diag else n_r // 4)
                qc = max(1, min(n_c // 2, corner) if diag else n_c // 4)
                rs = slice(n_r - qr, n_r) if dr > 0 else slice(0, qr) if dr < 0 else slice(None)
                cs = slice(n_c - qc, n_c) if dc > 0 else slice(0, qc) if dc < 0 else slice(None)
                band = core[rs, cs]
                row[k] = bool(band.any())
                if row[k] and not diag:
                    if dr != 0:  # north or south side: the extent along x
                        at = np.flatnonzero(band.any(axis=0)) + sc.start
                        span[k] = tx0 + res * at[[0, -1]]
                    else:
                        at = np.flatnonzero(band.any(axis=1)) + sr.start
                        span[k] = ty0 + res * at[[0, -1]]
        exits.append(row)
        spans.append(span)
    return np.array(exits, dtype=np.int8).reshape(-1, 8), np.array(spans).reshape(-1, 8, 2)
