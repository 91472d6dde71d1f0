"""What every part of :class:`~athlete_opt.terrain.Terrain` shares: types, tolerance, checkers."""

from __future__ import annotations

import math
import os
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from athlete_opt.errors import InvalidInput

_EDGE_TOL = 1e-9
"""Tolerance, in cells, for "on the map" and "on the ledge edge" comparisons [-]."""

Outside = Literal["raise", "nan"]
FloatArray = NDArray[np.float64]
PathLike = str | os.PathLike[str]


class GridFields:
    """The fields of a :class:`~athlete_opt.terrain.Terrain` that its parts read (a base, no state).

    The terrain's validating constructor sets them: heights ``_z`` [m] (NaN where unknown), the
    ``_known`` mask, the ``_friction`` [-] and ``_slippery`` layers, the cell side ``_res`` [m],
    the ``_origin`` [m] of cell ``[0, 0]``, the ``name`` and the ``_features``; the terrain's
    properties :attr:`x`, :attr:`y`, :attr:`bounds` and :attr:`shape` describe the cell centres.
    """

    __slots__ = ()

    _z: FloatArray
    _known: NDArray[np.bool_]
    _friction: FloatArray
    _slippery: NDArray[np.bool_]
    _res: float
    _origin: tuple[float, float]
    _features: dict[str, Any]
    name: str
    x: FloatArray
    y: FloatArray
    bounds: tuple[float, float, float, float]
    shape: tuple[int, int]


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
