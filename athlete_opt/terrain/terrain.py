"""The terrain: an immutable elevation grid with an unknown mask and per-cell ground layers.

A :class:`Terrain` is a regular grid of heights in the world frame (x forward, y left, z up,
metres). ``elevation[row, col]`` is the height [m] at the CENTRE of cell ``(row, col)``, whose
position is::

    x = origin[0] + col * resolution        y = origin[1] + row * resolution

so rows run along +y and columns along +x, both ascending. Unknown cells are NaN in
``elevation`` and ``False`` in :attr:`Terrain.known`. Two optional per-cell layers describe the
ground: ``friction`` (Coulomb coefficient mu, default 0.8) and ``slippery`` (bool, default False).

Terrains are immutable: every array is stored as a read-only copy. What a terrain answers and
builds lives in its bases, one concept each: point queries (:mod:`.queries`), per-cell analysis
(:mod:`.analysis`), derived terrains (:mod:`.derived`), files (:mod:`.files`) and generators
(:mod:`.generators`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain._common import FloatArray, _finite_float, _pair, _readonly
from athlete_opt.terrain.analysis import GridAnalysis
from athlete_opt.terrain.derived import DerivedTerrains
from athlete_opt.terrain.files import TerrainFiles
from athlete_opt.terrain.generators import TerrainGenerators
from athlete_opt.terrain.queries import PointQueries

__all__ = ["DEFAULT_FRICTION", "Terrain"]

DEFAULT_FRICTION = 0.8
"""Coulomb friction coefficient used where no ``friction`` layer is given [-]."""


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


class Terrain(PointQueries, GridAnalysis, DerivedTerrains, TerrainFiles, TerrainGenerators):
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


# Pickles name the package (``athlete_opt.terrain._rebuild``), as before the package was split:
# terrains pickled by an earlier version load, and new pickles are byte for byte the same.
_rebuild.__module__ = "athlete_opt.terrain"
