"""Elevation grids: the terrain the robot walks and rolls on.

A :class:`Terrain` is a regular grid of heights in the world frame (x forward, y left, z up,
metres). ``elevation[row, col]`` is the height [m] at the CENTRE of cell ``(row, col)``, whose
position is::

    x = origin[0] + col * resolution        y = origin[1] + row * resolution

so rows run along +y and columns along +x, both ascending. Unknown cells are NaN in
``elevation`` and ``False`` in :attr:`Terrain.known`. Two optional per-cell layers describe the
ground: ``friction`` (Coulomb coefficient mu, default 0.8) and ``slippery`` (bool, default False).

Terrains are immutable: every array is stored as a read-only copy and every "modifier"
(:meth:`Terrain.crop`, :meth:`Terrain.coarsen`, :meth:`Terrain.with_elevation`, ...) returns a new
terrain.

Point queries take ``xy`` of shape ``(n, 2)`` (answers of shape ``(n,)``) or ``(2,)`` (scalar
answers). The map covers the rectangle spanned by the cell centres, :attr:`Terrain.bounds`; points
outside it are "off the map".

Scenario generators (:meth:`Terrain.flat`, :meth:`Terrain.ledge`, :meth:`Terrain.ramp`,
:meth:`Terrain.boulders`, :meth:`Terrain.crater`) build grids of ``size`` [m] centred on
``center``, with ``round(size / resolution) + 1`` cells per axis so that ``center`` and the
borders ``center +- size / 2`` land on cell centres (when ``size / resolution`` is an even
integer).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput, OffMap

__all__ = ["Terrain"]

DEFAULT_FRICTION = 0.8
"""Coulomb friction coefficient used where no ``friction`` layer is given [-]."""

_EDGE_TOL = 1e-9
"""Tolerance, in cells, for "on the map" and "on the ledge edge" comparisons [-]."""

_MAX_CELLS = 50_000_000
"""Largest grid a generator will build (about 400 MB of float64) [-]."""

_NPZ_FORMAT = 1

Outside = Literal["raise", "nan"]
FloatArray = NDArray[np.float64]
PathLike = str | os.PathLike[str]


# ---------------------------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------------------------


def _finite_float(value: Any, name: str, *, positive: bool = False, nonneg: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InvalidInput(f"{name} must be finite, got {v}")
    if positive and v <= 0.0:
        raise InvalidInput(f"{name} must be > 0, got {v}")
    if nonneg and v < 0.0:
        raise InvalidInput(f"{name} must be >= 0, got {v}")
    return v


def _pair(value: Any, name: str, *, positive: bool = False) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a pair of numbers, got {value!r}") from None
    if arr.shape != (2,):
        raise InvalidInput(f"{name} must be a pair (x, y), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} must be finite, got {tuple(arr.tolist())}")
    if positive and np.any(arr <= 0.0):
        raise InvalidInput(f"{name} must be > 0 in both x and y, got {tuple(arr.tolist())}")
    return float(arr[0]), float(arr[1])


def _readonly(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, copy=True)
    out.flags.writeable = False
    return out


def _check_outside(outside: str) -> None:
    if outside not in ("raise", "nan"):
        raise InvalidInput(f"outside must be 'raise' or 'nan', got {outside!r}")


def _freeze_features(features: Mapping[str, Any] | None) -> dict[str, Any]:
    if features is None:
        return {}
    if not isinstance(features, Mapping):
        raise InvalidInput(f"features must be a dict, got {type(features).__name__}")
    out: dict[str, Any] = {}
    for key, value in features.items():
        if not isinstance(key, str):
            raise InvalidInput(f"feature names must be strings, got {key!r}")
        out[key] = _readonly(value) if isinstance(value, np.ndarray) else value
    return out


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


# ---------------------------------------------------------------------------------------------
# the terrain
# ---------------------------------------------------------------------------------------------


class Terrain:
    """Elevation grid with an unknown mask and per-cell ground layers (world frame, metres).

    Args:
        elevation: ``(rows, cols)`` heights [m] at cell centres, ``elevation[row = y, col = x]``;
            NaN marks unknown cells. At least 2 x 2 cells, at least one known, no infinities.
        resolution: cell side [m] (square cells).
        origin: world position ``(x, y)`` [m] of the CENTRE of cell ``[0, 0]``.
        friction: Coulomb friction coefficient [-] per cell, a scalar or a ``(rows, cols)`` array,
            finite and >= 0. Default 0.8 everywhere.
        slippery: per-cell flag (bool, or 0/1), a scalar or a ``(rows, cols)`` array. Default
            False everywhere.
        name: free-form label used in ``repr`` and plots.
        features: metadata about what the terrain contains (e.g. a generator's rocks). Arrays are
            stored as read-only copies.

    Raises:
        InvalidInput: if a shape, range or finiteness check fails; the message says what to
            change.
    """

    __slots__ = ("_z", "_known", "_res", "_origin", "_friction", "_slippery", "name", "_features")

    def __init__(
        self,
        elevation: ArrayLike,
        resolution: float,
        origin: ArrayLike = (0.0, 0.0),
        *,
        friction: ArrayLike | None = None,
        slippery: ArrayLike | None = None,
        name: str = "",
        features: Mapping[str, Any] | None = None,
    ) -> None:
        try:
            z = np.array(elevation, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(
                "elevation must be a 2-D array of numbers (NaN for unknown cells)"
            ) from None
        if z.ndim != 2:
            raise InvalidInput(
                f"elevation must be 2-D [row = y, col = x], got {z.ndim}-D with shape {z.shape}"
                "; reshape it to (rows, cols)"
            )
        if z.shape[0] < 2 or z.shape[1] < 2:
            raise InvalidInput(
                f"elevation must have at least 2 x 2 cells for interpolation, got {z.shape}"
            )
        if np.any(np.isinf(z)):
            raise InvalidInput(
                "elevation contains +-inf; use NaN for unknown cells and finite heights elsewhere"
            )
        known = ~np.isnan(z)
        if not known.any():
            raise InvalidInput(
                f"elevation is all NaN (shape {z.shape}): at least one cell must be known"
            )
        self._z = _readonly(z)
        self._known = _readonly(known)
        self._res = _finite_float(resolution, "resolution [m]", positive=True)
        self._origin = _pair(origin, "origin [m]")

        if friction is None:
            mu = np.full(z.shape, DEFAULT_FRICTION)
        else:
            try:
                mu = np.array(np.broadcast_to(np.asarray(friction, dtype=float), z.shape))
            except (TypeError, ValueError):
                raise InvalidInput(
                    f"friction must be a number or an array of shape {z.shape} (the elevation's)"
                    f", got shape {np.shape(friction)}"
                ) from None
            if not np.all(np.isfinite(mu)) or np.any(mu < 0.0):
                raise InvalidInput("friction must be finite and >= 0 in every cell")
        self._friction = _readonly(mu)

        if slippery is None:
            sl = np.zeros(z.shape, dtype=bool)
        else:
            raw = np.asarray(slippery)
            if raw.dtype != bool:
                if raw.dtype.kind not in "iuf" or not np.all((raw == 0) | (raw == 1)):
                    raise InvalidInput("slippery must be bool (or 0/1) in every cell")
            try:
                sl = np.array(np.broadcast_to(raw.astype(bool), z.shape))
            except ValueError:
                raise InvalidInput(
                    f"slippery must be a bool or an array of shape {z.shape} (the elevation's)"
                    f", got shape {raw.shape}"
                ) from None
        self._slippery = _readonly(sl)

        if not isinstance(name, str):
            raise InvalidInput(f"name must be a string, got {type(name).__name__}")
        self.name = name
        self._features = _freeze_features(features)

    def __reduce__(self) -> tuple[Any, ...]:
        # Rebuild through the constructor so copies and pickles stay validated and read-only.
        return (
            _rebuild,
            (
                self._z,
                self._res,
                self._origin,
                self._friction,
                self._slippery,
                self.name,
                self._features,
            ),
        )

    def __setattr__(self, key: str, value: Any) -> None:
        if hasattr(self, "_features"):  # fully constructed: refuse mutation
            raise AttributeError(f"Terrain is immutable; cannot set {key!r} (use with_*())")
        object.__setattr__(self, key, value)

    # -----------------------------------------------------------------------------------------
    # grid description
    # -----------------------------------------------------------------------------------------

    @property
    def elevation(self) -> FloatArray:
        """Heights ``(rows, cols)`` [m] at cell centres, NaN where unknown (read-only)."""
        return self._z

    @property
    def known(self) -> NDArray[np.bool_]:
        """``(rows, cols)`` bool, True where the elevation is known (read-only)."""
        return self._known

    @property
    def friction(self) -> FloatArray:
        """Coulomb friction coefficient ``(rows, cols)`` [-] (read-only)."""
        return self._friction

    @property
    def slippery(self) -> NDArray[np.bool_]:
        """``(rows, cols)`` bool, True where the ground is slippery (read-only)."""
        return self._slippery

    @property
    def features(self) -> dict[str, Any]:
        """Metadata about the terrain's content, e.g. ``{"kind": "boulders", "rocks": ...}``."""
        return self._features

    @property
    def resolution(self) -> float:
        """Cell side [m]."""
        return self._res

    @property
    def origin(self) -> tuple[float, float]:
        """World position ``(x, y)`` [m] of the centre of cell ``[0, 0]``."""
        return self._origin

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(rows, cols)`` = ``(ny, nx)``."""
        return (int(self._z.shape[0]), int(self._z.shape[1]))

    @property
    def x(self) -> FloatArray:
        """World x [m] of the cell centres of each column, ``(cols,)``, ascending."""
        return self._origin[0] + np.arange(self._z.shape[1]) * self._res

    @property
    def y(self) -> FloatArray:
        """World y [m] of the cell centres of each row, ``(rows,)``, ascending."""
        return self._origin[1] + np.arange(self._z.shape[0]) * self._res

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] of the cell centres: the area queries accept."""
        ox, oy = self._origin
        rows, cols = self.shape
        return (ox, ox + (cols - 1) * self._res, oy, oy + (rows - 1) * self._res)

    @property
    def known_fraction(self) -> float:
        """Fraction of cells whose elevation is known [-]."""
        return float(self._known.mean())

    def z_range(self) -> tuple[float, float]:
        """``(min, max)`` of the known elevation [m]."""
        return float(np.nanmin(self._z)), float(np.nanmax(self._z))

    def __repr__(self) -> str:
        xmin, xmax, ymin, ymax = self.bounds
        zmin, zmax = self.z_range()
        label = f"{self.name!r}, " if self.name else ""
        return (
            f"Terrain({label}shape={self.shape} [rows=y, cols=x], resolution={self._res:g} m, "
            f"x=[{xmin:g}, {xmax:g}] m, y=[{ymin:g}, {ymax:g}] m, "
            f"known={100.0 * self.known_fraction:.1f}%, z=[{zmin:.3g}, {zmax:.3g}] m)"
        )

    # -----------------------------------------------------------------------------------------
    # point queries
    # -----------------------------------------------------------------------------------------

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

    # -----------------------------------------------------------------------------------------
    # grid analysis
    # -----------------------------------------------------------------------------------------

    def gradient_grid(self) -> tuple[FloatArray, FloatArray]:
        """Per-cell surface gradient by :func:`numpy.gradient` (central inside, one-sided at edges).

        Returns:
            ``(dz_dx, dz_dy)``, each ``(rows, cols)`` [m/m]; NaN next to unknown cells.
        """
        dz_dy, dz_dx = np.gradient(self._z, self._res)
        return dz_dx, dz_dy

    def slope_grid(self) -> FloatArray:
        """Per-cell slope angle [rad] from :meth:`gradient_grid`, ``(rows, cols)``."""
        gx, gy = self.gradient_grid()
        return np.arctan(np.hypot(gx, gy))

    def roughness(self, window: float = 0.5, min_known: float = 0.5) -> FloatArray:
        """Per-cell roughness [m]: residual std-dev of a least-squares plane over a window.

        For every cell, a plane ``z = a + b x + c y`` is fitted to the known cells of the square
        window of ``2k + 1`` cells per side around it, ``k = max(1, round(window / (2 res)))``
        (so the window's cell centres span ``window`` metres), truncated at the map border.
        The roughness is ``sqrt(sum(residual^2) / (n - 3))`` over the ``n`` known cells of the
        window: an unbiased estimate of the std-dev of noise around a plane. Slopes are thus not
        roughness; steps, rocks and noise are.

        The fit is closed-form from window sums of the moments of x, y and z (separable box
        filters, ``scipy.ndimage.correlate1d``), so a 400 x 400 grid takes a few tens of
        milliseconds. Residual variances below 1e-12 of the window's height variance (rounding
        error) are reported as 0, so exact planes and steps-free windows give exactly 0.

        Args:
            window: side of the square window [m], > 0.
            min_known: fraction of the window's on-map cells that must be known [-], in (0, 1];
                1.0 makes any unknown cell in the window give NaN.

        Returns:
            ``(rows, cols)`` roughness [m]; NaN at unknown cells, where less than ``min_known``
            of the window is known, and where the known cells do not determine a plane.

        Raises:
            InvalidInput: if ``window`` or ``min_known`` is out of range.
        """
        from scipy.ndimage import correlate1d

        window = _finite_float(window, "window [m]", positive=True)
        min_known = _finite_float(min_known, "min_known", positive=True)
        if min_known > 1.0:
            raise InvalidInput(f"min_known must be in (0, 1], got {min_known}")
        k = max(1, int(round(window / (2.0 * self._res))))
        size = 2 * k + 1
        rows, cols = self.shape
        known = self._known
        m = known.astype(float)
        cy, cx = np.mgrid[0:rows, 0:cols].astype(float)
        cx -= 0.5 * (cols - 1)
        cy -= 0.5 * (rows - 1)
        # Removing any global plane changes no local plane-fit residual but improves conditioning.
        z = np.where(known, self._z, 0.0)
        a = np.stack([np.ones(int(known.sum())), cx[known], cy[known]], axis=1)
        coef = np.linalg.lstsq(a, self._z[known], rcond=None)[0]
        z = np.where(known, z - (coef[0] + coef[1] * cx + coef[2] * cy), 0.0)
        x = cx * m
        y = cy * m

        ones = np.ones(size)

        def box(arr: FloatArray) -> FloatArray:
            # Direct window sums: unlike a running sum, the error does not grow with the grid.
            rows_summed = correlate1d(arr, ones, axis=0, mode="constant", cval=0.0)
            return correlate1d(rows_summed, ones, axis=1, mode="constant", cval=0.0)

        s1 = box(m)
        on_map = box(np.ones_like(m))
        with np.errstate(divide="ignore", invalid="ignore"):
            mx, my, mz = box(x) / s1, box(y) / s1, box(z) / s1
            cxx = box(x * cx) / s1 - mx * mx
            cyy = box(y * cy) / s1 - my * my
            cxy = box(x * cy) / s1 - mx * my
            cxz = box(x * z) / s1 - mx * mz
            cyz = box(y * z) / s1 - my * mz
            czz = box(z * z) / s1 - mz * mz
            det = cxx * cyy - cxy * cxy
            b = (cyy * cxz - cxy * cyz) / det
            c = (cxx * cyz - cxy * cxz) / det
            var = czz - b * cxz - c * cyz
            # Residuals below 1e-12 of the window's height variance are rounding: flush them.
            var = np.where(var <= 1e-12 * czz, 0.0, var)
            n = np.rint(s1)
            out = np.sqrt(var * n / (n - 3.0))
        ok = known & (n > 3.0) & (det > 1e-9) & (s1 >= min_known * on_map - 1e-12)
        return np.where(ok, out, np.nan)

    # -----------------------------------------------------------------------------------------
    # derived terrains
    # -----------------------------------------------------------------------------------------

    def _replace(self, **changes: Any) -> Terrain:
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
        return Terrain(**kw)

    def with_elevation(self, elevation: ArrayLike) -> Terrain:
        """Return a copy with new heights [m] (same grid, layers, name and features).

        Raises:
            InvalidInput: if ``elevation`` does not have this terrain's shape, or is invalid.
        """
        z = np.asarray(elevation, dtype=float)
        if z.shape != self.shape:
            raise InvalidInput(f"elevation must have shape {self.shape}, got {z.shape}")
        return self._replace(elevation=z)

    def with_unknown(self, mask: ArrayLike) -> Terrain:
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
    ) -> Terrain:
        """Return a copy with a new ``friction`` and/or ``slippery`` layer (scalar or per-cell).

        Raises:
            InvalidInput: if a layer has the wrong shape or values.
        """
        return self._replace(
            friction=self._friction if friction is None else friction,
            slippery=self._slippery if slippery is None else slippery,
        )

    def crop(self, center: ArrayLike, radius: float) -> Terrain:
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

    def clip(self, bounds: ArrayLike) -> Terrain:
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

    def coarsen(self, factor: int) -> Terrain:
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

    # -----------------------------------------------------------------------------------------
    # IO
    # -----------------------------------------------------------------------------------------

    def save(self, path: PathLike) -> None:
        """Write every field to a NumPy ``.npz`` file (``.npz`` is appended if missing).

        Array-valued features are stored as arrays (exact); the other features must be
        JSON-serialisable (tuples come back as lists).

        Args:
            path: file to write.

        Raises:
            InvalidInput: if a feature cannot be stored.
        """
        arrays: dict[str, Any] = {}
        plain: dict[str, Any] = {}
        for key, value in self._features.items():
            if isinstance(value, np.ndarray):
                if value.dtype.kind not in "biufcUS":
                    raise InvalidInput(f"feature {key!r} has dtype {value.dtype}; cannot save it")
                arrays[f"feature:{key}"] = value
            else:
                plain[key] = value
        try:
            features_json = json.dumps(plain, default=_json_default)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"features must be arrays or JSON-serialisable: {exc}") from None
        np.savez(
            path,
            format=np.array(_NPZ_FORMAT),
            elevation=self._z,
            resolution=np.array(self._res),
            origin=np.array(self._origin),
            friction=self._friction,
            slippery=self._slippery,
            name=np.array(self.name),
            features_json=np.array(features_json),
            **arrays,
        )

    @classmethod
    def load(cls, path: PathLike) -> Terrain:
        """Read a terrain written by :meth:`save`.

        Args:
            path: ``.npz`` file.

        Returns:
            The terrain, equal field by field to the one saved.

        Raises:
            InvalidInput: if the file is not a terrain file or its content is invalid.
            FileNotFoundError: if ``path`` does not exist.
        """
        with np.load(path, allow_pickle=False) as data:
            missing = {"elevation", "resolution", "origin", "features_json"} - set(data.files)
            if missing:
                raise InvalidInput(
                    f"{os.fspath(path)!r} is not a terrain file (missing {sorted(missing)}); "
                    "write it with Terrain.save"
                )
            features: dict[str, Any] = json.loads(str(data["features_json"]))
            for key in data.files:
                if key.startswith("feature:"):
                    features[key.removeprefix("feature:")] = data[key]
            return cls(
                data["elevation"],
                float(data["resolution"]),
                tuple(data["origin"].tolist()),
                friction=data["friction"] if "friction" in data.files else None,
                slippery=data["slippery"] if "slippery" in data.files else None,
                name=str(data["name"]) if "name" in data.files else "",
                features=features,
            )

    def save_png(
        self, path: PathLike, z_min: float | None = None, z_max: float | None = None
    ) -> None:
        """Write the elevation as a 16-bit grayscale PNG heightmap.

        Pixel value ``v`` in [0, 65535] maps linearly to ``z_min + v / 65535 (z_max - z_min)``.
        Image row 0 is the top of the picture, i.e. the largest y (rows are flipped). The PNG
        keeps neither resolution, origin, layers nor the unknown mask: unknown cells are written
        as 0 and so come back as ``z_min``.

        Args:
            path: file to write.
            z_min: height of pixel value 0 [m]; default the lowest known height.
            z_max: height of pixel value 65535 [m]; default the highest known height.

        Raises:
            InvalidInput: if ``z_max <= z_min`` would not hold or known heights fall outside
                ``[z_min, z_max]``.
        """
        from PIL import Image

        lo, hi = self.z_range()
        z_min = lo if z_min is None else _finite_float(z_min, "z_min [m]")
        z_max = hi if z_max is None else _finite_float(z_max, "z_max [m]")
        if z_max <= z_min:
            if z_max == z_min == hi:  # a flat terrain and default range
                z_max = z_min + 1.0
            else:
                raise InvalidInput(f"z_max ({z_max} m) must exceed z_min ({z_min} m)")
        tol = 1e-9 * (z_max - z_min)
        if lo < z_min - tol or hi > z_max + tol:
            raise InvalidInput(
                f"known heights span [{lo:.4g}, {hi:.4g}] m, outside [z_min, z_max] = "
                f"[{z_min:.4g}, {z_max:.4g}] m; widen the range"
            )
        scaled = (self._z - z_min) / (z_max - z_min) * 65535.0
        pix = np.where(self._known, np.rint(np.clip(scaled, 0.0, 65535.0)), 0.0)
        Image.fromarray(pix[::-1].astype(np.uint16)).save(path, format="PNG")

    @classmethod
    def load_png(
        cls,
        path: PathLike,
        resolution: float,
        origin: ArrayLike = (0.0, 0.0),
        z_min: float = 0.0,
        z_max: float = 1.0,
    ) -> Terrain:
        """Read a grayscale PNG heightmap (8- or 16-bit; image top row = largest y).

        Args:
            path: image file.
            resolution: cell side [m].
            origin: world position ``(x, y)`` [m] of the centre of the BOTTOM-LEFT pixel.
            z_min: height of the darkest value (0) [m].
            z_max: height of the brightest value (255 or 65535) [m].

        Returns:
            A fully known terrain named after the file.

        Raises:
            InvalidInput: if the image is not grayscale or the arguments are invalid.
            FileNotFoundError: if ``path`` does not exist.
        """
        from PIL import Image

        z_min = _finite_float(z_min, "z_min [m]")
        z_max = _finite_float(z_max, "z_max [m]")
        if z_max <= z_min:
            raise InvalidInput(f"z_max ({z_max} m) must exceed z_min ({z_min} m)")
        with Image.open(path) as img:
            mode = img.mode
            if mode == "L":
                full = 255.0
            elif mode in ("I;16", "I;16B", "I;16L", "I"):
                full = 65535.0
            else:
                raise InvalidInput(
                    f"{os.fspath(path)!r} is a {mode!r} image; convert it to 8- or 16-bit "
                    "grayscale first"
                )
            pix = np.asarray(img, dtype=float)
        z = z_min + pix[::-1] / full * (z_max - z_min)
        return cls(z, resolution, origin, name=os.path.basename(os.fspath(path)))

    # -----------------------------------------------------------------------------------------
    # generators
    # -----------------------------------------------------------------------------------------

    @classmethod
    def from_array(
        cls,
        z: ArrayLike,
        resolution: float = 1.0,
        origin: ArrayLike = (0.0, 0.0),
        *,
        friction: ArrayLike | None = None,
        slippery: ArrayLike | None = None,
        name: str = "",
        features: Mapping[str, Any] | None = None,
    ) -> Terrain:
        """Terrain from heights ``z[row = y, col = x]`` [m] (NaN = unknown).

        Args:
            z: ``(rows, cols)`` heights [m] at cell centres.
            resolution: cell side [m].
            origin: world position ``(x, y)`` [m] of the centre of cell ``z[0, 0]``.
            friction: optional friction layer (scalar or ``(rows, cols)``) [-].
            slippery: optional slippery layer (scalar or ``(rows, cols)``).
            name: label.
            features: metadata.

        Returns:
            The validated terrain.

        Raises:
            InvalidInput: see :class:`Terrain`.
        """
        return cls(
            z,
            resolution,
            origin,
            friction=friction,
            slippery=slippery,
            name=name,
            features=features,
        )

    @staticmethod
    def _grid(
        size: ArrayLike, resolution: float, center: ArrayLike
    ) -> tuple[FloatArray, FloatArray, tuple[float, float]]:
        """World coordinate grids (X, Y) [m] and origin of a generator's terrain."""
        sx, sy = _pair(size, "size [m]", positive=True)
        res = _finite_float(resolution, "resolution [m]", positive=True)
        cx, cy = _pair(center, "center [m]")
        nx, ny = round(sx / res) + 1, round(sy / res) + 1
        if nx < 2 or ny < 2:
            raise InvalidInput(
                f"size ({sx:g}, {sy:g}) m is too small for resolution {res:g} m: the grid needs "
                "at least 2 x 2 cells"
            )
        if nx * ny > _MAX_CELLS:
            raise InvalidInput(
                f"size ({sx:g}, {sy:g}) m at resolution {res:g} m needs {nx} x {ny} cells "
                f"(> {_MAX_CELLS}); use a coarser resolution or a smaller size"
            )
        origin = (cx - 0.5 * (nx - 1) * res, cy - 0.5 * (ny - 1) * res)
        gx = origin[0] + np.arange(nx) * res
        gy = origin[1] + np.arange(ny) * res
        xx, yy = np.meshgrid(gx, gy)  # (ny, nx): row = y, col = x
        return xx, yy, origin

    @classmethod
    def flat(
        cls,
        size: ArrayLike = (20.0, 20.0),
        resolution: float = 0.05,
        height: float = 0.0,
        center: ArrayLike = (0.0, 0.0),
    ) -> Terrain:
        """Level ground at ``height`` [m].

        Args:
            size: extent ``(x, y)`` [m] of the cell centres.
            resolution: cell side [m].
            height: ground height [m].
            center: world position ``(x, y)`` [m] of the grid's centre.

        Returns:
            The terrain, features ``{"kind": "flat", "height": height}``.

        Raises:
            InvalidInput: if an argument is not finite or positive where required.
        """
        h = _finite_float(height, "height [m]")
        xx, _, origin = cls._grid(size, resolution, center)
        return cls(
            np.full(xx.shape, h),
            resolution,
            origin,
            name="flat",
            features={"kind": "flat", "height": h},
        )

    @classmethod
    def ledge(
        cls,
        height: float = 0.5,
        distance: float = 3.0,
        angle: float = 0.0,
        size: ArrayLike = (20.0, 20.0),
        resolution: float = 0.05,
        center: ArrayLike = (0.0, 0.0),
    ) -> Terrain:
        """Build a straight step of ``height`` [m]: flat ground at 0, then a plateau.

        The edge is the line ``{p : p . n = distance}`` with ``n = (cos angle, sin angle)``
        (world frame, p relative to the world origin, not to ``center``). A cell is at
        ``height`` where its centre has ``p . n > distance`` (strictly, with a 1e-9 cell
        tolerance so cells on the line count as ground), else at 0. With ``angle = 0`` the
        ground is exactly 0 for ``x <= distance`` and exactly ``height`` for
        ``x >= distance + resolution``: the face is one cell wide in the interpolated surface
        (a steep ramp between the last ground and the first plateau cell centres). A negative
        ``height`` is a drop.

        Args:
            height: plateau height relative to the ground [m].
            distance: signed distance from the world origin to the edge along ``n`` [m].
            angle: direction ``n`` the robot climbs in [rad] (0: edge parallel to y).
            size: extent ``(x, y)`` [m] of the cell centres.
            resolution: cell side [m].
            center: world position ``(x, y)`` [m] of the grid's centre.

        Returns:
            The terrain, features ``{"kind": "ledge", "height", "distance", "angle",
            "normal": [nx, ny]}``.

        Raises:
            InvalidInput: if an argument is not finite or positive where required.
        """
        h = _finite_float(height, "height [m]")
        d = _finite_float(distance, "distance [m]")
        a = _finite_float(angle, "angle [rad]")
        xx, yy, origin = cls._grid(size, resolution, center)
        n = (math.cos(a), math.sin(a))
        proj = xx * n[0] + yy * n[1]
        z = np.where(proj > d + _EDGE_TOL * float(resolution), h, 0.0)
        return cls(
            z,
            resolution,
            origin,
            name="ledge",
            features={"kind": "ledge", "height": h, "distance": d, "angle": a, "normal": list(n)},
        )

    @classmethod
    def ramp(
        cls,
        angle: float,
        start: float = 0.0,
        direction: float = 0.0,
        size: ArrayLike = (20.0, 20.0),
        resolution: float = 0.05,
        center: ArrayLike = (0.0, 0.0),
    ) -> Terrain:
        """Flat ground that turns into an inclined plane: ``z = tan(angle) max(0, p . d - start)``.

        ``d = (cos direction, sin direction)`` is the uphill direction (world frame). The slope
        is exactly ``angle`` beyond the kink line ``p . d = start`` (and 0 before it); a
        negative ``angle`` makes a downhill ramp.

        Args:
            angle: ramp inclination [rad], in (-pi/2, pi/2).
            start: signed distance from the world origin to the kink along ``d`` [m].
            direction: uphill heading ``d`` [rad] (0: climbing along +x).
            size: extent ``(x, y)`` [m] of the cell centres.
            resolution: cell side [m].
            center: world position ``(x, y)`` [m] of the grid's centre.

        Returns:
            The terrain, features ``{"kind": "ramp", "angle", "start", "direction"}``.

        Raises:
            InvalidInput: if an argument is not finite or ``|angle| >= pi/2``.
        """
        a = _finite_float(angle, "angle [rad]")
        if abs(a) >= 0.5 * math.pi:
            raise InvalidInput(f"ramp angle must be within (-pi/2, pi/2) rad, got {a}")
        s = _finite_float(start, "start [m]")
        dr = _finite_float(direction, "direction [rad]")
        xx, yy, origin = cls._grid(size, resolution, center)
        along = xx * math.cos(dr) + yy * math.sin(dr) - s
        z = math.tan(a) * np.maximum(along, 0.0)
        return cls(
            z,
            resolution,
            origin,
            name="ramp",
            features={"kind": "ramp", "angle": a, "start": s, "direction": dr},
        )

    @classmethod
    def boulders(
        cls,
        density: float = 0.05,
        sizes: tuple[float, float] = (0.3, 0.8),
        seed: int | None = 0,
        size: ArrayLike = (20.0, 20.0),
        resolution: float = 0.05,
        center: ArrayLike = (0.0, 0.0),
        rocks: Sequence[Sequence[float]] | ArrayLike | None = None,
        clear: Sequence[Sequence[float]] | ArrayLike | None = None,
        height_ratio: float = 0.5,
    ) -> Terrain:
        """Build a boulder field on flat ground at 0: half-ellipsoid rocks, overlaps take the max.

        A rock of diameter ``D`` and height ``h`` centred at ``(x0, y0)`` is
        ``z = h sqrt(1 - (r / (D/2))^2)`` for ``r = |p - (x0, y0)| < D/2``.
        ``round(density * area)`` random rocks are drawn with a ``numpy`` Generator seeded by
        ``seed`` (``area`` = the cell-centre rectangle): centres uniform over the map,
        diameters uniform in ``sizes``, heights ``height_ratio * D``. Random rocks whose
        footprint touches a ``clear`` disc are dropped (so the density outside the discs is
        unchanged). Explicit ``rocks`` are added IN ADDITION to the random ones and ignore
        ``clear``; pass ``density=0`` for explicit rocks only.

        Args:
            density: random rocks per square metre [1/m^2], >= 0.
            sizes: ``(min, max)`` rock diameter [m], 0 < min <= max.
            seed: random seed (``None``: not reproducible).
            size: extent ``(x, y)`` [m] of the cell centres.
            resolution: cell side [m].
            center: world position ``(x, y)`` [m] of the grid's centre.
            rocks: explicit rocks ``(m, 4)``: ``x, y`` [m], diameter [m] > 0, height [m] > 0.
            clear: discs ``(k, 3)`` kept free of random rocks: ``x, y, radius`` [m].
            height_ratio: random rock height / diameter [-], > 0.

        Returns:
            The terrain, features ``{"kind": "boulders", "rocks": (n, 4) array of x, y,
            diameter, height (random ones first), "density", "seed"}``.

        Raises:
            InvalidInput: if an argument is out of range or has the wrong shape.
        """
        dens = _finite_float(density, "density [1/m^2]", nonneg=True)
        dmin, dmax = _pair(sizes, "sizes [m]", positive=True)
        if dmin > dmax:
            raise InvalidInput(f"sizes must be (min, max) with min <= max, got ({dmin}, {dmax})")
        ratio = _finite_float(height_ratio, "height_ratio", positive=True)
        explicit = cls._table(rocks, 4, "rocks (x, y, diameter, height)")
        if np.any(explicit[:, 2:] <= 0.0):
            raise InvalidInput("rocks must have diameter > 0 and height > 0 [m]")
        discs = cls._table(clear, 3, "clear (x, y, radius)")
        if np.any(discs[:, 2] < 0.0):
            raise InvalidInput("clear disc radii must be >= 0 [m]")

        xx, yy, origin = cls._grid(size, resolution, center)
        res = float(resolution)
        xmin, xmax = float(xx[0, 0]), float(xx[0, -1])
        ymin, ymax = float(yy[0, 0]), float(yy[-1, 0])
        rng = np.random.default_rng(seed)
        n = int(round(dens * (xmax - xmin) * (ymax - ymin)))
        px = rng.uniform(xmin, xmax, n)
        py = rng.uniform(ymin, ymax, n)
        dia = rng.uniform(dmin, dmax, n)
        random = np.stack([px, py, dia, ratio * dia], axis=1)
        if len(discs) and n:
            gap = np.hypot(px[:, None] - discs[:, 0], py[:, None] - discs[:, 1])
            keep = np.all(gap >= discs[:, 2] + 0.5 * dia[:, None], axis=1)
            random = random[keep]
        table = np.concatenate([random, explicit])

        z = np.zeros(xx.shape)
        rows, cols = z.shape
        for x0, y0, d, h in table:
            rad = 0.5 * d
            c0 = max(0, math.ceil((x0 - rad - origin[0]) / res))
            c1 = min(cols - 1, math.floor((x0 + rad - origin[0]) / res))
            r0 = max(0, math.ceil((y0 - rad - origin[1]) / res))
            r1 = min(rows - 1, math.floor((y0 + rad - origin[1]) / res))
            if c0 > c1 or r0 > r1:
                continue
            sub = (slice(r0, r1 + 1), slice(c0, c1 + 1))
            q = ((xx[sub] - x0) ** 2 + (yy[sub] - y0) ** 2) / (rad * rad)
            dome = h * np.sqrt(np.maximum(1.0 - q, 0.0))
            np.maximum(z[sub], dome, out=z[sub])
        return cls(
            z,
            resolution,
            origin,
            name="boulders",
            features={"kind": "boulders", "rocks": table, "density": dens, "seed": seed},
        )

    @staticmethod
    def _table(rows: Any, width: int, name: str) -> FloatArray:
        if rows is None:
            return np.zeros((0, width))
        try:
            arr = np.asarray(rows, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(f"{name} must be a list of {width}-tuples of numbers") from None
        if arr.size == 0:
            return np.zeros((0, width))
        if arr.ndim == 1 and arr.shape[0] == width:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != width:
            raise InvalidInput(f"{name} must have shape (n, {width}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(f"{name} must be finite")
        return arr

    @classmethod
    def crater(
        cls,
        radius: float = 3.0,
        depth: float = 0.8,
        rim_height: float = 0.3,
        center_xy: ArrayLike = (0.0, 0.0),
        size: ArrayLike = (20.0, 20.0),
        resolution: float = 0.05,
        center: ArrayLike = (0.0, 0.0),
    ) -> Terrain:
        """Build an impact crater on flat ground at 0: a parabolic bowl inside a raised rim.

        With ``r`` the distance to ``center_xy`` and ``R = radius``::

            z = -depth + (depth + rim_height) (r / R)^2          for r <= R
            z = rim_height exp(-((r - R) / w)^2 / 2), w = R / 3   for r > R

        so the floor is at ``-depth``, the rim crest at ``rim_height`` on the circle ``r = R``
        (a sharp crest), and the outer flank decays smoothly to 0 (below 1 % of the rim height
        beyond ``r = 2 R``).

        Args:
            radius: rim radius ``R`` [m], > 0.
            depth: floor depth below the surrounding ground [m], >= 0.
            rim_height: rim crest height above the surrounding ground [m], >= 0.
            center_xy: world position ``(x, y)`` [m] of the crater's centre.
            size: extent ``(x, y)`` [m] of the cell centres.
            resolution: cell side [m].
            center: world position ``(x, y)`` [m] of the grid's centre.

        Returns:
            The terrain, features ``{"kind": "crater", "radius", "depth", "rim_height",
            "center_xy": [x, y]}``.

        Raises:
            InvalidInput: if an argument is not finite or out of range.
        """
        rr = _finite_float(radius, "radius [m]", positive=True)
        dp = _finite_float(depth, "depth [m]", nonneg=True)
        rim = _finite_float(rim_height, "rim_height [m]", nonneg=True)
        ccx, ccy = _pair(center_xy, "center_xy [m]")
        xx, yy, origin = cls._grid(size, resolution, center)
        r = np.hypot(xx - ccx, yy - ccy)
        w = rr / 3.0
        inside = -dp + (dp + rim) * (r / rr) ** 2
        outside = rim * np.exp(-0.5 * ((r - rr) / w) ** 2)
        z = np.where(r <= rr, inside, outside)
        return cls(
            z,
            resolution,
            origin,
            name="crater",
            features={
                "kind": "crater",
                "radius": rr,
                "depth": dp,
                "rim_height": rim,
                "center_xy": [ccx, ccy],
            },
        )


def _rebuild(
    elevation: np.ndarray,
    resolution: float,
    origin: tuple[float, float],
    friction: np.ndarray,
    slippery: np.ndarray,
    name: str,
    features: dict[str, Any],
) -> Terrain:
    """Unpickle a :class:`Terrain` (see ``Terrain.__reduce__``)."""
    return Terrain(
        elevation,
        resolution,
        origin,
        friction=friction,
        slippery=slippery,
        name=name,
        features=features,
    )
