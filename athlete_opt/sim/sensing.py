"""Sensing: the chassis stereo cameras (ray cast over the true heightfield) and a satellite map.

**Cameras.** ``Cameras.count`` stereo heads sit on the chassis rim (radius ``radius``, ``height``
above the hip plane), looking outward between the legs, each with a horizontal field of view
``fov`` and a vertical one from ``max_depression`` below the horizon to ``max_elevation`` above.
Visibility is computed per camera on a polar grid (azimuth step ``azimuth_step``, range step
``range_step``) by the classic viewshed sweep: along each azimuth ray the elevation angle of the
ground seen from the camera, ``tan e(r) = (h(r) - z_c) / r``, must not be below the largest one
at any shorter range, otherwise a nearer ridge, rock or wall hides it::

    visible(r) = tan e(r) >= max_{r' < r} tan e(r')

The legs occlude too: every leg link is covered by spheres (radius of the link, the wheel a
0.25 m sphere); a sphere at range ``r_s``, azimuth ``a_s`` and elevation ``e_s`` seen under the
half-angle ``asin(rho / r_s)`` blocks the polar cells behind it whose azimuth and elevation are
within that half-angle. A map cell is observed if some camera sees it (nearest polar cell), at
a distance within ``[min_range, max_range]``; its height is the true height plus Gaussian noise
of standard deviation ``a + b d^2`` (stereo depth error grows with the square of the range
``d``), seeded. Everything else is unknown (NaN). Under the chassis the cameras see nothing.
The cameras cannot measure friction (the observed map has the default one); a slippery cell
looks slippery (its flag is copied where the cell is seen).

**Satellite map.** The true terrain block-averaged to about ``cell`` metres, smoothed by a
Gaussian of one coarse cell, plus a smooth seeded error field of standard deviation
``RealityGap.satellite_error`` and a global bias of a third of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.sim.bounds import is_number
from athlete_opt.terrain import Terrain

__all__ = ["Cameras", "observe_terrain", "satellite_map"]


@dataclass(frozen=True)
class Cameras:
    """The chassis stereo cameras.

    Attributes:
        count: number of camera heads, evenly spaced around the chassis.
        radius: distance of each head from the chassis centre [m].
        height: height of the heads above the hip plane [m].
        first_azimuth: bearing of the first head in the chassis frame [rad] (pi/6: between legs
            0 and 1).
        fov: horizontal field of view of each head [rad].
        max_depression: steepest downward view below the horizon [rad].
        max_elevation: highest upward view above the horizon [rad].
        max_range: farthest range [m] at which stereo gives heights.
        min_range: nearest range [m].
        azimuth_step: azimuth resolution of the ray cast [rad].
        range_step: range resolution of the ray cast [m].
    """

    count: int = 6
    radius: float = 1.2
    height: float = 0.35
    first_azimuth: float = math.pi / 6.0
    fov: float = math.radians(120.0)
    max_depression: float = math.radians(60.0)
    max_elevation: float = math.radians(30.0)
    max_range: float = 10.0
    min_range: float = 0.3
    azimuth_step: float = 0.005
    range_step: float = 0.05

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, int) or self.count < 1:
            raise InvalidInput(f"Cameras.count must be an integer >= 1, got {self.count!r}")
        for name in (
            "radius",
            "height",
            "first_azimuth",
            "fov",
            "max_depression",
            "max_elevation",
            "max_range",
            "min_range",
            "azimuth_step",
            "range_step",
        ):
            v = getattr(self, name)
            if not is_number(v) or not math.isfinite(v):
                raise InvalidInput(f"Cameras.{name} must be a finite number, got {v!r}")
        if not 0 < self.fov <= 2 * math.pi:
            raise InvalidInput(f"Cameras.fov must be in (0, 2 pi] rad, got {self.fov}")
        if not 0 <= self.min_range < self.max_range:
            raise InvalidInput("Cameras need 0 <= min_range < max_range [m]")
        if self.azimuth_step <= 0 or self.range_step <= 0:
            raise InvalidInput("Cameras azimuth_step and range_step must be > 0")
        if not 0 < self.max_depression < math.pi / 2 or not 0 <= self.max_elevation < math.pi / 2:
            raise InvalidInput("Cameras: max_depression in (0, pi/2), max_elevation in [0, pi/2)")

    def poses(self, base: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(count, 3)`` [m] and bearings ``(count,)`` [rad] of the heads."""
        ang = self.first_azimuth + np.arange(self.count) * (2.0 * math.pi / self.count)
        local = np.column_stack(
            [self.radius * np.cos(ang), self.radius * np.sin(ang), np.full(self.count, self.height)]
        )
        pos = local @ base.rotation.T + base.translation
        r = base.rotation
        yaw = math.atan2(r[1, 0], r[0, 0])
        return pos, yaw + ang


class _Truth:
    """Bilinear heights of the true terrain; NaN off the map."""

    def __init__(self, terrain: Terrain) -> None:
        self.z = np.asarray(terrain.elevation, dtype=float)
        self.res = float(terrain.resolution)
        self.ox, self.oy = terrain.origin
        self.rows, self.cols = terrain.shape

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        fc = (x - self.ox) / self.res
        fr = (y - self.oy) / self.res
        off = (fc < 0) | (fc > self.cols - 1) | (fr < 0) | (fr > self.rows - 1)
        fc = np.clip(fc, 0.0, self.cols - 1.0)
        fr = np.clip(fr, 0.0, self.rows - 1.0)
        c0 = np.minimum(fc.astype(np.intp), self.cols - 2)
        r0 = np.minimum(fr.astype(np.intp), self.rows - 2)
        tx, ty = fc - c0, fr - r0
        z = self.z
        h = (1 - ty) * ((1 - tx) * z[r0, c0] + tx * z[r0, c0 + 1]) + ty * (
            (1 - tx) * z[r0 + 1, c0] + tx * z[r0 + 1, c0 + 1]
        )
        h[off] = np.nan
        return h


def _visibility(
    truth: _Truth,
    cams: Cameras,
    pos: np.ndarray,
    bearing: float,
    spheres: np.ndarray,
    max_range: float,
) -> np.ndarray:
    """Polar visibility ``(A, K)`` of one camera (azimuth x range bins)."""
    half = 0.5 * cams.fov
    az = bearing + np.arange(-half, half + 1e-12, cams.azimuth_step)
    r = cams.min_range + np.arange(0.0, max_range - cams.min_range + 1e-9, cams.range_step)
    x = pos[0] + np.cos(az)[:, None] * r[None, :]
    y = pos[1] + np.sin(az)[:, None] * r[None, :]
    h = truth(x, y)
    known = ~np.isnan(h)
    tan_e = np.where(known, (h - pos[2]) / r[None, :], -np.inf)
    prior = np.maximum.accumulate(tan_e, axis=1)
    prior = np.concatenate([np.full((len(az), 1), -np.inf), prior[:, :-1]], axis=1)
    vis = known & (tan_e >= prior - 1e-9)
    vis &= (tan_e >= -math.tan(cams.max_depression)) & (tan_e <= math.tan(cams.max_elevation))
    # leg spheres
    for sx, sy, sz, rho in spheres:
        dx, dy = sx - pos[0], sy - pos[1]
        rs = math.hypot(dx, dy)
        if rs <= rho or rs >= r[-1]:
            continue
        delta = math.asin(min(1.0, rho / rs))
        rel = math.remainder(math.atan2(dy, dx) - bearing, 2.0 * math.pi)
        if abs(rel) > half + delta:
            continue
        a0 = max(0, int(math.floor((rel - delta + half) / cams.azimuth_step)))
        a1 = min(len(az), int(math.ceil((rel + delta + half) / cams.azimuth_step)) + 1)
        k0 = max(0, int(math.ceil((rs - cams.min_range) / cams.range_step)))
        if a0 >= a1 or k0 >= len(r):
            continue
        e_c = math.atan2(sz - pos[2], rs)
        lo = math.tan(max(e_c - delta, -1.5))
        hi = math.tan(min(e_c + delta, 1.5))
        t = tan_e[a0:a1, k0:]
        vis[a0:a1, k0:] &= ~((t >= lo) & (t <= hi))
    return vis


def observe_terrain(
    terrain: Terrain,
    cams: Cameras,
    base: pin.SE3,
    spheres: np.ndarray,
    rng: np.random.Generator,
    noise: tuple[float, float],
    max_range: float | None = None,
    resolution: float = 0.1,
) -> Terrain:
    """Ray-cast what the cameras on a chassis at ``base`` see of the true ``terrain``.

    Args:
        terrain: the ground truth.
        cams: the cameras.
        base: chassis placement.
        spheres: occluding spheres ``(n, 4)`` (x, y, z, radius) [m] (the legs).
        rng: generator of the height noise.
        noise: ``(a, b)``: noise standard deviation ``a + b d^2`` [m] at distance ``d``.
        max_range: farthest range [m] (default ``cams.max_range``; at most it).
        resolution: cell side of the observed map [m].

    Returns:
        A terrain on a square window of side ``2 max_range`` centred on the chassis (cells
        aligned to multiples of ``resolution``), NaN where unseen, named ``"observed"``.

    Raises:
        InvalidInput: bad ``max_range`` or ``resolution``.
        OffMap: the chassis is not over the terrain map, or nothing is seen.
    """
    rng_max = cams.max_range if max_range is None else max_range
    if not is_number(rng_max) or not cams.min_range < rng_max <= cams.max_range:
        raise InvalidInput(
            f"max_range must be in ({cams.min_range:g}, {cams.max_range:g}] m, got {max_range!r}"
        )
    if not is_number(resolution) or not 0.01 <= resolution <= 2.0:
        raise InvalidInput(f"resolution must be in [0.01, 2] m, got {resolution!r}")
    truth = _Truth(terrain)
    c = base.translation
    if not terrain.contains(c[:2]):
        raise OffMap(f"the chassis at {np.round(c[:2], 2).tolist()} m is off the terrain map")
    res = float(resolution)
    n_half = int(math.ceil(rng_max / res))
    cx0 = round(c[0] / res) * res
    cy0 = round(c[1] / res) * res
    xs = cx0 + res * np.arange(-n_half, n_half + 1)
    ys = cy0 + res * np.arange(-n_half, n_half + 1)
    gx, gy = np.meshgrid(xs, ys)
    gz = truth(gx, gy)
    pos, bearings = cams.poses(base)
    seen = np.zeros(gx.shape, dtype=bool)
    dist = np.full(gx.shape, np.inf)
    half = 0.5 * cams.fov
    for k in range(cams.count):
        vis = _visibility(truth, cams, pos[k], float(bearings[k]), spheres, rng_max)
        dx, dy = gx - pos[k, 0], gy - pos[k, 1]
        r = np.hypot(dx, dy)
        rel = np.remainder(np.arctan2(dy, dx) - bearings[k] + math.pi, 2 * math.pi) - math.pi
        ok = (np.abs(rel) <= half) & (r >= cams.min_range) & (r <= rng_max) & ~np.isnan(gz)
        ai = np.clip(np.rint((rel + half) / cams.azimuth_step).astype(np.intp), 0, vis.shape[0] - 1)
        ki = np.clip(
            np.rint((r - cams.min_range) / cams.range_step).astype(np.intp), 0, vis.shape[1] - 1
        )
        hit = ok & vis[ai, ki]
        d3 = np.sqrt(r * r + (gz - pos[k, 2]) ** 2)
        dist = np.where(hit, np.minimum(dist, d3), dist)
        seen |= hit
    if not seen.any():
        raise OffMap("the cameras see no terrain cell (is the robot over the map?)")
    a, b = noise
    sigma = np.where(seen, a + b * np.where(seen, dist, 0.0) ** 2, 0.0)
    z = np.where(seen, gz + sigma * rng.standard_normal(gz.shape), np.nan)
    slippery = np.zeros(gz.shape, dtype=bool)
    inside = terrain.contains(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
    pick = seen & inside
    if pick.any():
        idx = terrain.cell_of(np.column_stack([gx[pick], gy[pick]]))
        slippery[pick] = terrain.slippery[idx[:, 0], idx[:, 1]]
    return Terrain(
        z,
        res,
        (float(xs[0]), float(ys[0])),
        slippery=slippery,
        name="observed",
        features={"kind": "observed", "max_range": float(rng_max), "center": [c[0], c[1]]},
    )


def satellite_map(terrain: Terrain, cell: float, rng: np.random.Generator, sigma: float) -> Terrain:
    """A coarse, smoothed, erroneous copy of ``terrain`` (what orbital imagery gives).

    Args:
        terrain: the ground truth.
        cell: wanted cell size [m]; the map uses ``round(cell / resolution)`` true cells per
            block, so its resolution is that multiple of the true resolution.
        rng: generator of the error field.
        sigma: standard deviation of the error field [m].

    Returns:
        The map (named ``"satellite"``); friction is each block's minimum and slippery is set
        if any cell of the block is.

    Raises:
        InvalidInput: ``cell`` smaller than the true resolution or too large for the map.
    """
    from scipy.ndimage import gaussian_filter

    if not is_number(cell) or not math.isfinite(cell):
        raise InvalidInput(f"cell must be a finite number [m], got {cell!r}")
    factor = int(round(cell / terrain.resolution))
    if factor < 1:
        raise InvalidInput(
            f"cell {cell:g} m is finer than the terrain resolution {terrain.resolution:g} m"
        )
    coarse = terrain.coarsen(factor)
    z = np.asarray(coarse.elevation, dtype=float)
    fill = np.where(np.isnan(z), np.nanmean(z), z)
    smooth = gaussian_filter(fill, sigma=1.0, mode="nearest")
    err = gaussian_filter(rng.standard_normal(z.shape), sigma=2.0, mode="wrap")
    std = float(err.std())
    err = err / std if std > 0 else err
    out = smooth + sigma * err + sigma / 3.0 * float(rng.standard_normal())
    out = np.where(np.isnan(z), np.nan, out)
    return Terrain(
        out,
        coarse.resolution,
        coarse.origin,
        friction=coarse.friction,
        slippery=coarse.slippery,
        name="satellite",
        features={"kind": "satellite", "cell": float(coarse.resolution), "error": float(sigma)},
    )
