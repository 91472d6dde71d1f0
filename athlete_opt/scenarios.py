"""Reference scenarios shared by the examples, tests, benchmarks and notebooks.

Each builder returns a :class:`Scenario`: the true terrain the simulator uses, the start pose,
the goal, and (for the long traverses) a satellite map that is deliberately wrong somewhere, so
that the executive has to replan when the cameras see what the map missed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2
from athlete_opt.terrain import Terrain

__all__ = ["Scenario", "base_camp", "boulder_field", "ledge"]


@dataclass(frozen=True)
class Scenario:
    """A start, a goal and the terrain in between.

    Attributes:
        name: short name (``ledge``, ``boulders``, ``basecamp``).
        terrain: the true terrain (what the simulator rolls on).
        start: the chassis start pose.
        goal_xy: the route goal [m].
        satellite: the low-resolution map the route planner gets, or None (then
            ``sim.satellite_map()`` derives one from the truth).
        description: one paragraph for reports.
        info: scenario facts (e.g. where the satellite map is wrong).
    """

    name: str
    terrain: Terrain
    start: Pose2
    goal_xy: tuple[float, float]
    satellite: Terrain | None = None
    description: str = ""
    info: dict[str, Any] = field(default_factory=dict)


def ledge(
    height: float = 0.5, distance: float = 3.0, angle: float = 0.0, resolution: float = 0.05
) -> Scenario:
    """The paper's ledge: a rise the wheels cannot roll over but the legs can step onto.

    The robot starts at the origin facing the edge (heading ``angle``); the goal lies far
    enough beyond the edge for all six feet to be on top in the nominal hexagon.
    """
    if not (math.isfinite(height) and math.isfinite(distance)):
        raise InvalidInput("ledge height and distance must be finite")
    terrain = Terrain.ledge(
        height=height, distance=distance, angle=angle, size=(24.0, 24.0), resolution=resolution
    )
    reach = distance + 2.5 + 0.6
    goal = (reach * math.cos(angle), reach * math.sin(angle))
    return Scenario(
        name="ledge",
        terrain=terrain,
        start=Pose2(0.0, 0.0, angle),
        goal_xy=(float(goal[0]), float(goal[1])),
        description=f"a {height:.2f} m ledge {distance:.1f} m ahead (heading {angle:.2f} rad)",
        info={"height": height, "distance": distance, "angle": angle},
    )


def boulder_field(
    seed: int = 0, density: float = 0.03, length: float = 16.0, resolution: float = 0.05
) -> Scenario:
    """Flat ground strewn with boulders 0.3-0.8 m across; start and goal kept clear."""
    size = (length + 8.0, 16.0)
    center = (length / 2.0, 0.0)
    terrain = Terrain.boulders(
        density=density,
        sizes=(0.3, 0.8),
        seed=seed,
        size=size,
        resolution=resolution,
        center=center,
        clear=[(0.0, 0.0, 3.2), (length, 0.0, 3.2)],
    )
    return Scenario(
        name="boulders",
        terrain=terrain,
        start=Pose2(0.0, 0.0, 0.0),
        goal_xy=(length, 0.0),
        description=f"{length:.0f} m across a boulder field ({density} rocks/m^2, seed {seed})",
        info={"seed": seed, "density": density, "rocks": len(terrain.features["rocks"])},
    )


def base_camp(seed: int = 0, distance: float = 120.0, resolution: float = 0.1) -> Scenario:
    """A synthetic lunar traverse from a landing site to a base camp ``distance`` m away.

    Gentle regional slope, craters of several sizes, scattered boulders, and one ridge of rocks
    across the direct line that the satellite map does not show (it was smoothed away), so the
    cameras find it and the planners replan.

    Raises:
        InvalidInput: ``distance`` is not finite or shorter than 30 m (the craters are kept
            15 m from the start and the goal).
    """
    if not (isinstance(distance, (int, float)) and math.isfinite(distance) and distance >= 30.0):
        raise InvalidInput(
            f"base camp distance must be a finite length >= 30 m (craters are kept 15 m from "
            f"the start and the goal), got {distance!r}"
        )
    rng = np.random.default_rng(seed)
    width = 60.0
    size = (distance + 20.0, width)
    center = (distance / 2.0, 0.0)
    base = Terrain.flat(size=size, resolution=resolution, center=center)
    xx, yy = np.meshgrid(base.x, base.y)
    z = 0.02 * xx + 0.01 * yy  # ~1 deg regional slope
    # craters: bowl + rim, radii 3-10 m, kept off the start and the goal
    n_craters = max(3, int(distance / 25))
    for _ in range(n_craters):
        r = float(rng.uniform(3.0, 10.0))
        cx = float(rng.uniform(15.0, distance - 15.0))
        cy = float(rng.uniform(-width / 2 + 5, width / 2 - 5))
        d = np.hypot(xx - cx, yy - cy)
        depth, rim = 0.25 * r, 0.06 * r
        bowl = np.where(d < r, -depth * (1 - (d / r) ** 2) + rim, 0.0)
        out = np.where(d >= r, rim * np.exp(-(((d - r) / (r / 3.0)) ** 2)), 0.0)
        z += bowl + out
    # boulders
    rocks = Terrain.boulders(
        density=0.01,
        sizes=(0.3, 1.0),
        seed=seed + 1,
        size=size,
        resolution=resolution,
        center=center,
        clear=[(0.0, 0.0, 4.0), (distance, 0.0, 4.0)],
    )
    z += np.asarray(rocks.elevation)
    # the ridge the satellite misses: a line of 0.9 m rocks across the middle, with a gap
    ridge_x = distance * 0.5
    gap_y = float(rng.uniform(8.0, 14.0)) * (1 if rng.random() < 0.5 else -1)
    ridge = np.where(
        (np.abs(xx - ridge_x) < 0.6) & (np.abs(yy - gap_y) > 3.5) & (np.abs(yy) < width / 2 - 2),
        0.9,
        0.0,
    )
    truth = Terrain.from_array(
        z + ridge, resolution=resolution, origin=base.origin, name="base camp (truth)"
    )
    # the satellite map: 2 m cells, smoothed, with its own error, and without the ridge
    sat_z = z.copy()
    k = int(round(2.0 / resolution))
    ny, nx = (sat_z.shape[0] // k) * k, (sat_z.shape[1] // k) * k
    blocks = sat_z[:ny, :nx].reshape(ny // k, k, nx // k, k).mean(axis=(1, 3))
    blocks += rng.normal(0.0, 0.05, blocks.shape)
    sat = Terrain.from_array(
        blocks,
        resolution=2.0,
        origin=(
            base.origin[0] + (k - 1) * resolution / 2,
            base.origin[1] + (k - 1) * resolution / 2,
        ),
        name="base camp (satellite)",
    )
    return Scenario(
        name="basecamp",
        terrain=truth,
        start=Pose2(0.0, 0.0, 0.0),
        goal_xy=(distance, 0.0),
        satellite=sat,
        description=(
            f"{distance:.0f} m from the landing site to base camp: craters, boulders, a slope, "
            f"and a rock ridge at x = {ridge_x:.0f} m (gap at y = {gap_y:.0f} m) the satellite "
            "map does not show"
        ),
        info={"ridge_x": ridge_x, "ridge_gap_y": gap_y, "seed": seed},
    )
