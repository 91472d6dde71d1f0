"""The chassis planner's result: poses, primitives, elevation events, cost terms."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.geometry import Pose2
from athlete_opt.reach_limits import SHIPPED_FOOT_RADIUS
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["N_LEGS", "ChassisPlan", "ElevationEvent", "Primitive"]

FloatArray = NDArray[np.float64]

N_LEGS = 6


@dataclass(frozen=True)
class ElevationEvent:
    """A stretch of one foot's track that the wheel cannot roll over (it needs a lift).

    Attributes:
        leg: leg index 0..5.
        first_primitive, last_primitive: indices into :attr:`ChassisPlan.primitives` of the
            primitives the stretch spans.
        s_start, s_end: arc length [m] along the foot's track.
        xy_start, xy_end: world positions [m] where it starts and ends.
        rise: largest height difference [m] between two samples within ``event_window``.
    """

    leg: int
    first_primitive: int
    last_primitive: int
    s_start: float
    s_end: float
    xy_start: tuple[float, float]
    xy_end: tuple[float, float]
    rise: float


@dataclass(frozen=True)
class Primitive:
    """One move of a chassis plan.

    Attributes:
        kind: ``"translate"`` or ``"rotate"``.
        dx, dy: world-frame translation [m] (0 for rotations).
        dyaw: rotation [rad] (0 for translations).
        cost: the primitive's cost [m].
        distance: total distance travelled by the six feet [m].
        elevation: total elevation change passed over by the six feet [m].
        event_legs: legs whose track meets an elevation event in this primitive.
        undesirable_legs: legs entering undesirable terrain.
        adjacent_pairs: number of adjacent pairs both in ``event_legs``.
    """

    kind: str
    dx: float
    dy: float
    dyaw: float
    cost: float
    distance: float
    elevation: float
    event_legs: tuple[int, ...]
    undesirable_legs: tuple[int, ...]
    adjacent_pairs: int


@dataclass
class ChassisPlan:
    """Result of :meth:`ChassisPlanner.plan`.

    Attributes:
        status: ``OK``, ``NO_PATH`` (start infeasible, goal unreachable or empty),
            ``NODE_LIMIT`` or ``TIMEOUT``.
        poses: chassis poses, the start first; consecutive poses are one primitive apart. For
            ``NODE_LIMIT`` / ``TIMEOUT`` the path to the explored pose closest to the goal.
        primitives: the moves between consecutive poses.
        cost: sum of the primitives' costs [m]; ``inf`` for ``NO_PATH``; for ``NODE_LIMIT`` /
            ``TIMEOUT`` the cost of the partial ``poses``.
        expansions: states expanded by A*.
        solve_time: wall time of :meth:`ChassisPlanner.plan` [s].
        events: per leg (6 tuples) the :class:`ElevationEvent` of its track along the plan.
        foot_tracks: ``(6, n, 3)`` sampled foot tracks (x, y, terrain z; NaN unknown) [m].
        center_track: ``(n, 2)`` chassis centre at the same samples [m].
        cost_terms: the cost split into ``distance``, ``elevation``, ``events``,
            ``adjacent`` and ``terrain`` [m].
        goal: the goal searched for.
        message: human-readable explanation.
        setup_time: time spent building terrain maps and primitive tiles [s].
        tiles: number of primitive tiles computed.
        yaw_symmetric: whether the search merged yaws 60 deg apart.
        lattice_heading: direction [rad] (world) of the lattice's first axis: from the start
            towards the goal (0 for :meth:`ChassisPlanner.evaluate`); translations are
            lattice moves in that frame.
        terrain: the terrain planned on (for plots).
        foot_radius: nominal foot radius [m] (for plots).
    """

    status: Status
    poses: list[Pose2]
    primitives: list[Primitive]
    cost: float
    expansions: int
    solve_time: float
    events: tuple[tuple[ElevationEvent, ...], ...]
    foot_tracks: FloatArray
    center_track: FloatArray
    cost_terms: dict[str, float]
    goal: Any
    message: str = ""
    setup_time: float = 0.0
    tiles: int = 0
    yaw_symmetric: bool = False
    lattice_heading: float = 0.0
    terrain: Terrain | None = field(default=None, repr=False)
    foot_radius: float = SHIPPED_FOOT_RADIUS

    @property
    def success(self) -> bool:
        """True when ``status`` is ``OK``."""
        return self.status.success

    @property
    def nodes_expanded(self) -> int:
        """Alias of :attr:`expansions` (the name :class:`~athlete_opt.route.RoutePlan` uses)."""
        return self.expansions

    @property
    def legs_with_events(self) -> tuple[int, ...]:
        """Legs with at least one elevation event, ascending."""
        return tuple(i for i in range(N_LEGS) if self.events[i])

    @property
    def n_events(self) -> int:
        """Total number of foot elevation events."""
        return sum(len(e) for e in self.events)

    @property
    def all_events(self) -> list[ElevationEvent]:
        """Every event, sorted by where it starts along the plan."""
        return sorted(
            (e for leg in self.events for e in leg), key=lambda e: (e.first_primitive, e.leg)
        )


# ---------------------------------------------------------------------------------------------
# terrain maps and the primitive kernel
# ---------------------------------------------------------------------------------------------
