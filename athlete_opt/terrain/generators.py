"""Terrain generators: from an array, and the reference scenarios (flat, ledge, ramp, ...).

Scenario generators (:meth:`Terrain.flat`, :meth:`Terrain.ledge`, :meth:`Terrain.ramp`,
:meth:`Terrain.boulders`, :meth:`Terrain.crater`) build grids of ``size`` [m] centred on
``center``, with ``round(size / resolution) + 1`` cells per axis so that ``center`` and the
borders ``center +- size / 2`` land on cell centres (when ``size / resolution`` is an even
integer).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike

from athlete_opt.errors import InvalidInput
from athlete_opt.terrain._common import _EDGE_TOL, FloatArray, _finite_float, _pair

__all__ = ["TerrainGenerators"]

_MAX_CELLS = 50_000_000
"""Largest grid a generator will build (about 400 MB of float64) [-]."""
MAX_HEIGHT = 1e4
"""Largest magnitude of a height, depth or rock size a generator accepts [m] (10 km)."""
MAX_COORDINATE = 1e6
"""Largest magnitude of a position, distance or radius a generator accepts [m] (1000 km)."""
MAX_SIZE = 1e5
"""Largest side of a generated map [m] (100 km)."""
RESOLUTION_RANGE = (1e-3, 100.0)
"""Cell sides a generator accepts [m]: 1 mm to 100 m."""
MAX_ANGLE = 2.0 * math.pi
"""Largest magnitude of an angle argument [rad] (one turn: a larger one is usually degrees)."""
MAX_DENSITY = 100.0
"""Largest boulder density [1/m^2]."""
MAX_ROCKS = 1_000_000
"""Largest number of rocks in a boulder field (random and explicit) [-]."""


def _bounded(value: Any, name: str, limit: float, what: str, **kw: bool) -> float:
    """A finite number of magnitude at most ``limit`` (``kw``: positive / nonneg)."""
    v = _finite_float(value, name, **kw)
    if abs(v) > limit:
        raise InvalidInput(
            f"{name} = {v:g} is beyond the sane range: |{name.split(' ')[0]}| <= {limit:g} ({what})"
        )
    return v


def _height(value: Any, name: str, **kw: bool) -> float:
    return _bounded(value, name, MAX_HEIGHT, "a height, depth or rock size [m]", **kw)


def _coordinate(value: Any, name: str, **kw: bool) -> float:
    return _bounded(value, name, MAX_COORDINATE, "a position or distance [m]", **kw)


def _angle(value: Any, name: str) -> float:
    return _bounded(value, name, MAX_ANGLE, "an angle in radians: degrees passed?")


def _resolution(value: Any) -> float:
    res = _finite_float(value, "resolution [m]", positive=True)
    lo, hi = RESOLUTION_RANGE
    if not lo <= res <= hi:
        raise InvalidInput(
            f"resolution = {res:g} m is beyond the sane range [{lo:g}, {hi:g}] m (the side of "
            "one terrain cell)"
        )
    return res


def _xy(value: Any, name: str) -> tuple[float, float]:
    x, y = _pair(value, name)
    if max(abs(x), abs(y)) > MAX_COORDINATE:
        raise InvalidInput(
            f"{name} = ({x:g}, {y:g}) is beyond the sane range: |x|, |y| <= "
            f"{MAX_COORDINATE:g} m (a position)"
        )
    return x, y


class TerrainGenerators:
    """The constructors of :class:`~athlete_opt.terrain.Terrain` (a base of it, no state).

    Each is a classmethod that computes a grid and passes it to the class's validating
    constructor.
    """

    __slots__ = ()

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
    ) -> Self:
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
            InvalidInput: see :class:`Terrain`; also a resolution outside
                :data:`RESOLUTION_RANGE`, an origin beyond :data:`MAX_COORDINATE` or a height
                beyond :data:`MAX_HEIGHT`.
        """
        _resolution(resolution)
        _xy(origin, "origin [m]")
        try:
            zf = np.asarray(z, dtype=float)
        except (TypeError, ValueError):
            zf = None  # the constructor says what is wrong with it
        if zf is not None and zf.size and np.isfinite(zf).any():
            top = float(np.nanmax(np.abs(zf[np.isfinite(zf)])))
            if top > MAX_HEIGHT:
                raise InvalidInput(
                    f"z holds a height of magnitude {top:g} m, beyond the sane range |z| <= "
                    f"{MAX_HEIGHT:g} m (heights in metres, relative to a local datum)"
                )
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
        if max(sx, sy) > MAX_SIZE:
            raise InvalidInput(
                f"size = ({sx:g}, {sy:g}) m is beyond the sane range: each side in (0, "
                f"{MAX_SIZE:g}] m"
            )
        res = _resolution(resolution)
        cx, cy = _xy(center, "center [m]")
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
    ) -> Self:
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
        h = _height(height, "height [m]")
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
    ) -> Self:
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
        h = _height(height, "height [m]")
        d = _coordinate(distance, "distance [m]")
        a = _angle(angle, "angle [rad]")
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
    ) -> Self:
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
        s = _coordinate(start, "start [m]")
        dr = _angle(direction, "direction [rad]")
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
    ) -> Self:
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
        dens = _bounded(
            density, "density [1/m^2]", MAX_DENSITY, "rocks per square metre", nonneg=True
        )
        dmin, dmax = _pair(sizes, "sizes [m]", positive=True)
        if dmin > dmax:
            raise InvalidInput(f"sizes must be (min, max) with min <= max, got ({dmin}, {dmax})")
        _height(dmax, "sizes [m]")
        ratio = _bounded(
            height_ratio, "height_ratio", 100.0, "rock height / diameter", positive=True
        )
        if dmax * ratio > MAX_HEIGHT:
            raise InvalidInput(
                f"sizes max {dmax:g} m x height_ratio {ratio:g} makes rocks higher than the "
                f"sane range ({MAX_HEIGHT:g} m)"
            )
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0
        ):
            raise InvalidInput(f"seed must be a non-negative integer or None, got {seed!r}")
        explicit = cls._table(rocks, 4, "rocks (x, y, diameter, height)")
        if np.any(explicit[:, 2:] <= 0.0):
            raise InvalidInput("rocks must have diameter > 0 and height > 0 [m]")
        if np.any(np.abs(explicit[:, :2]) > MAX_COORDINATE) or np.any(explicit[:, 2:] > MAX_HEIGHT):
            raise InvalidInput(
                f"rocks are beyond the sane range: |x|, |y| <= {MAX_COORDINATE:g} m, diameter "
                f"and height <= {MAX_HEIGHT:g} m"
            )
        discs = cls._table(clear, 3, "clear (x, y, radius)")
        if np.any(discs[:, 2] < 0.0):
            raise InvalidInput("clear disc radii must be >= 0 [m]")
        if np.any(np.abs(discs) > MAX_COORDINATE):
            raise InvalidInput(
                f"clear discs are beyond the sane range: |x|, |y|, radius <= {MAX_COORDINATE:g} m"
            )

        xx, yy, origin = cls._grid(size, resolution, center)
        res = float(resolution)
        xmin, xmax = float(xx[0, 0]), float(xx[0, -1])
        ymin, ymax = float(yy[0, 0]), float(yy[-1, 0])
        rng = np.random.default_rng(seed)
        n = int(round(dens * (xmax - xmin) * (ymax - ymin)))
        if n + len(explicit) > MAX_ROCKS:
            raise InvalidInput(
                f"density {dens:g} /m^2 over {(xmax - xmin) * (ymax - ymin):g} m^2 makes {n} "
                f"random rocks (+ {len(explicit)} explicit), more than {MAX_ROCKS}: use a lower "
                "density or a smaller size"
            )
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
    ) -> Self:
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
        rr = _coordinate(radius, "radius [m]", positive=True)
        dp = _height(depth, "depth [m]", nonneg=True)
        rim = _height(rim_height, "rim_height [m]", nonneg=True)
        ccx, ccy = _xy(center_xy, "center_xy [m]")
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
