r"""Terrain memory: camera terrains fused over time into the map the planners use.

Every observation (a :class:`~athlete_opt.terrain.Terrain` window, NaN where unseen) is added
cell by cell to a world grid as an inverse-variance weighted mean. A cell seen from distance
``d`` [m] has the stereo height noise

.. math::  \sigma(d) = a + b\,d^2,

so it enters with weight :math:`1/\sigma^2` and the fused height is
:math:`\hat z = \sum_k z_k/\sigma_k^2 \,/\, \sum_k 1/\sigma_k^2` (the maximum-likelihood height
of a static cell under independent Gaussian noise).

The map handed to the planners (:meth:`TerrainMemory.local`) is the fused grid on the latest
window, with two corrections:

- a NaN-aware ``k x k`` median filter: it removes the single-cell noise spikes that would
  otherwise read as slopes steeper than a wheel can take (central differences over one cell
  amplify height noise by ``sqrt(2) / resolution``) while keeping step edges such as a ledge
  where they are (the median of a window straddling a straight edge is the majority side);
- blind spots (cells never seen: under the chassis, behind the legs, behind rocks) up to
  ``fill_radius`` from known ground take the nearest known height (the paper: "fill in some
  blindspot information") that the cameras' lines of sight allow (below).

**Lines of sight over hidden ground.** Ground a camera did not see still lies below the lines
of sight it had (:func:`line_of_sight_bounds`, ``r`` the horizontal range from the camera
``e``, ``h`` heights):

- *looked across*: a camera that sees a cell ``Y`` looked across every cell ``X`` between
  them, :math:`h(X) \le z_e + r_X (h(Y) - z_e) / r_Y`, whatever hid ``X`` (a rock, a leg,
  the cameras' elevation limits);
- *behind an occluder*: a cell hidden past a seen crest ``P`` (a rock, a ridge: ``P`` stands
  above the ground seen before it on the ray) within the cameras' range lies below the
  grazing line over it, :math:`h(X) \le z_e + r_X \max_{Q \le P} (h(Q) - z_e) / r_Q`. Past
  flat ground (a leg's shadow, a wall too high for the cameras to see its face) there is no
  such bound.

Each observation casts rays from its viewpoint over its window, seen heights raised by their
noise; the memory keeps per cell the lowest bound any viewpoint gave
(:meth:`TerrainMemory.bound`). Behind a rock the grazing line falls away from the rock's top,
so the top cannot be the fill there: a blind spot takes the nearest known height NOT ABOVE
its bound (the ground beside, before or beyond the rock) and, where no known height within
``fill_radius`` is low enough, the bound itself. A blind spot no line of sight bounds (under
the chassis, behind a wall higher than the cameras, past their range) keeps the nearest known
height: a wall that hides everything behind it stays a wall. Filled cells are marked
(:meth:`TerrainMemory.filled`; their :meth:`TerrainMemory.sigma` is infinite) so a planner
can price them; a hole whose floor the cameras never saw is filled no higher than the lines
of sight over it (from the heights seen on its far wall), not flat at its rim.

The viewpoint passed to :meth:`TerrainMemory.add` is the chassis (its z the base frame): the
rays start ``camera_height`` above it. The cameras sit on the chassis rim, up to
``camera_radius`` beside the rays' origin, so their real lines of sight pass up to about that
far beside the modelled ones: cells nearer than ``camera_radius`` get no bound, and a bound
below a height seen within 0.3 m (a rock's side the real line passed beside, not over) is not
trusted. On the base camp's ridge and a boulder field seen by the simulator's cameras, with
the legs occluding, every bound is above the truth within the stereo noise
(``tests/test_terrain_memory_shadows.py``).

World frame: x, y [m] on the ground plane, z up [m]. The grid is aligned to multiples of the
observation resolution (what :func:`athlete_opt.sim.sensing.observe_terrain` produces).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain import Terrain

__all__ = ["TerrainMemory", "line_of_sight_bounds", "nan_median_filter"]

_SIGMAS = 3.0  # a seen height enters a line-of-sight bound raised by this many noise sigmas
_BANDS = 8  # bands of line-of-sight bounds in which blind spots look for known ground below


def nan_median_filter(z: np.ndarray, size: int = 3) -> np.ndarray:
    """Median over each ``size x size`` window of the known (finite) cells.

    Cells that are NaN stay NaN; windows are clipped at the border.
    """
    if size <= 1:
        return np.array(z, dtype=float)
    if size % 2 != 1:
        raise InvalidInput(f"median window must be odd, got {size}")
    h = size // 2
    pad = np.pad(np.asarray(z, dtype=float), h, mode="constant", constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(pad, (size, size))
    flat = win.reshape(*z.shape, size * size)
    out = np.full(z.shape, np.nan)
    known = np.isfinite(z)
    if known.any():
        # sort puts NaN last: the median of the n finite values of each window
        srt = np.sort(flat[known], axis=1)
        n = np.isfinite(srt).sum(axis=1)
        lo = srt[np.arange(len(n)), (n - 1) // 2]
        hi = srt[np.arange(len(n)), n // 2]
        out[known] = 0.5 * (lo + hi)
    return out


def line_of_sight_bounds(
    observed: Terrain,
    eye: Sequence[float],
    noise: Sequence[float] = (0.005, 0.0005),
    min_range: float = 0.0,
    crest: tuple[float, float] = (0.25, 4.0),
    lateral: float = 0.3,
) -> np.ndarray:
    r"""Upper bounds [m] on the unseen cells of ``observed`` from the lines of sight of ``eye``.

    Rays leave the camera ``eye`` (x, y, z) [m, world frame] every ``0.7`` cell at the
    farthest seen cell and are sampled every half cell; a seen height ``h`` enters raised by
    ``k sigma(d)`` of its noise (:math:`\hat h = h + k (a + b d^2)`, ``d`` the 3-D distance),
    as the slope :math:`t = (\hat h - z_e) / r` at horizontal range ``r``: ``k = 3`` where the
    lowest slope counts (the minimum of noisy heights is biased low), ``k = 1`` where the
    highest does (the maximum is biased high). An unseen cell at range ``r`` on a ray gets the
    lowest of

    - **looked across**: short of seen cells ``Y``, the lines of sight to them pass over it,
      :math:`b = z_e + r \min_{Y \text{ beyond}} t_Y` (whatever hid the cell: rock, leg or
      the cameras' elevation limits);
    - **behind an occluder**: past the last seen cell ``P`` before it, when ``P`` is a crest
      and within the cameras' range, the grazing line over the highest slope seen so far,
      :math:`b = z_e + r \max_{Q \le P} t_Q`,

    and the lowest over the rays crossing the cell.

    Args:
        observed: a camera terrain (NaN where unseen); ``features["max_range"]`` [m], if
            given, is the cameras' range (default: the farthest seen cell).
        eye: the camera (x, y, z) [m, world frame] the rays start from.
        noise: ``(a, b)`` of the height noise ``sigma(d) = a + b d^2`` [m].
        min_range: cells nearer than this [m] to the eye get no bound.
        crest: ``(rise, back)``: a seen cell is a crest if it stands at least ``rise`` [m]
            above the lowest seen cell within ``back`` [m] before it on the ray (a rock, a
            ridge; not the flat ground a leg's shadow or a wall too high for the cameras
            starts on).
        lateral: a bound below a height seen within this distance [m] is dropped (the real
            cameras sit beside the eye: their line of sight may have passed beside a rock's
            side the modelled ray crosses).

    Returns:
        ``(rows, cols)`` bounds on ``observed``'s grid (``inf``: seen, or no bound).
    """
    z = np.asarray(observed.elevation, dtype=float)
    seen = np.isfinite(z)
    out = np.full(z.shape, np.inf)
    if not seen.any():
        return out
    ez = float(eye[2])
    ri, ci, inside, rr, reach = _rays(observed, eye, observed.features.get("max_range"))
    hs = z[ri, ci]
    vis = inside & seen[ri, ci]
    a, b = (float(v) for v in noise)
    with np.errstate(invalid="ignore"):
        sigma = a + b * (rr * rr + (hs - ez) ** 2)
        t = (hs + _SIGMAS * sigma - ez) / rr
        t_occ = (hs + sigma - ez) / rr
    n_az = rr.shape[0]
    # looked across: the lowest slope of a seen sample strictly beyond each sample
    beyond = np.minimum.accumulate(np.where(vis, t, np.inf)[:, ::-1], axis=1)[:, ::-1]
    beyond = np.concatenate([beyond[:, 1:], np.full((n_az, 1), np.inf)], axis=1)
    bnd = ez + rr * beyond
    # behind an occluder: the highest slope so far, when the last seen sample is a crest
    ahead = np.maximum.accumulate(np.where(vis, t_occ, -np.inf), axis=1)
    last = np.maximum.accumulate(np.where(vis, np.arange(rr.shape[1])[None, :], -1), axis=1)
    is_crest = _crests(hs, vis, rr[0, 0], crest)
    behind = (last >= 0) & np.take_along_axis(is_crest, np.maximum(last, 0), axis=1)
    behind &= rr <= reach
    bnd = np.where(behind, np.minimum(bnd, ez + rr * ahead), bnd)
    pick = inside & ~vis & np.isfinite(bnd) & (rr >= min_range)
    if pick.any():
        np.minimum.at(out, (ri[pick], ci[pick]), bnd[pick])
    out[seen] = np.inf
    n = int(round(lateral / observed.resolution))
    if n > 0:
        from scipy.ndimage import maximum_filter

        top = np.where(seen, z, -np.inf)
        top = maximum_filter(top, size=2 * n + 1, mode="constant", cval=-np.inf)
        out[out < top] = np.inf
    return out


def _rays(
    observed: Terrain, eye: Sequence[float], reach: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Cells ``(row, col)`` under the samples of rays from ``eye`` over ``observed``.

    Rays every 0.7 cell at their end, samples every half cell, out to the farthest seen cell
    or the cameras' range ``reach`` [m] (within the window; None: the farthest seen cell),
    whichever is farther. Returns the rows, columns (0 outside), the inside mask and the
    ranges [m], each ``(rays, samples)``, and the range.
    """
    z = np.asarray(observed.elevation, dtype=float)
    ex, ey = float(eye[0]), float(eye[1])
    res = observed.resolution
    ny, nx = z.shape
    x0, y0 = float(observed.x[0]), float(observed.y[0])
    rows, cols = np.nonzero(np.isfinite(z))
    far = float(np.hypot(x0 + cols * res - ex, y0 + rows * res - ey).max()) + res
    corner = math.hypot(
        max(ex - x0, x0 + (nx - 1) * res - ex), max(ey - y0, y0 + (ny - 1) * res - ey)
    )
    reach = far if reach is None else float(reach)
    far = max(far, min(reach, corner))
    n_az = max(8, int(math.ceil(2.0 * math.pi * far / (0.7 * res))))
    az = np.arange(n_az) * (2.0 * math.pi / n_az)
    step = 0.5 * res
    r = step * np.arange(1, int(math.ceil(far / step)) + 1)
    ci = np.rint((ex + np.cos(az)[:, None] * r[None, :] - x0) / res).astype(np.intp)
    ri = np.rint((ey + np.sin(az)[:, None] * r[None, :] - y0) / res).astype(np.intp)
    inside = (ci >= 0) & (ci < nx) & (ri >= 0) & (ri < ny)
    rr = np.broadcast_to(r[None, :], ci.shape)
    return np.where(inside, ri, 0), np.where(inside, ci, 0), inside, rr, reach


def _crests(hs: np.ndarray, vis: np.ndarray, step: float, crest: tuple[float, float]):
    """Seen samples at least ``crest[0]`` [m] above the lowest seen within ``crest[1]`` before."""
    from scipy.ndimage import minimum_filter1d

    n = max(1, int(round(crest[1] / step)))
    n += 1 - n % 2  # odd: the window [j - n, j - 1] is the one centred on j - (n + 1) // 2
    low = minimum_filter1d(np.where(vis, hs, np.inf), n, axis=1, mode="constant", cval=np.inf)
    s = (n + 1) // 2
    low = np.concatenate([np.full((hs.shape[0], s), np.inf), low[:, :-s]], axis=1)
    with np.errstate(invalid="ignore"):
        return vis & (hs - low[:, : hs.shape[1]] >= crest[0])


class TerrainMemory:
    """Fused camera terrain in the world frame.

    Args:
        noise: ``(a, b)`` of the height noise ``sigma(d) = a + b d^2`` [m] of a cell seen
            from ``d`` metres (the default is the simulator's stereo model).
        fill_radius: unknown cells up to this distance [m] from known ground are filled with
            the nearest known height in :meth:`local` (0: no filling).
        median: side of the median window in cells (1: no filtering).
        camera_height: height [m] of the cameras above the viewpoint given to :meth:`add`
            (the default is the simulator's cameras over the chassis frame); ``None``: no
            line-of-sight bounds (every blind spot takes the nearest known height).
        camera_radius: cells nearer than this [m] to the viewpoint get no line-of-sight
            bound (the cameras sit on the chassis rim, the rays start at its centre).
    """

    def __init__(
        self,
        noise: Sequence[float] = (0.005, 0.0005),
        fill_radius: float = 6.0,
        median: int = 3,
        camera_height: float | None = 0.35,
        camera_radius: float = 1.2,
    ) -> None:
        a, b = (float(v) for v in noise)
        if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b >= 0):
            raise InvalidInput(f"noise must be (a > 0, b >= 0) [m, 1/m], got {noise!r}")
        if not math.isfinite(fill_radius) or fill_radius < 0:
            raise InvalidInput(f"fill_radius must be >= 0 m, got {fill_radius!r}")
        if int(median) < 1 or int(median) % 2 != 1:
            raise InvalidInput(f"median must be an odd number of cells >= 1, got {median!r}")
        if camera_height is not None and not math.isfinite(camera_height):
            raise InvalidInput(f"camera_height must be finite [m] or None, got {camera_height!r}")
        if not math.isfinite(camera_radius) or camera_radius < 0:
            raise InvalidInput(f"camera_radius must be >= 0 m, got {camera_radius!r}")
        self.noise = (a, b)
        self.camera_height = None if camera_height is None else float(camera_height)
        self.camera_radius = float(camera_radius)
        self.fill_radius = float(fill_radius)
        self.median = int(median)
        self._res: float | None = None
        self._i0 = self._j0 = 0  # world cell index of the grid's [0, 0] (x = i * res)
        self._zw = np.zeros((0, 0))  # sum of w z
        self._w = np.zeros((0, 0))  # sum of w
        self._slip = np.zeros((0, 0), bool)
        self._bound = np.zeros((0, 0))  # lowest line-of-sight bound [m] (inf: none)
        self.observations = 0

    # ------------------------------------------------------------------ grid bookkeeping
    def _index(self, t: Terrain) -> tuple[int, int]:
        """World cell index of ``t``'s first column and row (checked aligned)."""
        res = self._res
        i, j = t.x[0] / res, t.y[0] / res
        if abs(i - round(i)) > 1e-6 or abs(j - round(j)) > 1e-6:
            raise InvalidInput(
                f"observation grid is not aligned to multiples of {res} m (origin {t.origin}); "
                "observe with cells aligned to the resolution"
            )
        return int(round(i)), int(round(j))

    def _grow(self, i: int, j: int, nx: int, ny: int) -> None:
        """Enlarge the grid to hold cells ``[i, i + nx) x [j, j + ny)``."""
        if self._w.size == 0:
            self._i0, self._j0 = i, j
            self._zw = np.zeros((ny, nx))
            self._w = np.zeros((ny, nx))
            self._slip = np.zeros((ny, nx), bool)
            self._bound = np.full((ny, nx), np.inf)
            return
        rows, cols = self._w.shape
        i0, j0 = min(self._i0, i), min(self._j0, j)
        i1, j1 = max(self._i0 + cols, i + nx), max(self._j0 + rows, j + ny)
        if (i0, j0, i1, j1) == (self._i0, self._j0, self._i0 + cols, self._j0 + rows):
            return
        dj, di = self._j0 - j0, self._i0 - i0
        sl = (slice(dj, dj + rows), slice(di, di + cols))
        for name, empty in (("_zw", 0.0), ("_w", 0.0), ("_slip", False), ("_bound", np.inf)):
            big = np.full((j1 - j0, i1 - i0), empty)
            big[sl] = getattr(self, name)
            setattr(self, name, big)
        self._i0, self._j0 = i0, j0

    def _window(self, t: Terrain) -> tuple[slice, slice]:
        i, j = self._index(t)
        ny, nx = t.shape
        return slice(j - self._j0, j - self._j0 + ny), slice(i - self._i0, i - self._i0 + nx)

    # ------------------------------------------------------------------ public
    def add(self, observed: Terrain, viewpoint: Sequence[float]) -> None:
        """Fuse one observation seen from ``viewpoint`` (x, y[, z]) [m, world frame].

        With a z (the chassis frame's height) and ``camera_height`` set, the observation's
        lines of sight also bound the ground it did not see (:func:`line_of_sight_bounds`).
        """
        if not isinstance(observed, Terrain):
            raise InvalidInput("observed must be a Terrain")
        vp = np.asarray(viewpoint, dtype=float).reshape(-1)
        if vp.size < 2 or not np.all(np.isfinite(vp)):
            raise InvalidInput(f"viewpoint must be a finite (x, y[, z]), got {viewpoint!r}")
        if self._res is None:
            self._res = observed.resolution
        elif abs(observed.resolution - self._res) > 1e-9:
            raise InvalidInput(
                f"observation resolution {observed.resolution} m differs from the memory's "
                f"{self._res} m"
            )
        i, j = self._index(observed)
        ny, nx = observed.shape
        self._grow(i, j, nx, ny)
        sl = self._window(observed)
        z = np.asarray(observed.elevation, dtype=float)
        seen = np.isfinite(z)
        xx, yy = np.meshgrid(observed.x, observed.y)
        d2 = (xx - vp[0]) ** 2 + (yy - vp[1]) ** 2
        if vp.size > 2:
            d2 = d2 + (np.where(seen, z, 0.0) - vp[2]) ** 2
        a, b = self.noise
        w = np.where(seen, 1.0 / (a + b * d2) ** 2, 0.0)
        self._zw[sl] += w * np.where(seen, z, 0.0)
        self._w[sl] += w
        self._slip[sl] |= seen & np.asarray(observed.slippery, bool)
        if vp.size > 2 and self.camera_height is not None:
            eye = (vp[0], vp[1], vp[2] + self.camera_height)
            bnd = line_of_sight_bounds(observed, eye, self.noise, self.camera_radius)
            np.minimum(self._bound[sl], bnd, out=self._bound[sl])
        self.observations += 1

    def fused(self, like: Terrain) -> np.ndarray:
        """Fused heights ``(rows, cols)`` on ``like``'s grid (NaN where never seen)."""
        if self._res is None:
            raise InvalidInput("the memory is empty: add an observation first")
        self._grow(*self._index(like), like.shape[1], like.shape[0])
        sl = self._window(like)
        w = self._w[sl]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(w > 0, self._zw[sl] / w, np.nan)

    def sigma(self, like: Terrain) -> np.ndarray:
        """Standard deviation [m] of the fused height per cell of ``like`` (inf if unseen)."""
        self._grow(*self._index(like), like.shape[1], like.shape[0])
        w = self._w[self._window(like)]
        with np.errstate(divide="ignore"):
            return np.where(w > 0, 1.0 / np.sqrt(w), np.inf)

    def bound(self, like: Terrain) -> np.ndarray:
        """Lowest line-of-sight upper bound [m] on each cell of ``like`` (inf where none)."""
        self._grow(*self._index(like), like.shape[1], like.shape[0])
        return self._bound[self._window(like)].copy()

    def filled(self, like: Terrain) -> np.ndarray:
        """Cells of ``like`` whose height in :meth:`local` is filled, not seen (bool)."""
        unknown = ~np.isfinite(self.fused(like))
        return unknown & self._reach(unknown, like.resolution)

    def _reach(self, unknown: np.ndarray, res: float) -> np.ndarray:
        from scipy import ndimage

        if self.fill_radius <= 0 or unknown.all() or not unknown.any():
            return np.zeros(unknown.shape, bool)
        dist = ndimage.distance_transform_edt(unknown)
        return dist * res <= self.fill_radius

    def local(self, like: Terrain) -> Terrain:
        r"""The planners' map on ``like``'s window: fused, median-filtered, blind spots filled.

        A blind spot within ``fill_radius`` of known ground takes the height of the nearest
        known cell not above the blind spot's line-of-sight bound :math:`b` (the bound itself
        if no known cell within ``fill_radius`` is that low); with no bound, the nearest known
        height.
        """
        from scipy import ndimage

        z = nan_median_filter(self.fused(like), self.median)
        unknown = ~np.isfinite(z)
        if self.fill_radius > 0 and unknown.any() and (~unknown).any():
            dist, (ri, ci) = ndimage.distance_transform_edt(unknown, return_indices=True)
            fill = unknown & (dist * like.resolution <= self.fill_radius)
            value = z[ri, ci]
            bound = self._bound[self._window(like)]
            above = fill & (value > bound)
            if above.any():
                value[above] = self._nearest_below(z, above, bound, like.resolution)
            z[fill] = value[fill]
        if not np.isfinite(z).any():
            raise InvalidInput("nothing known in this window: observe the terrain first")
        return like.with_elevation(z).with_layers(slippery=self._slip[self._window(like)])

    def _nearest_below(
        self, z: np.ndarray, cells: np.ndarray, bound: np.ndarray, res: float
    ) -> np.ndarray:
        """Per cell of ``cells``: the nearest known height of ``z`` not above its bound.

        The cells are taken in up to ``_BANDS`` bands of their bounds (quantiles); a band's
        known cells are those not above its lowest bound (a cell's fill is never above its
        own bound, at worst it comes from a little farther). Known cells beyond
        ``fill_radius`` do not count; where none is left, the bound itself.
        """
        from scipy import ndimage

        b = bound[cells]
        out = b.copy()
        known = np.isfinite(z)
        edges = np.quantile(b, np.linspace(0.0, 1.0, _BANDS + 1))
        band = np.clip(np.searchsorted(edges, b, side="right") - 1, 0, _BANDS - 1)
        qr, qc = np.nonzero(cells)
        for j in np.unique(band):
            mine = band == j
            allowed = known & (z <= b[mine].min())
            if not allowed.any():
                continue
            dist, (ri, ci) = ndimage.distance_transform_edt(~allowed, return_indices=True)
            r, c = qr[mine], qc[mine]
            near = dist[r, c] * res <= self.fill_radius
            out[np.flatnonzero(mine)[near]] = z[ri[r[near], c[near]], ci[r[near], c[near]]]
        return out

    def update(self, observed: Terrain, viewpoint: Sequence[float]) -> Terrain:
        """:meth:`add` then :meth:`local` on the observation's window."""
        self.add(observed, viewpoint)
        return self.local(observed)
