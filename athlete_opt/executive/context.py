"""The run context: what the four reactors share during a run of the executive.

It holds the robot link, the plan database, the operator, the settings and the terrain memory
(these live as long as the executive), and the state of one run: its replanning events, the
commands executed and their results, planning time per level, the route map refined by the
cameras and the budgets spent. It is the only place that talks to the robot: it reads the
robot's state once after each command (:meth:`RunContext.state`, :meth:`RunContext.stance`),
sends commands (:meth:`RunContext.execute`) and fuses observations (:meth:`RunContext.observe`).
The reactors import it; it imports no reactor.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

from athlete_opt import commands as cmd
from athlete_opt.errors import AthleteOptError, InvalidInput
from athlete_opt.executive.arrival import Arrival, check_arrival
from athlete_opt.executive.link import LinkResult, LinkState, RobotLink
from athlete_opt.executive.operator import Action, Decision, Operator, Suggestion
from athlete_opt.executive.plandb import PlanDatabase, TokenStatus
from athlete_opt.executive.result import Replan
from athlete_opt.executive.settings import Settings, check_xy
from athlete_opt.executive.terrain_memory import TerrainMemory
from athlete_opt.geometry import Pose2, se3_from_pose2
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.terrain import Terrain

if TYPE_CHECKING:
    from athlete_opt.route import RoutePlanner

__all__ = [
    "EXCLUDE_RADIUS",
    "EXCLUDE_YAW",
    "LEVELS",
    "RunContext",
    "failures_near",
    "torque_ratio",
    "utilization",
]

#: The reactors, top to bottom.
LEVELS = ("route", "chassis", "move", "cspace")

EXCLUDE_RADIUS = 0.5
"""Chassis distance [m] from where a failed command was planned to start within which the
move planner is not offered it again (:func:`failures_near`)."""

EXCLUDE_YAW = 0.3
"""Chassis heading difference [rad] within which the same holds."""


class RunContext:
    """Shared state of the reactors (see the module docstring).

    Args:
        robot: the robot model.
        link: the robot.
        db: the plan database.
        operator: reviews every suggestion.
        settings: the executive's checked settings.
        memory: fuses the camera terrains.
        progress: receives one-line progress messages.
    """

    def __init__(
        self,
        robot: AthleteModel,
        link: RobotLink,
        db: PlanDatabase | None,
        operator: Operator,
        settings: Settings,
        memory: TerrainMemory,
        progress: Callable[[str], None],
    ) -> None:
        self.robot = robot
        self.link = link
        self.db = db if db is not None else PlanDatabase()
        self.operator = operator
        self.settings = settings
        self.memory = memory
        self.progress = progress
        self._state: LinkState | None = None
        self._stance_cache: tuple[Any, Stance] | None = None
        self.route_map: RoutePlanner | None = None
        self.satellite: Terrain | None = None
        self.begin(None)

    def begin(
        self,
        satellite: Terrain | None,
        waypoints: list[tuple[float, float]] | None = None,
        cell_size: float | None = None,
        max_cycles: int = 40,
    ) -> None:
        """Reset the per-run state: what a run reports and the budgets it spends.

        The plan database and the terrain memory carry over from run to run.
        """
        self.forget_state()
        self.satellite = satellite
        self.waypoints = list(waypoints or [])
        self.cell_size = cell_size
        self.max_cycles = int(max_cycles)
        self.route_map = None
        self.local: Terrain | None = None
        self.replans: list[Replan] = []
        self.executed: list[cmd.Command] = []
        self.results: list[LinkResult] = []
        self.planning_time = dict.fromkeys(LEVELS, 0.0)
        self.stances: list[Stance] = []
        self.max_torque_ratio = 0.0
        self.blocked: list[tuple[float, float, float]] = []  # (x, y, radius) the route avoids
        self.cycles = 0
        # commands that failed (or were refused, or failed their dry run), and the chassis pose
        # (x, y, yaw) each was planned to start from: the move planner must not propose them
        # again from there (:meth:`excluded_near`)
        self.failed: list[cmd.Command] = []
        self.failed_from: list[tuple[float, float, float] | None] = []
        self.refused: list[tuple[cmd.Command, str]] = []  # refused by the robot before moving
        self.recal_failures = 0
        self.backed_off: list[np.ndarray] = []  # where the move reactor rolled back from
        self.move_plans = 0  # move plans of this run
        self.move_expansions = 0  # their search expansions, against ``settings.move_budget``
        self.wp_done = 0  # waypoints visited
        self.travel: np.ndarray | None = None  # unit xy direction of the last frame goal
        self.dry_runs = {"suggestions": 0, "failed": 0, "commands_failed": 0}
        self.t0 = self.now()

    # ------------------------------------------------------------------ the robot's state
    def forget_state(self) -> None:
        """Read the robot afresh at the next :meth:`state` (after a command, on resume)."""
        self._state = None
        self._stance_cache = None

    def state(self) -> LinkState:
        """The robot's state, read once after each command."""
        if self._state is None:
            self._state = self.link.state()
        return self._state

    def now(self) -> float:
        """Mission time [s] (the robot's clock; 0 if it has none)."""
        try:
            return float(self.state().t)
        except (AttributeError, AthleteOptError, TypeError, ValueError):
            return 0.0

    def stance(self, terrain: Terrain | None = None) -> Stance:
        """The planners' view of the robot: the measured chassis pose and feet.

        Feet in contact are snapped to ``terrain`` (the observed map) when one is given.
        """
        if self._stance_cache is not None and self._stance_cache[0] is terrain:
            return self._stance_cache[1]
        st = self.state()
        q = np.asarray(st.q, dtype=float)
        contacts = np.asarray(st.contacts, dtype=bool)
        stance = self.robot.stance_from_q(q, contacts)
        if terrain is not None:
            stance = self._snapped(stance, q, contacts, terrain)
        self._stance_cache = (terrain, stance)
        return stance

    def _snapped(
        self, stance: Stance, q: np.ndarray, contacts: np.ndarray, terrain: Terrain
    ) -> Stance:
        feet = stance.feet.copy()
        z = terrain.height_at(feet[:, :2], outside="nan")
        ok = contacts & np.isfinite(z)
        feet[ok, 2] = z[ok]
        chassis = se3_from_pose2(stance.pose2, stance.height)
        normals = stance.normals.copy()
        if ok.any():
            normals[ok] = terrain.normal_at(feet[ok, :2])
        wheels = np.array([q[self.robot.wheel_q_index(i)] for i in range(6)])
        try:
            return Stance.from_feet(self.robot, chassis, feet, contacts, normals, wheels=wheels)
        except AthleteOptError:
            return stance

    def arrived(self, xy: Any, tolerance: float | None = None) -> bool:
        """Chassis within ``tolerance`` (default ``goal_tolerance``) of ``xy``, six feet down."""
        st = self.state()
        tol = self.settings.goal_tolerance if tolerance is None else tolerance
        near = float(np.linalg.norm(np.asarray(st.q[:2]) - np.asarray(xy))) <= tol
        return near and bool(np.all(st.contacts))

    def arrival(self, xy: Any, terrain: Terrain | None = None) -> Arrival:
        """The measured stance against the goal ``xy``: near, settled, stable (see arrival).

        "Behind" is along :attr:`travel`, the direction of the last frame goal (the chassis
        heading before any); ``terrain`` (the cameras' map, optional) reports how far below
        its place a foot stands (the feet as measured, not snapped to it).
        """
        return check_arrival(
            self.robot,
            self.stance(),
            check_xy(xy, "the goal"),
            self.settings.goal_tolerance,
            self.settings.margin,
            direction=self.travel,
            terrain=terrain,
        )

    @staticmethod
    def margin(stance: Stance) -> float:
        """Support margin [m] of ``stance``."""
        from athlete_opt.stability import support_margin

        return float(support_margin(stance))

    # ------------------------------------------------------------------ failed commands
    def exclude(self, c: cmd.Command, start: Stance | None) -> None:
        """Record that ``c``, planned from ``start`` (None: anywhere), failed."""
        self.failed.append(c)
        if start is None:
            self.failed_from.append(None)
        else:
            p = start.pose2
            self.failed_from.append((float(p.x), float(p.y), float(p.yaw)))

    def excluded_near(self, stance: Stance) -> list[cmd.Command]:
        """The failed commands the move planner must not propose from ``stance``.

        See :func:`failures_near` (``stance``'s chassis pose against where each was planned
        to start).
        """
        return failures_near(self.failed, self.failed_from, stance.pose2)

    # ------------------------------------------------------------------ bookkeeping
    def replan(self, level: str, cause: str, detail: str) -> None:
        """Record a replanning event."""
        r = Replan(level, cause, detail, self.now())
        self.replans.append(r)
        self.progress(f"[replan] {level}: {cause}: {detail}")

    @contextmanager
    def timed(self, level: str) -> Iterator[None]:
        """Add the wall time of the block to ``planning_time[level]``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.planning_time[level] += time.perf_counter() - t0

    def review(self, suggestion: Suggestion) -> Decision:
        """The operator's decision on ``suggestion``, checked.

        Raises:
            InvalidInput: the operator returned something that is not a usable decision (not
                a :class:`Decision`, modified commands that are not commands, a goal that is
                not a finite point).
        """
        d = self.operator.review(suggestion)
        if not isinstance(d, Decision):
            raise InvalidInput(f"the operator must return a Decision, got {d!r}")
        if d.action is Action.MODIFY and not all(isinstance(c, cmd.Command) for c in d.commands):
            raise InvalidInput("a MODIFY decision must list commands (athlete_opt.commands)")
        if d.action is Action.CHANGE_GOAL:
            check_xy(d.goal.get("goal_xy"), "the operator's goal_xy")
        return d

    # ------------------------------------------------------------------ terrain and route map
    def route_planner(self) -> RoutePlanner:
        """The route planner on the satellite map, refined by what the cameras have seen."""
        from athlete_opt.route import RoutePlanner

        if self.route_map is None:
            kw = {} if self.cell_size is None else {"cell_size": self.cell_size}
            self.route_map = RoutePlanner(self.satellite, **kw)
        return self.route_map

    def route_cell(self) -> float:
        """Cell size [m] of the route grid."""
        return float(self.route_planner().cell_size)

    def observe(self) -> Terrain:
        """New camera terrain fused into the terrain memory; the planners' map of this window.

        See :class:`~athlete_opt.executive.terrain_memory.TerrainMemory`: observations are
        averaged by their noise, single-cell spikes are median-filtered and blind spots (behind
        the legs, under the robot) near known ground are filled (the paper: "fill in some
        blindspot information"). The route map takes the camera map's cells (but the robot's
        own cell).
        """
        with self.timed("cspace"):
            local = self.link.observe_terrain()
            viewpoint = np.asarray(self.state().q[:3], dtype=float)
            local = self.memory.update(local, viewpoint)
            self.local = local
        self._refine_route_map(local, viewpoint[:2])
        self.db.post(
            "telemetry",
            "terrain",
            {"known_fraction": float(local.known_fraction)},
            owner="cspace",
            status=TokenStatus.ACHIEVED,
        )
        return local

    def _refine_route_map(self, local: Terrain, here: np.ndarray) -> None:
        with self.timed("route"):
            rp = self.route_planner()
            try:
                self.route_map = rp.refine(local, keep=[tuple(here)])
            except InvalidInput:  # a camera map too coarse for the route cells: keep it
                pass

    # ------------------------------------------------------------------ commands
    def execute(self, c: cmd.Command, parent: int) -> LinkResult:
        """Send ``c`` to the robot, log it (dispatched, then achieved or failed) and telemetry.

        Raises:
            InvalidInput: the robot refused ``c`` before moving (a joint target beyond its
                limits, a duration beyond the robot's cap, ...); the command's token is
                failed with the robot's reason and ``c`` is counted in :attr:`refused`.
        """
        tok = self.db.post(
            "commands",
            c.kind,
            {"describe": c.describe()},
            owner="cspace",
            parent=parent,
            status=TokenStatus.DISPATCHED,
        )
        self.progress(f"[exec] {c.describe()}")
        self.forget_state()
        try:
            res = self.link.execute(c)
        except InvalidInput as exc:  # refused before anything moved: the state is unchanged
            self.refused.append((c, str(exc)))
            self.db.set_status(tok.id, TokenStatus.FAILED, f"refused before moving: {exc}")
            raise
        self._state = res.state  # the robot at the end of the command
        self.results.append(res)
        self.executed.append(c)
        st = res.state
        ratio = torque_ratio(self.robot, getattr(res, "telemetry", None), st)
        self.max_torque_ratio = max(self.max_torque_ratio, ratio)
        self.db.post(
            "telemetry",
            "state",
            {
                "t": float(getattr(st, "t", 0.0)),
                "base": np.round(np.asarray(st.q[:3], dtype=float), 4).tolist(),
                "contacts": [bool(b) for b in st.contacts],
                "status": res.status.value,
            },
            owner="cspace",
            parent=tok.id,
            status=TokenStatus.ACHIEVED,
        )
        if res.status.success:
            self.db.set_status(tok.id, TokenStatus.ACHIEVED, "executed")
            try:
                self.stances.append(self.robot.stance_from_q(np.asarray(st.q), st.contacts))
            except AthleteOptError:
                pass
        else:
            self.db.set_status(
                tok.id, TokenStatus.FAILED, f"{res.status.value} {getattr(res, 'message', '')}"
            )
        return res

    def budget(self) -> dict[str, int | None]:
        """The run's counted budgets and what was spent of them (JSON-safe)."""
        return {
            "move_plans": self.move_plans,
            "move_expansions": self.move_expansions,
            "move_budget": self.settings.move_budget,
            "move_nodes": self.settings.move_nodes,
            "chassis_goals": self.cycles,
            "max_cycles": self.max_cycles,
        }

    def min_margin(self) -> float:
        """Smallest support margin [m] of the executed stances (inf before any)."""
        margins = [self.margin(s) for s in self.stances]
        return min(margins) if margins else math.inf


def failures_near(
    failed: list[cmd.Command],
    starts: list[tuple[float, float, float] | None],
    here: Pose2,
) -> list[cmd.Command]:
    """The commands of ``failed`` planned to start near the chassis pose ``here``.

    A command belongs to a place: a roll, a shift or a step that failed from one chassis
    pose says nothing of the same command elsewhere (the move planner compares rolls by
    length and heading, shifts by their offset, not by where they start). Only the commands
    whose start ``starts[k]`` (x [m], y [m], yaw [rad]; None: anywhere) is within
    :data:`EXCLUDE_RADIUS` and :data:`EXCLUDE_YAW` of ``here`` are returned. Base camp seed 3:
    a 4.09 m roll at 0 deg that aborted at x = 92.8 m, excluded run-wide, forbade the
    straight roll at x = 112.4 m, 20 m on, where it was the only move making progress.
    """
    out = []
    for c, at in zip(failed, starts, strict=True):
        if at is None:
            out.append(c)
            continue
        near = math.hypot(at[0] - here.x, at[1] - here.y) <= EXCLUDE_RADIUS
        if near and abs(math.remainder(at[2] - here.yaw, math.tau)) <= EXCLUDE_YAW:
            out.append(c)
    return out


def utilization(robot: AthleteModel, tau: np.ndarray) -> np.ndarray:
    """``|tau| / effort limit`` per row of ``tau`` (``(..., nv)``); 0 on the base rows."""
    lim = np.asarray(robot.effort_limit, dtype=float)
    return np.abs(tau) / np.where(lim > 0, lim, np.inf)


def torque_ratio(robot: AthleteModel, telemetry: Any, state: Any) -> float:
    """Largest joint torque utilisation in a command's telemetry and its final state."""
    taus = []
    tau_log = getattr(telemetry, "tau", None) if telemetry is not None else None
    if tau_log is not None:
        taus.append(np.asarray(tau_log, dtype=float).reshape(-1, robot.model.nv))
    tau = getattr(state, "tau", None)
    if tau is not None:
        taus.append(np.asarray(tau, dtype=float).reshape(1, -1))
    if not taus:
        return 0.0
    return float(np.max(utilization(robot, np.vstack(taus))))
