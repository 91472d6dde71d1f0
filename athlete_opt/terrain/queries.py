"""Point queries of a terrain: height, normal, slope, friction and flags at world positions.

Point queries take ``xy`` of shape ``(n, 2)`` (answers of shape ``(n,)``) or ``(2,)`` (scalar
answers). The map covers the rectangle spanned by the cell centres, :attr:`Terrain.bounds`; points
outside it are "off the map".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.terrain._common import _EDGE_TOL, FloatArray, GridFields, Outside

__all__ = ["PointQueries"]


def _check_outside(outside: str) -> None:
    if outside not in ("raise", "nan"):
        raise InvalidInput(f"outside must be 'raise' or 'nan', got {outside!r}")


class PointQueries(GridFields):
    """The point queries of :class:`~athlete_opt.terrain.Terrain` (a base of it, no state)."""

    __slots__ = ()

    @staticmethod
    def _points(xy: ArrayLike) -> tuple[FloatArray, bool]:
        try:
            pts = np.asarray(xy, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput("xy must be an array of shape (n, 2) or (2,) [m]") from None
        scalar = pts.ndim == 1
        if scalar:
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InvalidInput(
                f"xy must have shape (n, 2) or (2,) [m], got {np.shape(xy)}"
                " (pass horizontal positions only, without z)"
            )
        if not np.isfinite(pts).all():
            bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
            raise InvalidInput(f"xy must be finite; point {bad} is {tuple(pts[bad].tolist())}")
        return pts, scalar

    def _fractional(self, pts: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
        """Fractional (col, row) indices of points and whether they are on the map."""
        rows, cols = self._z.shape
        fc = (pts[:, 0] - self._origin[0]) / self._res
        fr = (pts[:, 1] - self._origin[1]) / self._res
        inside = (
            (fc >= -_EDGE_TOL)
            & (fc <= cols - 1 + _EDGE_TOL)
            & (fr >= -_EDGE_TOL)
            & (fr <= rows - 1 + _EDGE_TOL)
        )
        # np.minimum / np.maximum: what np.clip computes, without its Python-level overhead
        # (the move planner's roll makes thousands of these small queries)
        return (
            np.minimum(np.maximum(fc, 0.0), cols - 1),
            np.minimum(np.maximum(fr, 0.0), rows - 1),
            inside,
        )

    def _raise_off_map(self, pts: FloatArray, inside: NDArray[np.bool_]) -> None:
        k = int(np.flatnonzero(~inside)[0])
        xmin, xmax, ymin, ymax = self.bounds
        raise OffMap(
            f"point {k} at (x={pts[k, 0]:.4g}, y={pts[k, 1]:.4g}) m is off the terrain map "
            f"(cell centres span x in [{xmin:.4g}, {xmax:.4g}] m, y in [{ymin:.4g}, {ymax:.4g}] m;"
            f" {int((~inside).sum())} of {len(pts)} points outside); pass outside='nan' to get "
            "NaN there instead"
        )

    def contains(self, xy: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether points lie within the cell-centre bounds (1e-9 cell tolerance).

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].

        Returns:
            ``(n,)`` bool array, or a bool for a single point.

        Raises:
            InvalidInput: if ``xy`` has the wrong shape or is not finite.
        """
        pts, scalar = self._points(xy)
        inside = self._fractional(pts)[2]
        return bool(inside[0]) if scalar else inside

    def cell_of(self, xy: ArrayLike, outside: Outside = "raise") -> NDArray[np.intp]:
        """Index ``(row, col)`` of the nearest cell centre to each point.

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].
            outside: ``"raise"`` for off-map points, or ``"nan"`` to return the index ``-1``.

        Returns:
            ``(n, 2)`` integer array of ``(row, col)``, or ``(2,)`` for a single point.

        Raises:
            OffMap: if a point is off the map and ``outside="raise"``.
            InvalidInput: if ``xy`` has the wrong shape or is not finite, or ``outside`` is
                unknown.
        """
        _check_outside(outside)
        pts, scalar = self._points(xy)
        fc, fr, inside = self._fractional(pts)
        if outside == "raise" and not inside.all():
            self._raise_off_map(pts, inside)
        idx = np.stack([np.rint(fr), np.rint(fc)], axis=1).astype(np.intp)
        idx[~inside] = -1
        return idx[0] if scalar else idx

    def height_at(self, xy: ArrayLike, outside: Outside = "raise") -> float | FloatArray:
        """Ground height [m] by bilinear interpolation between the four surrounding cell centres.

        If any of the four neighbouring cells is unknown the answer is NaN, even when the point
        sits exactly on a known cell centre next to an unknown one (a conservative choice: the
        surface there is not fully known).

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].
            outside: what to do with points outside :attr:`bounds`: ``"raise"`` (default) or
                ``"nan"`` (return NaN for them).

        Returns:
            ``(n,)`` heights [m], or a float for a single point.

        Raises:
            OffMap: if a point is off the map and ``outside="raise"``; the message names the
                first offending point and the map bounds.
            InvalidInput: if ``xy`` has the wrong shape or is not finite, or ``outside`` is
                unknown.
        """
        _check_outside(outside)
        pts, scalar = self._points(xy)
        h = self._interp(pts, outside)
        return float(h[0]) if scalar else h

    def _interp(self, pts: FloatArray, outside: Outside) -> FloatArray:
        fc, fr, inside = self._fractional(pts)
        if outside == "raise" and not inside.all():
            self._raise_off_map(pts, inside)
        rows, cols = self._z.shape
        c0 = np.minimum(np.maximum(np.floor(fc).astype(np.intp), 0), cols - 2)
        r0 = np.minimum(np.maximum(np.floor(fr).astype(np.intp), 0), rows - 2)
        tx = fc - c0
        ty = fr - r0
        z = self._z
        bottom = (1.0 - tx) * z[r0, c0] + tx * z[r0, c0 + 1]
        top = (1.0 - tx) * z[r0 + 1, c0] + tx * z[r0 + 1, c0 + 1]
        h = (1.0 - ty) * bottom + ty * top
        h[~inside] = np.nan
        return h

    def _gradient_at(self, pts: FloatArray, outside: Outside) -> tuple[FloatArray, FloatArray]:
        """dz/dx, dz/dy [-] of the interpolant by central differences at +-resolution/2."""
        inside = self._fractional(pts)[2]
        if outside == "raise" and not inside.all():
            self._raise_off_map(pts, inside)
        xmin, xmax, ymin, ymax = self.bounds
        half = 0.5 * self._res
        px, py = pts[:, 0], pts[:, 1]
        x0 = np.minimum(np.maximum(px - half, xmin), xmax)
        x1 = np.minimum(np.maximum(px + half, xmin), xmax)
        y0 = np.minimum(np.maximum(py - half, ymin), ymax)
        y1 = np.minimum(np.maximum(py + half, ymin), ymax)
        y = np.minimum(np.maximum(py, ymin), ymax)
        x = np.minimum(np.maximum(px, xmin), xmax)
        # the four stencils in one interpolation (each point's value as two separate calls)
        n = len(pts)
        probe = np.empty((4 * n, 2))
        probe[:n, 0], probe[n : 2 * n, 0], probe[: 2 * n, 1] = x0, x1, np.tile(y, 2)
        probe[2 * n :, 0], probe[2 * n : 3 * n, 1], probe[3 * n :, 1] = np.tile(x, 2), y0, y1
        h4 = self._interp(probe, "nan")
        hx, hy = h4[: 2 * n], h4[2 * n :]
        with np.errstate(divide="ignore", invalid="ignore"):  # off-map points: 0 / 0
            gx = (hx[n:] - hx[:n]) / (x1 - x0)
            gy = (hy[n:] - hy[:n]) / (y1 - y0)
        gx[~inside] = np.nan
        gy[~inside] = np.nan
        return gx, gy

    def normal_at(self, xy: ArrayLike, outside: Outside = "raise") -> FloatArray:
        """Return unit upward normals of the interpolated surface (world frame).

        The gradient is the central difference of :meth:`height_at` at ``+-resolution / 2``
        (one-sided, over a shorter span, at the map border); the normal is
        ``(-dz/dx, -dz/dy, 1) / norm``. Exact on planes.

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].
            outside: ``"raise"`` (default) or ``"nan"`` for points outside :attr:`bounds`.

        Returns:
            ``(n, 3)`` unit normals with positive z, or ``(3,)`` for a single point; NaN rows
            where the surface is unknown or off the map.

        Raises:
            OffMap: if a point is off the map and ``outside="raise"``.
            InvalidInput: if ``xy`` has the wrong shape or is not finite, or ``outside`` is
                unknown.
        """
        _check_outside(outside)
        pts, scalar = self._points(xy)
        gx, gy = self._gradient_at(pts, outside)
        nrm = np.stack([-gx, -gy, np.ones_like(gx)], axis=1)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        return nrm[0] if scalar else nrm

    def slope_at(self, xy: ArrayLike, outside: Outside = "raise") -> float | FloatArray:
        """Slope angle [rad] between the surface normal (see :meth:`normal_at`) and +z.

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].
            outside: ``"raise"`` (default) or ``"nan"`` for points outside :attr:`bounds`.

        Returns:
            ``(n,)`` angles in [0, pi/2) [rad], or a float for a single point.

        Raises:
            OffMap: if a point is off the map and ``outside="raise"``.
            InvalidInput: if ``xy`` has the wrong shape or is not finite, or ``outside`` is
                unknown.
        """
        _check_outside(outside)
        pts, scalar = self._points(xy)
        gx, gy = self._gradient_at(pts, outside)
        s = np.arctan(np.hypot(gx, gy))
        return float(s[0]) if scalar else s

    def friction_at(self, xy: ArrayLike, outside: Outside = "raise") -> float | FloatArray:
        """Friction coefficient [-] of the nearest cell.

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].
            outside: ``"raise"`` (default) or ``"nan"`` for points outside :attr:`bounds`.

        Returns:
            ``(n,)`` coefficients, or a float for a single point.

        Raises:
            OffMap: if a point is off the map and ``outside="raise"``.
            InvalidInput: if ``xy`` has the wrong shape or is not finite.
        """
        idx = np.atleast_2d(self.cell_of(xy, outside))
        mu = np.where(idx[:, 0] >= 0, self._friction[idx[:, 0], idx[:, 1]], np.nan)
        return float(mu[0]) if np.ndim(xy) == 1 else mu

    def slippery_at(self, xy: ArrayLike) -> bool | NDArray[np.bool_]:
        """Slippery flag of the nearest cell.

        Args:
            xy: ``(n, 2)`` or ``(2,)`` world positions [m].

        Returns:
            ``(n,)`` bool array, or a bool for a single point.

        Raises:
            OffMap: if a point is off the map (use :meth:`contains` first).
            InvalidInput: if ``xy`` has the wrong shape or is not finite.
        """
        idx = np.atleast_2d(self.cell_of(xy, "raise"))
        s = self._slippery[idx[:, 0], idx[:, 1]]
        return bool(s[0]) if np.ndim(xy) == 1 else s
