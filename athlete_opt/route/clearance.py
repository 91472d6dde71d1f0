"""The route's clearance layer: where the obstacles are, and route points that keep off them.

The route planner prices edges by the corridor the robot's footprint sweeps along them (on fine
terrain), but its polyline joins cells and corridors with straight segments that nobody swept:
the joint between two corridors, or an edge priced by the cell rule past the corner of an
impassable cell (a 2 m wall beside a diagonal move). The chassis goals are drawn from that
polyline, so a segment that grazes an obstacle sends the robot's footprint into it.

:class:`ClearanceLayer` holds the obstacles (rises a leg cannot climb) seen on fine terrain at
about 0.25 m over the whole route grid; :func:`keep_clear` moves the polyline's points that are
closer than the footprint's half width to an obstacle directly away from the nearest one (at
most ``cap``), which wraps the route around corners at the footprint's clearance.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["LAYER_SPACING", "ClearanceLayer", "keep_clear"]

FloatArray = NDArray[np.float64]

LAYER_SPACING = 0.25
"""Target sample spacing [m] of the clearance layer (a whole fraction of the route cell)."""


def _block_any(
    mask: NDArray[np.bool_], rows: NDArray[np.intp], cols: NDArray[np.intp], shape: tuple[int, int]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """OR of ``mask`` over the samples that fall in each layer sample; and which ones got any.

    ``rows`` / ``cols``: the layer row of each of ``mask``'s rows and the layer column of each
    of its columns (nondecreasing; out of range: dropped).
    """
    out = np.zeros(shape, dtype=bool)
    hit = np.zeros(shape, dtype=bool)
    okr = (rows >= 0) & (rows < shape[0])
    okc = (cols >= 0) & (cols < shape[1])
    if not okr.any() or not okc.any():
        return out, hit
    m = mask[np.ix_(okr, okc)]
    r, c = rows[okr], cols[okc]
    rs = np.flatnonzero(np.r_[True, np.diff(r) != 0])
    cs = np.flatnonzero(np.r_[True, np.diff(c) != 0])
    red = np.logical_or.reduceat(np.logical_or.reduceat(m, cs, axis=1), rs, axis=0)
    out[np.ix_(r[rs], c[cs])] = red
    hit[np.ix_(r[rs], c[cs])] = True
    return out, hit


class ClearanceLayer:
    """Obstacle samples over the route grid and their distance field.

    Args:
        origin: world (x, y) [m] of the centre of sample ``[0, 0]``.
        spacing: sample spacing [m].
        shape: ``(rows, cols)`` (rows = y).
    """

    def __init__(self, origin: tuple[float, float], spacing: float, shape: tuple[int, int]):
        self.origin = (float(origin[0]), float(origin[1]))
        self.spacing = float(spacing)
        self.obstacle = np.zeros(shape, dtype=bool)
        self._dist: FloatArray | None = None
        self._near: NDArray[np.intp] | None = None

    @classmethod
    def over_grid(
        cls, grid_origin: tuple[float, float], cell_size: float, grid_shape: tuple[int, int]
    ) -> ClearanceLayer:
        """A layer covering a route grid (cell centres from ``grid_origin``), all clear."""
        m = max(1, int(math.ceil(cell_size / LAYER_SPACING - 1e-9)))
        sp = cell_size / m
        x0 = grid_origin[0] - 0.5 * cell_size + 0.5 * sp
        y0 = grid_origin[1] - 0.5 * cell_size + 0.5 * sp
        return cls((x0, y0), sp, (grid_shape[0] * m, grid_shape[1] * m))

    def copy(self) -> ClearanceLayer:
        """An independent copy (the obstacle samples copied)."""
        out = ClearanceLayer(self.origin, self.spacing, self.obstacle.shape)
        out.obstacle = self.obstacle.copy()
        return out

    def update(
        self,
        obstacle: NDArray[np.bool_],
        known: NDArray[np.bool_],
        origin: tuple[float, float],
        resolution: float,
        region: NDArray[np.bool_] | None = None,
    ) -> None:
        """Overwrite the samples a map covers with what it shows.

        Args:
            obstacle: the map's obstacle samples ``(rows, cols)``.
            known: the map's known samples.
            origin: world (x, y) [m] of the map's sample ``[0, 0]``.
            resolution: the map's spacing [m].
            region: only these layer samples (None: all that the map covers).
        """
        shape = self.obstacle.shape
        ny, nx = obstacle.shape
        xs = origin[0] + np.arange(nx) * resolution
        ys = origin[1] + np.arange(ny) * resolution
        sp = self.spacing
        cols = np.floor((xs - self.origin[0]) / sp + 0.5).astype(np.intp)
        rows = np.floor((ys - self.origin[1]) / sp + 0.5).astype(np.intp)
        obs, _ = _block_any(obstacle & known, rows, cols, shape)
        seen, _ = _block_any(known, rows, cols, shape)
        if resolution > sp:  # a coarser map: its nearest sample for each layer sample
            lx = self.origin[0] + np.arange(shape[1]) * sp
            ly = self.origin[1] + np.arange(shape[0]) * sp
            ci = np.rint((lx - origin[0]) / resolution).astype(np.intp)
            ri = np.rint((ly - origin[1]) / resolution).astype(np.intp)
            okc, okr = (ci >= 0) & (ci < nx), (ri >= 0) & (ri < ny)
            sub = np.ix_(np.flatnonzero(okr), np.flatnonzero(okc))
            k = known[np.ix_(ri[okr], ci[okc])]
            obs[sub] |= obstacle[np.ix_(ri[okr], ci[okc])] & k
            seen[sub] |= k
        if region is not None:
            seen &= region
        if not seen.any():
            return
        self.obstacle = np.where(seen, obs, self.obstacle)
        self._dist = self._near = None

    def region_of_cells(self, cells: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """The layer samples inside the route cells ``cells`` (the grid's shape)."""
        m = self.obstacle.shape[0] // cells.shape[0]
        return np.kron(cells, np.ones((m, m), dtype=bool)).astype(bool)

    def _field(self) -> tuple[FloatArray, NDArray[np.intp]]:
        if self._dist is None or self._near is None:
            from scipy.ndimage import distance_transform_edt

            d, idx = distance_transform_edt(~self.obstacle, return_indices=True)
            self._dist = d * self.spacing
            self._near = idx
        return self._dist, self._near

    def nearest(self, p: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Distance [m] to the nearest obstacle and its position, for points ``(n, 2)``.

        Points off the layer get ``inf`` (nothing known there).
        """
        if not self.obstacle.any():
            return np.full(len(p), np.inf), np.zeros((len(p), 2))
        d, idx = self._field()
        sp = self.spacing
        c = np.rint((p[:, 0] - self.origin[0]) / sp).astype(np.intp)
        r = np.rint((p[:, 1] - self.origin[1]) / sp).astype(np.intp)
        rows, cols = self.obstacle.shape
        on = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        rc, cc = np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1)
        q = np.stack(
            [self.origin[0] + idx[1][rc, cc] * sp, self.origin[1] + idx[0][rc, cc] * sp], axis=1
        )
        # the sample's distance is to the obstacle sample's centre: measure from the point
        dist = np.where(on, np.hypot(*(p - q).T) - 0.5 * sp, np.inf)
        return np.maximum(dist, 0.0), q


def keep_clear(
    xy: FloatArray,
    layer: ClearanceLayer,
    need: float,
    cap: float,
    box: tuple[float, float, float, float] | None = None,
) -> FloatArray:
    """The polyline ``xy`` with its stretches closer than ``need`` to an obstacle moved off.

    Each segment is sampled at the layer spacing; a sample (not the first or last point of the
    polyline) closer than ``need`` [m] to the nearest obstacle moves straight away from it by
    the shortfall, at most ``cap`` [m], and never out of ``box`` ``(x0, x1, y0, y1)`` [m] (the
    part of the map the robot's footprint fits in), and is kept only where that made it
    clearer. Segments that keep their clearance are returned as they were, so a route in the
    open is unchanged.
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 2 or not layer.obstacle.any():
        return xy
    out = [xy[0]]
    n_pts = len(xy)
    for i in range(n_pts - 1):
        a, b = xy[i], xy[i + 1]
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / layer.spacing)))
        t = np.linspace(0.0, 1.0, n + 1)
        p = a[None, :] + t[:, None] * (b - a)[None, :]
        d, q = layer.nearest(p)
        fixed = np.zeros(len(p), dtype=bool)
        fixed[0] = i == 0
        fixed[-1] = i == n_pts - 2
        bad = (d < need) & ~fixed
        if not bad.any():
            out.append(b)
            continue
        moved = p.copy()
        for _ in range(3):  # a push may bring a sample near another obstacle: look again
            d, q = layer.nearest(moved)
            short = (d < need) & ~fixed
            if not short.any():
                break
            away = moved - q
            norm = np.hypot(*away.T)
            ok = short & (norm > 1e-9)
            u = np.where(ok[:, None], away / np.maximum(norm, 1e-9)[:, None], 0.0)
            step = np.where(ok, need - d, 0.0)
            cand = moved + u * step[:, None]
            off = np.hypot(*(cand - p).T)
            over = off > cap  # pull back onto the cap
            cand[over] = p[over] + (cand[over] - p[over]) * (cap / off[over])[:, None]
            if box is not None:  # never pushed off the part of the map the footprint fits in
                cand[:, 0] = np.clip(
                    cand[:, 0], min(box[0], p[:, 0].min()), max(box[1], p[:, 0].max())
                )
                cand[:, 1] = np.clip(
                    cand[:, 1], min(box[2], p[:, 1].min()), max(box[3], p[:, 1].max())
                )
            dc, _ = layer.nearest(cand)
            better = dc > d
            moved = np.where(better[:, None], cand, moved)
        # keep the samples that moved (and the segment's end), about 0.5 m apart
        keep = np.flatnonzero(np.hypot(*(moved - p).T) > 1e-9)
        stride = max(1, int(round(0.5 / layer.spacing)))
        keep = keep[::stride] if keep.size > 2 else keep
        for k in keep:
            if k != 0:
                out.append(moved[k])
        last = moved[-1]
        if not np.allclose(out[-1], last):
            out.append(last)
    return np.array(out)
