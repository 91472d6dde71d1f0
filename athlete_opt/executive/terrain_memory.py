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
- blind spots (cells never seen: under the chassis, behind the legs) up to ``fill_radius``
  from known ground take the nearest known height (the paper: "fill in some blindspot
  information").

World frame: x, y [m] on the ground plane, z up [m]. The grid is aligned to multiples of the
observation resolution (what :func:`athlete_opt.sim.sensing.observe_terrain` produces).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain import Terrain

__all__ = ["TerrainMemory", "nan_median_filter"]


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


class TerrainMemory:
    """Fused camera terrain in the world frame.

    Args:
        noise: ``(a, b)`` of the height noise ``sigma(d) = a + b d^2`` [m] of a cell seen
            from ``d`` metres (the default is the simulator's stereo model).
        fill_radius: unknown cells up to this distance [m] from known ground are filled with
            the nearest known height in :meth:`local` (0: no filling).
        median: side of the median window in cells (1: no filtering).
    """

    def __init__(
        self,
        noise: Sequence[float] = (0.005, 0.0005),
        fill_radius: float = 6.0,
        median: int = 3,
    ) -> None:
        a, b = (float(v) for v in noise)
        if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b >= 0):
            raise InvalidInput(f"noise must be (a > 0, b >= 0) [m, 1/m], got {noise!r}")
        if not math.isfinite(fill_radius) or fill_radius < 0:
            raise InvalidInput(f"fill_radius must be >= 0 m, got {fill_radius!r}")
        if int(median) < 1 or int(median) % 2 != 1:
            raise InvalidInput(f"median must be an odd number of cells >= 1, got {median!r}")
        self.noise = (a, b)
        self.fill_radius = float(fill_radius)
        self.median = int(median)
        self._res: float | None = None
        self._i0 = self._j0 = 0  # world cell index of the grid's [0, 0] (x = i * res)
        self._zw = np.zeros((0, 0))  # sum of w z
        self._w = np.zeros((0, 0))  # sum of w
        self._slip = np.zeros((0, 0), bool)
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
            return
        rows, cols = self._w.shape
        i0, j0 = min(self._i0, i), min(self._j0, j)
        i1, j1 = max(self._i0 + cols, i + nx), max(self._j0 + rows, j + ny)
        if (i0, j0, i1, j1) == (self._i0, self._j0, self._i0 + cols, self._j0 + rows):
            return
        dj, di = self._j0 - j0, self._i0 - i0
        sl = (slice(dj, dj + rows), slice(di, di + cols))
        for name, dtype in (("_zw", float), ("_w", float), ("_slip", bool)):
            big = np.zeros((j1 - j0, i1 - i0), dtype)
            big[sl] = getattr(self, name)
            setattr(self, name, big)
        self._i0, self._j0 = i0, j0

    def _window(self, t: Terrain) -> tuple[slice, slice]:
        i, j = self._index(t)
        ny, nx = t.shape
        return slice(j - self._j0, j - self._j0 + ny), slice(i - self._i0, i - self._i0 + nx)

    # ------------------------------------------------------------------ public
    def add(self, observed: Terrain, viewpoint: Sequence[float]) -> None:
        """Fuse one observation seen from ``viewpoint`` (x, y[, z]) [m, world frame]."""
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

    def local(self, like: Terrain) -> Terrain:
        """The planners' map on ``like``'s window: fused, median-filtered, blind spots filled."""
        from scipy import ndimage

        z = nan_median_filter(self.fused(like), self.median)
        unknown = ~np.isfinite(z)
        if self.fill_radius > 0 and unknown.any() and (~unknown).any():
            dist, (ri, ci) = ndimage.distance_transform_edt(unknown, return_indices=True)
            fill = unknown & (dist * like.resolution <= self.fill_radius)
            z[fill] = z[ri[fill], ci[fill]]
        if not np.isfinite(z).any():
            raise InvalidInput("nothing known in this window: observe the terrain first")
        return like.with_elevation(z).with_layers(slippery=self._slip[self._window(like)])

    def update(self, observed: Terrain, viewpoint: Sequence[float]) -> Terrain:
        """:meth:`add` then :meth:`local` on the observation's window."""
        self.add(observed, viewpoint)
        return self.local(observed)
