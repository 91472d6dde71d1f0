"""Swept route corridors: which route edges the robot's footprint fits through, at what price.

On fine terrain (camera maps, :data:`_FINE_RESOLUTION` or finer) the route planner prices each
edge between two neighbouring cells by the ground the robot's footprint covers on its way from
one to the other, not by the two cells' whole-cell classes. Passability is a property of the
robot's free space, not of a straight line:

* **Free space.** ``F`` is the set of terrain samples where the footprint (radius ``R``) plus
  half the corridor margin fits: the distance from the sample's centre to the nearest
  obstacle sample's centre (the top of a rise a leg cannot climb) is at least
  ``R + margin / 2 - 0.15 res``. The tolerance sits in the digitization window measured on
  ridges at 0.1 m (random angles, offsets and thicknesses): the widest connection through a
  gap of width ``g`` keeps between ``g / 2 - 0.5 res`` (oblique faces: the 8-connected path
  zigzags about the gap's middle) and ``g / 2 + 0.7 res`` (faces along a diagonal of the
  samples) from the rock samples' centres, so at 0.1 m a gap of 6.1 m is free for the shipped
  robot (5.5 m wide plus its 0.5 m margin) and one of 5.8 m is not.
* **The cell's part of it.** Within the cell's window (the cell grown by half a cell on every
  side) ``F`` is labelled into 8-connected components (:func:`scipy.ndimage.label`); the
  component holding most of the cell's own samples is the cell's *representative* part ``F_c``
  (ties: the first in raster order). A route through the cell is a route through ``F_c``: a
  cell whose free samples fall into two parts with no connection nearby (a thin wall through
  it) is entered and left through the same part, so a route never slips through a wall by
  entering a cell on one side and leaving it on the other.
* **Straight corridors.** For lateral offsets ``s`` within half a cell, the footprint swept
  along the segment between the two cell centres shifted by ``s`` is passable when every point
  of it is in ``F`` and both ends lie in the cells' representative parts; its ``relief`` is the
  largest local rise within ``R`` of the line and its ``bowl`` the deepest footprint-scale
  depression along it. The offset with the cheapest price is kept; among those the one with
  the most room (up to a metre beyond the half width: the middle of a gap), then the smallest
  ``|s|``.
* **Bent corridors.** An edge no straight corridor crosses (a gap oblique to every edge
  direction, or one the cells' centres miss) is passable when the two cells' representative
  parts are connected in ``F`` within the union of the two cells' windows. Its price is that of
  the connection with the cheapest worst sample (a minimax path, found exactly by bisection over
  the window's sample prices, each step one labelling); its ``relief`` and ``bowl`` are the
  largest along that connection's path, and the path (shortened by line-of-sight pulls that
  stay in ``F`` at no worse price) is what the route polyline follows; its length over the
  cell centres' distance (``stretch``, >= 1) multiplies the edge's cost.
* **Edges to cells swept apart.** An edge priced by the cell rule (its two cells were never
  covered by one fine map together) never leaves or enters a swept cell through a side its
  representative part does not reach: the robot is somewhere in that part, so a wall or a
  gap too narrow for it along that side closes the side, while a cell whose centre the
  footprint does not fit (the mouth of a gap off the grid) stays open toward its free side.
  Between two cells swept apart, the two parts must also meet along the shared side (their
  extents along it overlap, within half a cell's quarter): a wall crossing the side between
  them closes it (:meth:`_Corridors.cell_rule_closed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.terrain import Terrain

__all__ = ["corridor_points"]

FloatArray = NDArray[np.float64]

_RISE_RADIUS = 0.5
"""Half-side [m] of the window over which a terrain sample's local rise is measured (about a
wheel diameter: what one step of a leg has to climb)."""

_FINE_RESOLUTION = 0.25
"""Terrain at this resolution [m] or finer (and cells of 3 samples or more) is swept: edge
costs come from the footprint's corridor rather than the cells' classes."""

# the 4 undirected edge directions (d_row, d_col); direction k and its reverse share k's data
_HALF_DIRS = ((0, 1), (1, 0), (1, 1), (1, -1))
_DIR_OF = {(dr, dc): k for k, (dr, dc) in enumerate(_HALF_DIRS)} | {
    (-dr, -dc): k for k, (dr, dc) in enumerate(_HALF_DIRS)
}

_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connected labelling


@dataclass
class _Corridors:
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
    :data:`athlete_opt.search.NEIGHBOURS`): 1 where the cell's representative free part
    reaches the side of the cell facing that neighbour (its outer quarter cell; for a diagonal
    the corner square of half a cell, see :func:`_exits`), 0 where it does not, -1 not
    swept. An edge priced by the cell rule (a neighbour the fine map does not cover with it)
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
        from athlete_opt.search import K_OF, NEIGHBOURS, at_neighbours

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
    def empty(cls, shape: tuple[int, int]) -> _Corridors:
        """No corridor known on a ``(rows, cols)`` grid."""
        full = (*shape, 4)
        return cls(
            relief=np.full(full, np.inf),
            bowl=np.zeros(full),
            offset=np.zeros(full),
            known=np.zeros(full, dtype=bool),
        )

    def merged(self, new: _Corridors) -> _Corridors:
        """These corridors with ``new``'s wherever ``new`` knows them."""
        k = new.known
        paths = {e: p for e, p in self.paths.items() if not k[e]}
        paths.update(new.paths)
        return _Corridors(
            relief=np.where(k, new.relief, self.relief),
            bowl=np.where(k, new.bowl, self.bowl),
            offset=np.where(k, new.offset, self.offset),
            known=k | self.known,
            paths=paths,
            stretch=np.where(k, new.stretch, self.stretch),
            exits=np.where(new.exits >= 0, new.exits, self.exits),
            spans=np.where((new.exits >= 0)[..., None], new.spans, self.spans),
        )


def _fine_layers(
    terrain: Terrain, footprint: float, obstacle: float, roll_tan: float
) -> dict[str, FloatArray]:
    """Per terrain sample: distance to the nearest obstacle, footprint relief and bowl depth.

    * ``rise``: the largest ``|z_q - z_p| - (|q - p| - res) tan(roll_slope)`` over the samples
      ``q`` within ``_RISE_RADIUS`` of ``p`` along the 8 grid directions (a slope rises about
      nothing, a ledge its height);
    * ``obstacle``: the top of a rise a leg cannot climb, ``z_p - z_q - (|q - p| - res)
      tan(roll_slope) > obstacle`` for such a ``q`` (the climb limit less the step margin): the
      rock itself, not the ground at its foot; ``clear`` is the distance [m] from each sample's
      centre to the nearest obstacle sample's centre (inf without any); the layer
      ``obstacle`` holds the obstacles' outline (their samples with a neighbour that is not
      one), which is as near to any point outside as the whole obstacle and, unlike it, gives
      a point inside a thick rock a direction out (:func:`keep_clear`);
    * ``relief``: the largest ``rise`` within ``footprint`` (square window);
    * ``bowl`` [m]: the mean height over the square of side ``4 footprint`` minus that over
      the square of side ``2 footprint`` around the sample: exactly 0 on any plane (the linear
      terms cancel in centred windows), ``D R^2 / (2 r^2)`` at the bottom of a paraboloid bowl
      of depth ``D`` and radius ``r >= R``, negative on a rock. A bowl is ground the footprint
      sits in (all six feet work to get out), a rock is ground one foot steps over.
    """
    from scipy.ndimage import (
        binary_erosion,
        distance_transform_edt,
        maximum_filter,
        uniform_filter,
    )

    z = np.asarray(terrain.elevation, dtype=float)
    known = np.isfinite(z)
    res = terrain.resolution
    # rise: the largest height difference to a sample within the window, less what a wheel
    # rolls up over that distance (a slope is not a rise; a ledge or a rock is)
    n = max(1, int(round(_RISE_RADIUS / res)))
    zn = np.where(known, z, np.nan)
    rows, cols = z.shape
    top = np.zeros(z.shape)  # how far the sample stands above one within the window
    low = np.zeros(z.shape)  # how far it stands below one
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        for q in range(1, n + 1):
            sr, sc = q * dr, q * dc
            if sr >= rows or abs(sc) >= cols:
                continue
            # the pairs (p, p + q (dr, dc)) as two overlapping views
            pr, qr = slice(0, rows - sr), slice(sr, rows)
            pc, qc = (
                (slice(0, cols - sc), slice(sc, cols))
                if sc >= 0
                else (
                    slice(-sc, cols),
                    slice(0, cols + sc),
                )
            )
            # (the first sample spacing is the face of a ledge on the grid, not a slope)
            allow = (q - 1) * res * math.hypot(dr, dc) * roll_tan
            e = zn[pr, pc] - zn[qr, qc]
            up, down = e - allow, -e - allow
            np.fmax(top[pr, pc], up, out=top[pr, pc])
            np.fmax(low[pr, pc], down, out=low[pr, pc])
            np.fmax(top[qr, qc], down, out=top[qr, qc])
            np.fmax(low[qr, qc], up, out=low[qr, qc])
    rise = np.maximum(top, low)
    obst = top > obstacle
    clear = distance_transform_edt(~obst) * res if obst.any() else np.full(z.shape, np.inf)
    # the obstacles' outline: the same distances from outside, and a direction from inside
    outline = obst & ~binary_erosion(obst, structure=_EIGHT, border_value=1)
    kf = max(1, 2 * int(round(footprint / res)) + 1)
    relief = maximum_filter(rise, size=kf, mode="nearest")
    w = known.astype(float)
    zf = np.where(known, z, 0.0)

    def box_mean(size: int) -> FloatArray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return uniform_filter(zf, size, mode="nearest") / uniform_filter(
                w, size, mode="nearest"
            )

    with np.errstate(invalid="ignore"):
        bowl = np.nan_to_num(box_mean(2 * kf - 1) - box_mean(kf), nan=0.0)
    return {"clear": clear, "relief": relief, "bowl": bowl, "obstacle": outline, "known": known}


# ---------------------------------------------------------------------------------------------
# the grid's cells on the fine map
# ---------------------------------------------------------------------------------------------


@dataclass
class _CellWindows:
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


def _cell_windows(
    free: NDArray[np.bool_],
    terrain: Terrain,
    origin: tuple[float, float],
    cell_size: float,
    cells: NDArray[np.bool_],
) -> _CellWindows:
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
    win = _CellWindows(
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
        lab, _ = label(free[r0:r1, c0:c1], structure=_EIGHT)
        core = lab[sr.start - r0 : sr.stop - r0, sc.start - c0 : sc.stop - c0]
        counts = np.bincount(core.ravel())
        counts[0] = 0
        k = int(np.argmax(counts))  # the first of the largest: raster order
        win.rep[sr, sc] = core == k
        win.has[r, c] = True
    return win


def _exits(
    win: _CellWindows, cells: NDArray[np.bool_], terrain: Terrain, need: float
) -> tuple[NDArray[np.int8], FloatArray]:
    """Per cell of ``cells`` (in raster order) and direction: its free part reaches that side.

    Returns ``(n, 8)`` of 0/1 and ``(n, 8, 2)`` extents [m] along the side (see
    :attr:`_Corridors.exits` and :attr:`_Corridors.spans`); the side is the core's outer
    quarter cell (at least one sample) toward the neighbour, for a diagonal the corner square
    of half a cell, at most ``need / sqrt(2)`` (``need``: the free space's clearance [m]):
    two free parts in the two corner squares at a corner are then within ``2 need`` of each
    other, so no rock lies between them.
    """
    from athlete_opt.search import NEIGHBOURS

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


# ---------------------------------------------------------------------------------------------
# bent corridors
# ---------------------------------------------------------------------------------------------


def _grid_path(mask: NDArray[np.bool_], src: int, dst: int) -> NDArray[np.intp] | None:
    """Shortest 8-connected path of flat indices from ``src`` to ``dst`` through ``mask``."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    rows, cols = mask.shape
    idx = np.flatnonzero(mask.ravel())
    node = np.full(mask.size, -1, dtype=np.intp)
    node[idx] = np.arange(idx.size)
    rr, cc = np.divmod(idx, cols)
    src_l, dst_l, w_l = [], [], []
    for dr, dc, w in ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2)), (1, -1, math.sqrt(2))):
        r2, c2 = rr + dr, cc + dc
        ok = (r2 < rows) & (c2 >= 0) & (c2 < cols)
        j = np.full(idx.size, -1, dtype=np.intp)
        j[ok] = node[r2[ok] * cols + c2[ok]]
        ok &= j >= 0
        src_l.append(np.arange(idx.size)[ok])
        dst_l.append(j[ok])
        w_l.append(np.full(int(ok.sum()), w))
    s, d, w = np.concatenate(src_l), np.concatenate(dst_l), np.concatenate(w_l)
    g = csr_matrix((w, (s, d)), shape=(idx.size, idx.size))
    a, b = int(node[src]), int(node[dst])
    dist, pred = dijkstra(g, directed=False, indices=a, return_predecessors=True)
    if not np.isfinite(dist[b]):
        return None
    out = [b]
    while out[-1] != a:
        out.append(int(pred[out[-1]]))
    return idx[np.array(out[::-1], dtype=np.intp)]


def _pull(path: NDArray[np.intp], mask: NDArray[np.bool_]) -> list[int]:
    """Indices into ``path`` (flat indices of ``mask``) of a shortcut polyline inside ``mask``.

    From each kept point the next is the farthest one found (by doubling, then bisection) whose
    straight segment stays on ``mask``'s samples (sampled every half sample).
    """
    cols = mask.shape[1]
    pr, pc = np.divmod(path, cols)

    def visible(i: int, j: int) -> bool:
        n = 2 * max(abs(int(pr[j] - pr[i])), abs(int(pc[j] - pc[i]))) + 1
        t = np.linspace(0.0, 1.0, n)
        r = np.rint(pr[i] + t * (pr[j] - pr[i])).astype(np.intp)
        c = np.rint(pc[i] + t * (pc[j] - pc[i])).astype(np.intp)
        return bool(mask[r, c].all())

    keep = [0]
    last = len(path) - 1
    i = 0
    while i < last:
        good, step = i + 1, 2
        while i + step <= last and visible(i, i + step):
            good, step = i + step, 2 * step
        bad = min(i + step, last + 1)
        while bad - good > 1:  # bisect between a visible and a hidden (or past-the-end) point
            mid = (good + bad) // 2
            if visible(i, mid):
                good = mid
            else:
                bad = mid
        keep.append(good)
        i = good
    return keep


def _bent(
    r: int,
    c: int,
    r2: int,
    c2: int,
    win: _CellWindows,
    free: NDArray[np.bool_],
    cost: FloatArray,
) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]] | None:
    """The minimax connection of two cells' representative parts through ``free``.

    Returns the path (sample rows, cols) and the window-sized mask it was pulled in (with the
    window's offset folded into the rows/cols), or None when ``free`` does not connect them.
    """
    from scipy.ndimage import label

    a = win.window(r, c)
    b = win.window(r2, c2)
    r0, r1, c0, c1 = min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])
    union = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    union[a[0] - r0 : a[1] - r0, a[2] - c0 : a[3] - c0] = True
    union[b[0] - r0 : b[1] - r0, b[2] - c0 : b[3] - c0] = True
    sub = free[r0:r1, c0:c1] & union
    rep = win.rep[r0:r1, c0:c1]
    in_a = np.zeros_like(sub)
    in_b = np.zeros_like(sub)
    for cell, mark in (((r, c), in_a), ((r2, c2), in_b)):
        sr, sc = win.core(*cell)
        mark[sr.start - r0 : sr.stop - r0, sc.start - c0 : sc.stop - c0] = True
    in_a &= rep
    in_b &= rep

    def joined(mask: NDArray[np.bool_]) -> tuple[NDArray[np.int32], NDArray[np.int32]] | None:
        lab, _ = label(mask, structure=_EIGHT)
        la, lb = np.unique(lab[in_a & mask]), np.unique(lab[in_b & mask])
        common = np.intersect1d(la[la > 0], lb[lb > 0])
        return (lab, common) if common.size else None

    first = joined(sub)
    if first is None:
        return None
    lab, common = first
    price = cost[r0:r1, c0:c1]
    levels = np.unique(price[np.isin(lab, common)])
    lo, hi = 0, levels.size - 1  # joined at levels[hi]: every sample of the components
    best = first
    while lo < hi:
        mid = (lo + hi) // 2
        got = joined(sub & (price <= levels[mid]))
        if got is None:
            lo = mid + 1
        else:
            hi, best = mid, got
    level = levels[hi]
    lab, common = best
    comp = np.isin(lab, common[:1])  # one connecting component (the first label)
    # from the part of each cell nearest its centre
    ends = []
    for (rr, cc), mark in (((r, c), in_a), ((r2, c2), in_b)):
        sr, sc = win.core(rr, cc)
        mr, mc = np.nonzero(mark & comp)
        dr = mr + r0 - 0.5 * (sr.start + sr.stop - 1)
        dc = mc + c0 - 0.5 * (sc.start + sc.stop - 1)
        k = int(np.lexsort((mc, mr, dr * dr + dc * dc))[0])
        ends.append(int(mr[k] * comp.shape[1] + mc[k]))
    mask = comp & (price <= level)
    path = _grid_path(mask, ends[0], ends[1])
    if path is None:  # cannot happen: both ends are in one component of the mask
        return None
    keep = _pull(path, mask)
    pr, pc = np.divmod(path, comp.shape[1])
    return pr + r0, pc + c0, np.array(keep, dtype=np.intp)


# ---------------------------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------------------------


def _corridors(
    terrain: Terrain,
    origin: tuple[float, float],
    cell_size: float,
    shape: tuple[int, int],
    footprint: float,
    margin: float,
    obstacle: float,
    roll_slope: float,
    price: Any,
    cells: NDArray[np.bool_] | None = None,
    layers: dict[str, FloatArray] | None = None,
) -> _Corridors:
    """Sweep the footprint along every edge whose two cells lie on ``terrain`` (see above).

    Args:
        terrain: the fine map (resolution a third of a cell or finer).
        origin, cell_size, shape: the route grid.
        footprint: the robot's footprint radius ``R`` [m].
        margin: lateral clearance kept beyond the footprint on either side, in total [m].
        obstacle: rise [m] a leg cannot climb.
        roll_slope: slope [rad] a wheel rolls up (not a rise).
        price: ``price(relief, bowl) -> cost multiplier`` (``inf`` for none), to rank offsets
            and connections.
        cells: only edges between these cells (None: all).
        layers: :func:`_fine_layers` of ``terrain`` if already computed.
    """
    if layers is None:
        layers = _fine_layers(terrain, footprint, obstacle, math.tan(roll_slope))
    res = terrain.resolution
    tx0, ty0 = terrain.origin
    nrow, ncol = layers["clear"].shape
    rows, cols = shape
    out = _Corridors.empty(shape)
    x0, x1, y0, y1 = terrain.bounds
    rr, cc = np.indices(shape)
    cx = origin[0] + cc * cell_size
    cy = origin[1] + rr * cell_size
    h = 0.5 * cell_size
    inside = (cx - h >= x0 - 0.5 * res) & (cx + h <= x1 + 0.5 * res)
    inside &= (cy - h >= y0 - 0.5 * res) & (cy + h <= y1 + 0.5 * res)
    if cells is not None:
        inside &= cells
    spacing = max(res, cell_size / 24.0)
    n_off = int(math.floor(h / spacing + 1e-9))
    offs = np.arange(-n_off, n_off + 1) * spacing
    offs = offs[np.argsort(np.abs(offs), kind="stable")]  # the smallest |s| wins ties
    half_width = footprint + 0.5 * margin
    need = half_width - 0.15 * res  # the digitization tolerance (module docstring)
    clear, relief, bowl = layers["clear"], layers["relief"], layers["bowl"]
    free = clear >= need
    win = _cell_windows(free, terrain, origin, cell_size, inside)
    rep = win.rep
    out.exits[inside], out.spans[inside] = _exits(win, inside, terrain, need)
    bent: list[tuple[int, int, int, int, int]] = []
    for k, (dr, dc) in enumerate(_HALF_DIRS):
        r2, c2 = rr + dr, cc + dc
        ok = inside & (r2 >= 0) & (r2 < rows) & (c2 >= 0) & (c2 < cols)
        ok[ok] &= inside[r2[ok], c2[ok]]
        er, ec = np.nonzero(ok)
        if er.size == 0:
            continue
        out.known[er, ec, k] = True
        length = cell_size * math.hypot(dr, dc)
        n_t = max(2, int(math.ceil(length / spacing)) + 1)
        t = np.linspace(0.0, 1.0, n_t)
        ux, uy = dc / math.hypot(dr, dc), dr / math.hypot(dr, dc)
        nx, ny = -uy, ux  # left normal
        for a in range(0, er.size, 256):
            sl = slice(a, min(er.size, a + 256))
            ax = cx[er[sl], ec[sl]][:, None, None]
            ay = cy[er[sl], ec[sl]][:, None, None]
            px = ax + t[None, None, :] * (dc * cell_size) + offs[None, :, None] * nx
            py = ay + t[None, None, :] * (dr * cell_size) + offs[None, :, None] * ny
            ic = np.clip(np.rint((px - tx0) / res).astype(np.intp), 0, ncol - 1)
            ir = np.clip(np.rint((py - ty0) / res).astype(np.intp), 0, nrow - 1)
            room = clear[ir, ic].min(axis=2)
            # in free space all along, from one cell's representative part to the other's
            blocked = (room < need) | ~(rep[ir[..., 0], ic[..., 0]] & rep[ir[..., -1], ic[..., -1]])
            rel = np.where(blocked, np.inf, relief[ir, ic].max(axis=2))
            bw = bowl[ir, ic].max(axis=2)
            mult = np.where(blocked, np.inf, price(rel, bw))
            # the cheapest offsets, then the most room (up to a metre beyond the half width:
            # the middle of a gap, not its side), then the first: the smallest |s|
            cheapest = mult <= mult.min(axis=1, keepdims=True) * (1.0 + 1e-9)
            room = np.where(cheapest, np.minimum(room, half_width + 1.0), -np.inf)
            best = np.argmax(room, axis=1)
            idx = np.arange(best.size)
            out.relief[er[sl], ec[sl], k] = rel[idx, best]
            out.bowl[er[sl], ec[sl], k] = np.where(np.isfinite(rel[idx, best]), bw[idx, best], 0.0)
            out.offset[er[sl], ec[sl], k] = offs[best]
        # no straight corridor between two cells with free parts: look for a bent one
        closed = ok & ~np.isfinite(out.relief[..., k]) & win.has
        closed[closed] &= win.has[r2[closed], c2[closed]]
        bent.extend(
            (int(i), int(j), k, int(i) + dr, int(j) + dc)
            for i, j in zip(*np.nonzero(closed), strict=True)
        )
    if bent:
        cost = np.where(free, price(relief, bowl), np.inf)
        for r, c, k, r2_, c2_ in bent:
            got = _bent(r, c, r2_, c2_, win, free, cost)
            if got is None:
                continue
            pr, pc, keep = got
            out.relief[r, c, k] = float(relief[pr, pc].max())
            out.bowl[r, c, k] = float(bowl[pr, pc].max())
            line = np.stack([tx0 + pc[keep] * res, ty0 + pr[keep] * res], axis=1)
            out.paths[(r, c, k)] = line
            run = float(np.hypot(*np.diff(line, axis=0).T).sum())
            out.stretch[r, c, k] = max(1.0, run / (cell_size * math.hypot(*_HALF_DIRS[k])))
    return out


def corridor_points(
    corr: _Corridors | None,
    cells: list[tuple[int, int]],
    centres: FloatArray,
    start: FloatArray,
    goal: FloatArray,
    cell_size: float,
) -> FloatArray:
    """The route polyline ``(n, 2)`` [m]: each edge along its own swept corridor.

    A straight corridor offset from the cell centres' line (a gap off the grid) runs along its
    centre line, the line the footprint was swept along; a bent corridor along its pulled path
    through the free space. Two consecutive straight corridors meet where their centre lines
    cross, if that is inside their shared cell, else halfway between their ends there; a bent
    corridor is joined to its neighbours end to end (:func:`keep_clear` then keeps the joints
    off obstacles). Without corridors the points are the cell centres. The first and last
    points are ``start`` and ``goal``.

    Args:
        corr: the planner's corridors (None: none).
        cells: the route's cells ``(row, col)``, 8-neighbours in order.
        centres: their centres ``(n, 2)`` [m].
        start, goal: the route's end points [m].
        cell_size: the route cell side [m].
    """
    if len(cells) < 2:
        return np.stack([start, goal])
    lines: list[FloatArray | None] = []  # bent paths, oriented along the route
    shifts = np.zeros((len(cells) - 1, 2))
    for i, ((r0, c0), (r1, c1)) in enumerate(zip(cells[:-1], cells[1:], strict=True)):
        lines.append(None)
        if corr is None:
            continue
        dr, dc = r1 - r0, c1 - c0
        k = _DIR_OF[(dr, dc)]
        hr, hc = _HALF_DIRS[k]
        forward = (dr, dc) == (hr, hc)
        r, cc = (r0, c0) if forward else (r1, c1)
        if not corr.known[r, cc, k]:
            continue
        path = corr.paths.get((r, cc, k))
        if path is not None:
            lines[-1] = path if forward else path[::-1]
            continue
        norm = math.hypot(hr, hc)
        shifts[i] = np.array([-hr / norm, hc / norm]) * float(corr.offset[r, cc, k])
    pts = [start]
    h = 0.5 * cell_size
    for i in range(1, len(cells)):
        before, after = lines[i - 1], lines[i] if i < len(cells) - 1 else None
        if before is not None:  # the bent corridor's inner points (its ends are joints)
            pts.extend(before[1:-1])
        if i == len(cells) - 1:
            break
        centre = centres[i]
        if before is not None or after is not None:
            end = before[-1] if before is not None else centre + shifts[i - 1]
            begin = after[0] if after is not None else centre + shifts[i]
            pts.append(end)
            if not np.allclose(begin, end):
                pts.append(begin)
            continue
        end, begin = centre + shifts[i - 1], centre + shifts[i]
        u, w = centre - centres[i - 1], centres[i + 1] - centre
        cross = float(u[0] * w[1] - u[1] * w[0])
        joint = 0.5 * (end + begin)
        if abs(cross) > 1e-9:
            d = begin - end
            x = end + u * float(d[0] * w[1] - d[1] * w[0]) / cross
            if np.abs(x - centre).max() <= h:
                joint = x
        pts.append(joint)
    pts.append(goal)
    return np.array(pts, dtype=float)
