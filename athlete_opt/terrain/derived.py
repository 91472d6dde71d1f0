"""Derived terrains: copies with new heights, unknown cells or layers, crops and coarser grids.

Terrains are immutable: every "modifier" (:meth:`Terrain.crop`, :meth:`Terrain.coarsen`,
:meth:`Terrain.with_elevation`, ...) returns a new terrain, validated by the constructor.
"""

from __future__ import annotations

import math
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.terrain._common import _EDGE_TOL, GridFields, _finite_float, _pair

__all__ = ["DerivedTerrains"]


class DerivedTerrains(GridFields):
    """The modifiers of :class:`~athlete_opt.terrain.Terrain` (a base of it, no state).

    Each builds a new terrain of the same class through its validating constructor.
    """

    __slots__ = ()

    def _replace(self, **changes: Any) -> Self:
        kw: dict[str, Any] = {
            "elevation": self._z,
            "resolution": self._res,
            "origin": self._origin,
            "friction": self._friction,
            "slippery": self._slippery,
            "name": self.name,
            "features": self._features,
        }
        kw.update(changes)
        return type(self)(**kw)

    def with_elevation(self, elevation: ArrayLike) -> Self:
        """Return a copy with new heights [m] (same grid, layers, name and features).

        Raises:
            InvalidInput: if ``elevation`` does not have this terrain's shape, or is invalid.
        """
        z = np.asarray(elevation, dtype=float)
        if z.shape != self.shape:
            raise InvalidInput(f"elevation must have shape {self.shape}, got {z.shape}")
        return self._replace(elevation=z)

    def with_unknown(self, mask: ArrayLike) -> Self:
        """Return a copy where the cells with ``mask`` True are unknown (NaN).

        Raises:
            InvalidInput: if ``mask`` does not have this terrain's shape, or would leave no
                known cell.
        """
        mk = np.asarray(mask, dtype=bool)
        if mk.shape != self.shape:
            raise InvalidInput(f"mask must have shape {self.shape}, got {mk.shape}")
        return self._replace(elevation=np.where(mk, np.nan, self._z))

    def with_layers(
        self, *, friction: ArrayLike | None = None, slippery: ArrayLike | None = None
    ) -> Self:
        """Return a copy with a new ``friction`` and/or ``slippery`` layer (scalar or per-cell).

        Raises:
            InvalidInput: if a layer has the wrong shape or values.
        """
        return self._replace(
            friction=self._friction if friction is None else friction,
            slippery=self._slippery if slippery is None else slippery,
        )

    def crop(self, center: ArrayLike, radius: float) -> Self:
        """Cut the square of cells whose centres are within ``radius`` of ``center`` in x and y.

        The square is clipped to the map. Layers, name and features (world-frame metadata)
        are kept.

        Args:
            center: world position ``(x, y)`` [m] of the square's centre.
            radius: half side of the square [m], > 0.

        Returns:
            A new terrain, at least 2 x 2 cells.

        Raises:
            OffMap: if the square does not overlap the map.
            InvalidInput: if ``radius`` is not positive or the cropped grid has fewer than
                2 cells along x or y (increase ``radius``).
        """
        cx, cy = _pair(center, "center [m]")
        radius = _finite_float(radius, "radius [m]", positive=True)
        tol = _EDGE_TOL * self._res
        cols = np.flatnonzero(np.abs(self.x - cx) <= radius + tol)
        rows = np.flatnonzero(np.abs(self.y - cy) <= radius + tol)
        if cols.size == 0 or rows.size == 0:
            xmin, xmax, ymin, ymax = self.bounds
            raise OffMap(
                f"crop square centred at ({cx:.4g}, {cy:.4g}) m with radius {radius:.4g} m does "
                f"not overlap the map x in [{xmin:.4g}, {xmax:.4g}] m, y in [{ymin:.4g}, "
                f"{ymax:.4g}] m"
            )
        if cols.size < 2 or rows.size < 2:
            raise InvalidInput(
                f"crop of radius {radius:.4g} m at ({cx:.4g}, {cy:.4g}) m keeps only "
                f"{rows.size} x {cols.size} cells; increase radius to at least "
                f"{self._res:.4g} m"
            )
        sl = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        z = self._z[sl]
        if not np.any(~np.isnan(z)):
            raise InvalidInput(
                f"crop at ({cx:.4g}, {cy:.4g}) m with radius {radius:.4g} m contains only "
                "unknown cells"
            )
        return self._replace(
            elevation=z,
            origin=(float(self.x[cols[0]]), float(self.y[rows[0]])),
            friction=self._friction[sl],
            slippery=self._slippery[sl],
        )

    def clip(self, bounds: ArrayLike) -> Self:
        """The cells whose centres lie within ``bounds`` ``(xmin, xmax, ymin, ymax)`` [m].

        Where a map reaches past the world (a camera window at the edge of the satellite
        map), clipping it to the world's bounds makes the ground beyond off the map rather than
        unknown. Layers, name and features are kept.

        Raises:
            OffMap: no cell centre lies within ``bounds``.
            InvalidInput: ``bounds`` is malformed, or fewer than 2 x 2 cells (or no known
                cell) remain.
        """
        try:
            x0, x1, y0, y1 = (float(v) for v in np.asarray(bounds, dtype=float).reshape(4))
        except (TypeError, ValueError):
            raise InvalidInput(
                f"bounds must be (xmin, xmax, ymin, ymax) [m], got {bounds!r}"
            ) from None
        if not all(math.isfinite(v) for v in (x0, x1, y0, y1)) or x1 < x0 or y1 < y0:
            raise InvalidInput(
                f"bounds must be finite with xmin <= xmax, ymin <= ymax, got {bounds!r}"
            )
        tol = _EDGE_TOL * self._res
        cols = np.flatnonzero((self.x >= x0 - tol) & (self.x <= x1 + tol))
        rows = np.flatnonzero((self.y >= y0 - tol) & (self.y <= y1 + tol))
        if cols.size == 0 or rows.size == 0:
            raise OffMap(f"bounds {tuple(bounds)} m do not overlap the map {self.bounds} m")
        if cols.size < 2 or rows.size < 2:
            raise InvalidInput(f"clipping to {tuple(bounds)} m keeps fewer than 2 x 2 cells")
        sl = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        z = self._z[sl]
        if not np.any(~np.isnan(z)):
            raise InvalidInput(f"clipping to {tuple(bounds)} m keeps only unknown cells")
        return self._replace(
            elevation=z,
            origin=(float(self.x[cols[0]]), float(self.y[rows[0]])),
            friction=self._friction[sl],
            slippery=self._slippery[sl],
        )

    def coarsen(self, factor: int) -> Self:
        """Block-average the grid by an integer ``factor`` (e.g. for the route planner).

        Each new cell is the mean of the known heights of a ``factor x factor`` block (NaN if the
        whole block is unknown), located at the block's centre; friction takes the block's
        minimum and slippery is True if any cell of the block is. Trailing rows / columns that do
        not fill a whole block are dropped.

        Args:
            factor: block side [cells], >= 1.

        Returns:
            A new terrain with resolution ``factor * resolution``.

        Raises:
            InvalidInput: if ``factor`` is not a positive integer or leaves fewer than 2 x 2
                blocks.
        """
        if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
            raise InvalidInput(f"factor must be a positive integer, got {factor!r}")
        f = int(factor)
        rows, cols = self.shape
        nr, nc = rows // f, cols // f
        if nr < 2 or nc < 2:
            raise InvalidInput(
                f"coarsen factor {f} leaves {nr} x {nc} blocks of a {rows} x {cols} grid; "
                f"use a factor <= {min(rows, cols) // 2}"
            )

        def blocks(a: np.ndarray) -> np.ndarray:
            return a[: nr * f, : nc * f].reshape(nr, f, nc, f)

        known = blocks(self._known)
        count = known.sum(axis=(1, 3))
        total = np.where(known, blocks(self._z), 0.0).sum(axis=(1, 3))
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(count > 0, total / count, np.nan)
        off = 0.5 * (f - 1) * self._res
        return self._replace(
            elevation=z,
            resolution=f * self._res,
            origin=(self._origin[0] + off, self._origin[1] + off),
            friction=blocks(self._friction).min(axis=(1, 3)),
            slippery=blocks(self._slippery).any(axis=(1, 3)),
        )
