"""Bent corridors: the cheapest connection of two cells' free parts where no straight one fits.

An edge that no straight corridor crosses (a gap oblique to every edge direction, or one the
cells' centres miss) is passable when the two cells' representative free parts are connected
in the free space within the union of their windows (:mod:`athlete_opt.route.sweep`). The
connection with the cheapest worst sample (a minimax path, exact by bisection over the
samples' prices) is found, and shortened by line-of-sight pulls. Indices are fine-terrain
samples (rows = y).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from athlete_opt.route.corridors import EIGHT
from athlete_opt.route.free_space import CellWindows

__all__ = ["bent_corridor"]

FloatArray = NDArray[np.float64]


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


def bent_corridor(
    r: int,
    c: int,
    r2: int,
    c2: int,
    win: CellWindows,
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
        lab, _ = label(mask, structure=EIGHT)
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
