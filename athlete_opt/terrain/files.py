"""Terrain files: the ``.npz`` format that keeps every field, and 8/16-bit PNG heightmaps."""

from __future__ import annotations

import json
import os
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain._common import GridFields, PathLike, _finite_float

__all__ = ["TerrainFiles"]

_NPZ_FORMAT = 1


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


class TerrainFiles(GridFields):
    """Saving and loading :class:`~athlete_opt.terrain.Terrain` (a base of it, no state).

    ``load`` and ``load_png`` build the terrain through its validating constructor.
    """

    __slots__ = ()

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
    def load(cls, path: PathLike) -> Self:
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
    ) -> Self:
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
