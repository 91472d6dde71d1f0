"""Terrains uniform across the travel direction: the straight-plan atlas of the chassis planner.

Each case is a terrain whose height depends only on ``p . n`` (``n = (cos a, sin a)``, the
travel direction, world frame), with the start at the origin and the goal straight across
along ``n``. Nothing in such a terrain says turn aside, so a chassis plan should stay on the
start-goal line; :func:`lateral_deviation` measures how far it leaves it. Shared by the tests
and ``benchmarks/bench_chassis.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2
from athlete_opt.terrain import Terrain

__all__ = ["UniformCase", "lateral_deviation", "profile_terrain", "uniform_atlas", "uniform_case"]

FloatArray = NDArray[np.float64]

KINDS = ("ledge", "ramp", "trench", "steps")
"""Profile kinds of :func:`uniform_case`."""
LEDGES = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7)
LEDGES = LEDGES + tuple(-h for h in LEDGES)
"""Ledge heights of the atlas [m]: up and down (negative: a drop)."""


@dataclass(frozen=True)
class UniformCase:
    """One atlas case: a terrain uniform across ``angle`` and a goal straight across.

    Attributes:
        name: a short label (kind, size, angle, resolution, start yaw).
        kind: ``"ledge"``, ``"ramp"``, ``"trench"`` or ``"steps"``.
        size: the profile's defining number: ledge / step height [m] (negative: a drop), ramp
            angle [deg], trench depth [m].
        angle: travel direction ``a`` [rad] (world frame; the edges are perpendicular to it).
        distance: distance from the start to the profile's first feature along ``n`` [m].
        resolution: terrain resolution [m].
        terrain: the terrain.
        start: start pose (at the origin).
        goal: goal pose, ``travel`` metres along ``n``.
        yaw_free: the goal accepts any final yaw.
    """

    name: str
    kind: str
    size: float
    angle: float
    distance: float
    resolution: float
    terrain: Terrain
    start: Pose2
    goal: Pose2
    yaw_free: bool


def profile_terrain(
    profile: Callable[[FloatArray], FloatArray],
    angle: float,
    resolution: float,
    size: float = 22.0,
    center_along: float = 4.5,
) -> Terrain:
    """Terrain ``z = profile(p . n)`` with ``n = (cos angle, sin angle)`` (world frame).

    Args:
        profile: height [m] of the signed distance ``s`` [m] along ``n`` (vectorised).
        angle: direction ``n`` [rad].
        resolution: cell side [m].
        size: side of the square map [m].
        center_along: the map's centre is ``center_along * n`` [m].

    Returns:
        The terrain (``features["kind"] = "uniform"``).
    """
    c, s = math.cos(angle), math.sin(angle)
    n = round(size / resolution) + 1
    ox = center_along * c - 0.5 * (n - 1) * resolution
    oy = center_along * s - 0.5 * (n - 1) * resolution
    xx, yy = np.meshgrid(ox + np.arange(n) * resolution, oy + np.arange(n) * resolution)
    z = np.asarray(profile(xx * c + yy * s), dtype=float)
    return Terrain.from_array(
        z, resolution, (ox, oy), name="uniform", features={"kind": "uniform", "angle": angle}
    )


def _profile(kind: str, size: float, distance: float) -> Callable[[FloatArray], FloatArray]:
    eps = 1e-9
    if kind == "ledge":
        return lambda s: np.where(s > distance + eps, size, 0.0)
    if kind == "ramp":
        tan = math.tan(math.radians(size))
        return lambda s: tan * np.clip(s - distance, 0.0, 4.0)
    if kind == "trench":
        return lambda s: np.where((s > distance + eps) & (s < distance + 0.6 - eps), -size, 0.0)
    if kind == "steps":  # two equal ledges 1 m apart
        return lambda s: size * ((s > distance + eps).astype(float) + (s > distance + 1.0 + eps))
    raise InvalidInput(f"kind must be one of {KINDS}, got {kind!r}")


def uniform_case(
    kind: str,
    size: float,
    angle_deg: float,
    resolution: float,
    *,
    distance: float = 3.0,
    travel: float = 6.5,
    yaw_deg: float = 0.0,
    yaw_free: bool = False,
) -> UniformCase:
    """One atlas case (see :class:`UniformCase`; ``travel`` [m] from the start to the goal).

    Raises:
        InvalidInput: an unknown ``kind``.
    """
    a = math.radians(angle_deg)
    t = profile_terrain(_profile(kind, size, distance), a, resolution)
    yaw = math.radians(yaw_deg)
    name = (
        f"{kind} {size:+g} at {distance:g} m, {angle_deg:g} deg, {resolution:g} m, "
        f"yaw {yaw_deg:g}{' free' if yaw_free else ''}"
    )
    return UniformCase(
        name=name,
        kind=kind,
        size=float(size),
        angle=a,
        distance=float(distance),
        resolution=float(resolution),
        terrain=t,
        start=Pose2(0.0, 0.0, yaw),
        goal=Pose2(travel * math.cos(a), travel * math.sin(a), yaw),
        yaw_free=bool(yaw_free),
    )


def uniform_atlas(
    resolutions: Sequence[float] = (0.05, 0.1),
    angles_deg: Sequence[float] = (0.0, 30.0, 60.0, 90.0),
    ledges: Sequence[float] = LEDGES,
    distances: Sequence[float] = (2.0, 3.3),
    ramps_deg: Sequence[float] = (5.0, 10.0, 15.0),
    trenches: Sequence[float] = (0.15, 0.3),
    steps: Sequence[float] = (0.15, 0.3),
    yaws: Iterable[tuple[float, bool]] = ((0.0, False), (0.0, True)),
    oblique_deg: Sequence[float] = (15.0, 45.0),
) -> list[UniformCase]:
    """The atlas: every profile at every resolution, angle, distance and start yaw.

    Trenches and ramps are also crossed at ``oblique_deg`` [deg] to the grid (with the
    ``angles_deg``: 15, 30 and 45 deg by default), where a face's staircase rasterisation and
    the bilinear rise of its cells differ most from one lattice line to the next.
    """
    out = []
    profiles = (
        [("ledge", h) for h in ledges]
        + [("ramp", r) for r in ramps_deg]
        + [("trench", d) for d in trenches]
        + [("steps", h) for h in steps]
    )
    yaws = list(yaws)
    angles = list(angles_deg) + [a for a in oblique_deg if a not in angles_deg]
    for res in resolutions:
        for ang in angles:
            for kind, size in profiles:
                if ang not in angles_deg and kind not in ("trench", "ramp"):
                    continue
                for dist in distances:
                    for yaw, free in yaws:
                        out.append(
                            uniform_case(
                                kind, size, ang, res, distance=dist, yaw_deg=yaw, yaw_free=free
                            )
                        )
    return out


def lateral_deviation(poses: Sequence[Pose2], start: Pose2, goal: Pose2) -> float:
    """Largest distance [m] of the poses' centres from the line through start and goal."""
    d = np.array([goal.x - start.x, goal.y - start.y])
    norm = float(np.hypot(*d))
    if norm == 0.0:
        return max((math.hypot(p.x - start.x, p.y - start.y) for p in poses), default=0.0)
    across = np.array([-d[1], d[0]]) / norm
    return max(abs(float((p.x - start.x) * across[0] + (p.y - start.y) * across[1])) for p in poses)
