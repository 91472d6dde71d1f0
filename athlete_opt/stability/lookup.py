"""Point lookups of a terrain's grid on plain floats, for the feasibility core's few points.

:meth:`Terrain.height_at`, :meth:`~Terrain.normal_at` and :meth:`~Terrain.friction_at` are
vectorized over many points; the foothold, shift and contact-force solves ask them about 1 to
6 points at a time, where the argument checks and the dozen small array operations cost far
more than the arithmetic (~0.35 ms for one ``normal_at`` call). :class:`GridLookup` reads the
terrain's public grid (``elevation``, ``friction``, ``origin``, ``resolution``, ``shape``,
``bounds``) once and evaluates the same formulas point by point on Python floats, in the same
order of operations, so its answers are bitwise those of the terrain's methods (checked in
``tests/test_stability.py``): bilinear interpolation between the four surrounding cell centres
(NaN next to an unknown cell), the normal from central differences at ``+-resolution / 2``
clipped to the map, the friction of the nearest cell (round half to even, as ``np.rint``).

The points passed here are finite ``(x, y)`` world positions [m] the solves computed
themselves (no argument checks); off the map every lookup gives NaN.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from athlete_opt.terrain import Terrain

__all__ = ["GridLookup"]

#: The terrain's tolerance [cells] at the map border (``terrain._EDGE_TOL``).
_EDGE_TOL = 1e-9

_NAN3 = (math.nan, math.nan, math.nan)


class GridLookup:
    """Height, normal and friction of one :class:`Terrain` at single points (world frame)."""

    __slots__ = (
        "_z",
        "_fric",
        "_ox",
        "_oy",
        "_res",
        "_rows",
        "_cols",
        "_bounds",
        "_degenerate",
        "_terrain",
    )

    def __init__(self, terrain: Terrain) -> None:
        self._z = terrain.elevation
        self._fric = terrain.friction
        self._ox, self._oy = terrain.origin
        self._res = terrain.resolution
        self._rows, self._cols = terrain.shape
        self._bounds = terrain.bounds
        # a one-row or one-column map: the terrain's own (vectorized) arithmetic decides
        self._degenerate = self._rows < 2 or self._cols < 2
        self._terrain = terrain if self._degenerate else None

    def _fractional(self, x: float, y: float) -> tuple[float, float, bool]:
        fc = (x - self._ox) / self._res
        fr = (y - self._oy) / self._res
        cols, rows = self._cols, self._rows
        inside = (
            fc >= -_EDGE_TOL
            and fc <= cols - 1 + _EDGE_TOL
            and fr >= -_EDGE_TOL
            and fr <= rows - 1 + _EDGE_TOL
        )
        return min(max(fc, 0.0), cols - 1), min(max(fr, 0.0), rows - 1), inside

    def _interp(self, x: float, y: float) -> float:
        fc, fr, inside = self._fractional(x, y)
        if not inside:
            return math.nan
        c0 = min(max(math.floor(fc), 0), self._cols - 2)
        r0 = min(max(math.floor(fr), 0), self._rows - 2)
        tx = fc - c0
        ty = fr - r0
        z = self._z.item
        bottom = (1.0 - tx) * z(r0, c0) + tx * z(r0, c0 + 1)
        top = (1.0 - tx) * z(r0 + 1, c0) + tx * z(r0 + 1, c0 + 1)
        return (1.0 - ty) * bottom + ty * top

    def height(self, x: float, y: float) -> float:
        """``terrain.height_at((x, y), outside="nan")`` [m]."""
        if self._degenerate:
            return float(self._terrain.height_at((x, y), outside="nan"))
        return self._interp(x, y)

    def normal(self, x: float, y: float) -> tuple[float, float, float]:
        """``terrain.normal_at((x, y), outside="nan")``: unit upward normal (NaN if unknown)."""
        if self._degenerate:
            n = self._terrain.normal_at((x, y), outside="nan")
            return float(n[0]), float(n[1]), float(n[2])
        if not self._fractional(x, y)[2]:
            return _NAN3
        xmin, xmax, ymin, ymax = self._bounds
        half = 0.5 * self._res
        x0 = min(max(x - half, xmin), xmax)
        x1 = min(max(x + half, xmin), xmax)
        y0 = min(max(y - half, ymin), ymax)
        y1 = min(max(y + half, ymin), ymax)
        yc = min(max(y, ymin), ymax)
        xc = min(max(x, xmin), xmax)
        gx = (self._interp(x1, yc) - self._interp(x0, yc)) / (x1 - x0)
        gy = (self._interp(xc, y1) - self._interp(xc, y0)) / (y1 - y0)
        # numpy's norm of (-gx, -gy, 1): ((gx^2 + gy^2) + 1), then the square root
        norm = math.sqrt((gx * gx + gy * gy) + 1.0)
        return -gx / norm, -gy / norm, 1.0 / norm

    def friction(self, x: float, y: float) -> float:
        """``terrain.friction_at((x, y), outside="nan")``: the nearest cell's coefficient [-]."""
        fc, fr, inside = self._fractional(x, y)
        if not inside:
            return math.nan
        return self._fric.item(round(fr), round(fc))

    def heights(self, xy: np.ndarray) -> list[float]:
        """:meth:`height` of each row of an ``(n, 2)`` array."""
        return [self.height(x, y) for x, y in xy.tolist()]

    def frictions(self, xy: np.ndarray) -> np.ndarray:
        """:meth:`friction` of each row of an ``(n, 2)`` array, as an ``(n,)`` array."""
        return np.array([self.friction(x, y) for x, y in xy.tolist()])
