"""Route cell features: plane (or quadratic) fits of the terrain inside each route cell.

The route grid cuts the terrain into square cells of ``factor x factor`` terrain samples (rows
= y, cols = x, heights [m]). Per cell:

* ``slope`` [rad]: inclination of the least-squares plane ``z = a + b x + c y`` fitted to the
  heights of the cell's terrain samples, ``atan(hypot(b, c))``.
* ``relief`` [m]: peak-to-trough range of the residuals about that plane. A slope is not relief;
  a rock, a ledge or a ditch is. A step of height ``h`` crossing the cell gives a relief of
  about ``h``.

When the terrain is finer than the cell (a block of ``factor x factor`` terrain cells per route
cell, ``factor >= 3``) the plane is fitted to the block's own samples. When the terrain is
already coarse (``factor`` 1 or 2: satellite data, no sample inside the cell) a quadratic
surface is fitted to the 5 x 5 neighbourhood of block means around the cell instead: its
gradient at the centre gives the slope and the range of the residuals of the inner 3 x 3 the
relief, so the curvature of smooth hills is not mistaken for relief while cliffs and rubble
through the cell still are.

:func:`refit_cells` recomputes the features of some cells from a finer map (a camera terrain),
as :meth:`athlete_opt.route.RoutePlanner.refine` does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from athlete_opt.terrain import Terrain

__all__ = ["cell_features", "plane_fit", "quadratic_fit", "refit_cells"]

FloatArray = NDArray[np.float64]

_CHUNK = 32_768
"""Columns per chunk of the vectorised plane fits (keeps temporaries in cache)."""


def plane_fit(samples: FloatArray, xs: FloatArray, ys: FloatArray) -> tuple[FloatArray, ...]:
    """Least-squares plane per column of ``samples`` ``(k, n)`` (NaN = missing).

    ``xs, ys`` ``(k,)`` are the samples' local coordinates [m]. Returns ``(slope [rad], relief
    [m], valid)`` per column. Samples sit on axis 0 so that every reduction is an elementwise
    pass, and columns are processed in chunks so that the temporaries stay small.
    """
    n_col = samples.shape[1]
    slope = np.empty(n_col)
    relief = np.empty(n_col)
    valid = np.empty(n_col, dtype=bool)
    for a in range(0, n_col, _CHUNK):
        b = min(n_col, a + _CHUNK)
        slope[a:b], relief[a:b], valid[a:b] = _plane_fit_chunk(samples[:, a:b], xs, ys)
    return slope, relief, valid


def _plane_fit_chunk(samples: FloatArray, xs: FloatArray, ys: FloatArray) -> tuple[FloatArray, ...]:
    w = np.isfinite(samples)
    wf = w.astype(float)
    zf = np.where(w, samples, 0.0)
    n = wf.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mx = np.dot(xs, wf) / n
        my = np.dot(ys, wf) / n
        mz = zf.sum(axis=0) / n
        cxx = np.dot(xs * xs, wf) / n - mx * mx
        cyy = np.dot(ys * ys, wf) / n - my * my
        cxy = np.dot(xs * ys, wf) / n - mx * my
        cxz = np.dot(xs, zf) / n - mx * mz
        cyz = np.dot(ys, zf) / n - my * mz
        det = cxx * cyy - cxy * cxy
        scale = np.maximum(cxx * cyy, 1e-300)
        valid = (n >= 3) & (det > 1e-9 * scale)
        b = np.where(valid, (cyy * cxz - cxy * cyz) / det, 0.0)
        c = np.where(valid, (cxx * cyz - cxy * cxz) / det, 0.0)
        a = mz - b * mx - c * my
        resid = samples - (a[None, :] + xs[:, None] * b[None, :] + ys[:, None] * c[None, :])
    hi = np.where(w, resid, -np.inf).max(axis=0)
    lo = np.where(w, resid, np.inf).min(axis=0)
    relief = np.where(valid, hi - lo, np.nan)
    slope = np.where(valid, np.arctan(np.hypot(b, c)), np.nan)
    return slope, relief, valid


def quadratic_fit(z: FloatArray, cs: float) -> tuple[FloatArray, ...]:
    """Quadratic least-squares surface over each cell's 5 x 5 neighbourhood of ``z``.

    ``z = a + b x + c y + d x^2 + e x y + f y^2`` (``x, y`` [m] from the cell's centre, spacing
    ``cs``; the border is edge-replicated). Returns per cell ``(slope = atan(hypot(b, c))
    [rad], relief = residual range [m], valid)``; cells whose window has fewer than 9 known
    heights are invalid. The relief is taken over the inner 3 x 3 samples, where the smooth
    (cubic and higher) terms of a hill are small: hills are absorbed, cliffs and rubble through
    the cell are not.
    """
    nr, nc = z.shape
    loc = np.arange(-2, 3) * cs
    xs = np.tile(loc, 5)
    ys = np.repeat(loc, 5)
    v = np.stack([np.ones(25), xs, ys, xs * xs, xs * ys, ys * ys], axis=1)  # (25, 6)
    pinv = np.linalg.pinv(v)  # (6, 25)
    inner = np.array([5 * (2 + dr) + 2 + dc for dr in (-1, 0, 1) for dc in (-1, 0, 1)])
    padded = np.pad(z, 2, mode="edge")
    slope = np.empty(nr * nc)
    relief = np.empty(nr * nc)
    valid = np.empty(nr * nc, dtype=bool)
    rows_per = max(1, _CHUNK // max(nc, 1))
    for r0 in range(0, nr, rows_per):
        r1 = min(nr, r0 + rows_per)
        win = np.stack(
            [
                padded[r0 + 2 + dr : r1 + 2 + dr, 2 + dc : 2 + dc + nc]
                for dr in range(-2, 3)
                for dc in range(-2, 3)
            ]
        ).reshape(25, -1)
        out = slice(r0 * nc, r1 * nc)
        w = np.isfinite(win)
        full = w.all(axis=0)
        coef = pinv @ np.where(w, win, 0.0)
        res = win - v @ coef
        sl = np.arctan(np.hypot(coef[1], coef[2]))
        rl = res[inner].max(axis=0) - res[inner].min(axis=0)
        ok = full.copy()
        part = np.flatnonzero(~full & (w.sum(axis=0) >= 9))
        if part.size:
            wf = w[:, part].astype(float)
            zf = np.where(w[:, part], win[:, part], 0.0)
            m = np.einsum("kn,ki,kj->nij", wf, v, v)
            rhs = np.einsum("kn,ki->ni", zf, v)
            good = np.abs(np.linalg.det(m)) > 1e-9 * cs**12
            cf = np.zeros((part.size, 6))
            if good.any():
                cf[good] = np.linalg.solve(m[good], rhs[good][..., None])[..., 0]
            rp = (win[:, part] - v @ cf.T)[inner]
            wi = w[:, part][inner]
            hi = np.where(wi, rp, -np.inf).max(axis=0)
            lo = np.where(wi, rp, np.inf).min(axis=0)
            sl[part] = np.arctan(np.hypot(cf[:, 1], cf[:, 2]))
            rl[part] = hi - lo
            ok[part] = good
        slope[out] = np.where(ok, sl, np.nan)
        relief[out] = np.where(ok, rl, np.nan)
        valid[out] = ok
    return slope, relief, valid


def cell_features(terrain: Terrain, factor: int) -> dict[str, FloatArray]:
    """Per-cell features of ``terrain`` cut in ``factor x factor`` blocks.

    A trailing partial block reuses the last ``factor`` terrain rows / columns.
    """
    z = np.asarray(terrain.elevation, dtype=float)
    rows, cols = z.shape
    f = factor
    nr, nc = -(-rows // f), -(-cols // f)
    res = terrain.resolution

    # block i covers terrain rows [start_i, start_i + fr): a trailing partial block reuses the
    # last fr rows (it overlaps its neighbour) so that every block has a full set of samples
    fr, fc = min(f, rows), min(f, cols)
    ri = np.minimum(np.arange(nr) * f, rows - fr)[:, None] + np.arange(fr)[None, :]
    ci = np.minimum(np.arange(nc) * f, cols - fc)[:, None] + np.arange(fc)[None, :]

    def blocks(a: np.ndarray) -> np.ndarray:
        """``(fr * fc, nr, nc)``: each block's samples on axis 0."""
        if f == 1:
            return a[None]
        g = a[ri[:, :, None, None], ci[None, None, :, :]]  # (nr, fr, nc, fc)
        return g.transpose(1, 3, 0, 2).reshape(fr * fc, nr, nc)

    zb = blocks(z)
    known = np.isfinite(zb)
    n_known = known.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_z = np.where(n_known > 0, np.where(known, zb, 0.0).sum(axis=0) / n_known, np.nan)
    known_fraction = n_known / zb.shape[0]
    with np.errstate(invalid="ignore"):
        span = np.where(
            n_known > 0,
            np.where(known, zb, -np.inf).max(axis=0) - np.where(known, zb, np.inf).min(axis=0),
            np.nan,
        )
    min_friction = blocks(np.asarray(terrain.friction, dtype=float)).min(axis=0)
    slippery_fraction = blocks(np.asarray(terrain.slippery, dtype=bool)).mean(axis=0)

    if f >= 3:
        xs = np.tile((np.arange(fc) - 0.5 * (fc - 1)) * res, fr)  # sample (i, j): x from j
        ys = np.repeat((np.arange(fr) - 0.5 * (fr - 1)) * res, fc)  # and y from i
        slope, relief, valid = plane_fit(zb.reshape(fr * fc, nr * nc), xs, ys)
    else:
        slope, relief, valid = quadratic_fit(mean_z, f * res)
    return {
        "elevation": mean_z,
        "slope": slope.reshape(nr, nc),
        "relief": relief.reshape(nr, nc),
        "known_fraction": known_fraction,
        "span": span,
        "plane_valid": valid.reshape(nr, nc),
        "min_friction": min_friction,
        "slippery_fraction": slippery_fraction,
    }


def refit_cells(
    features: dict[str, FloatArray],
    observed_mask: NDArray[np.bool_],
    observed: Terrain,
    cells: list[tuple[int, int, FloatArray]],
    half: float,
    n_side: int,
    min_known: float,
) -> tuple[dict[str, FloatArray], NDArray[np.bool_], NDArray[np.bool_]]:
    """The features of ``cells`` recomputed from the ``observed`` samples inside them.

    A cell ``(row, col, centre)`` (``centre``: world ``(x, y)`` [m]) is refitted when at least
    ``min_known`` of its ``n_side x n_side`` samples (the square of half side ``half`` [m]
    about its centre) are known and the plane fit is determined: ``slope``, ``relief``,
    ``plane_valid``, ``known_fraction``, ``elevation`` and ``span`` come from those samples;
    ``min_friction`` and ``slippery_fraction`` take the worse of the old value and the
    observed one (cameras see shape, not grip).

    Returns:
        ``(features, observed_mask, updated)``: copies of the inputs with the refitted cells
        changed and marked observed, and the refitted cells ``(rows, cols)``.
    """
    z = np.where(observed.known, np.asarray(observed.elevation, dtype=float), np.nan)
    fric = np.asarray(observed.friction, dtype=float)
    slip = np.asarray(observed.slippery, dtype=bool)
    xs_all, ys_all = np.asarray(observed.x), np.asarray(observed.y)
    feats = {k: np.array(v, copy=True) for k, v in features.items()}
    mask = np.array(observed_mask, copy=True)
    updated = np.zeros(mask.shape, dtype=bool)
    h = half
    for r, c, (cx, cy) in cells:
        ix = np.flatnonzero((xs_all >= cx - h) & (xs_all < cx + h))
        iy = np.flatnonzero((ys_all >= cy - h) & (ys_all < cy + h))
        if ix.size == 0 or iy.size == 0:
            continue
        block = z[np.ix_(iy, ix)]
        known = np.isfinite(block)
        if known.sum() < min_known * n_side * n_side:
            continue
        lx, ly = np.meshgrid(xs_all[ix] - cx, ys_all[iy] - cy)
        slope, relief, valid = plane_fit(block.reshape(-1, 1), lx.reshape(-1), ly.reshape(-1))
        if not valid[0]:
            continue
        feats["slope"][r, c] = slope[0]
        feats["relief"][r, c] = relief[0]
        feats["plane_valid"][r, c] = True
        feats["known_fraction"][r, c] = min(1.0, known.sum() / (n_side * n_side))
        feats["elevation"][r, c] = float(np.nanmean(block))
        feats["span"][r, c] = float(np.nanmax(block) - np.nanmin(block))
        # cameras see shape, not grip: friction and slipperiness only ever get worse
        seen_mu = float(fric[np.ix_(iy, ix)][known].min())
        seen_slip = float(slip[np.ix_(iy, ix)][known].mean())
        feats["min_friction"][r, c] = min(float(feats["min_friction"][r, c]), seen_mu)
        feats["slippery_fraction"][r, c] = max(float(feats["slippery_fraction"][r, c]), seen_slip)
        mask[r, c] = True
        updated[r, c] = True
    return feats, mask, updated
