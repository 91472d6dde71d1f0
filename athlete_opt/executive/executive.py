"""The executive: four planners as reactors on one plan database, driving the robot.

After the paper's architecture (IDEA / T-REX coordination): each reactor owns timelines in the
:class:`~athlete_opt.executive.plandb.PlanDatabase`, posts goals only to the reactor just below
it and monitors only that one — route -> chassis -> move -> C-space (which talks to the robot).
Replanning is triggered by

1. a goal the lower reactor could not achieve: the goal is disallowed and the owner replans,
   or gives up and fails its own goal upward (possibly up to the route, which reroutes around
   the place where the lower levels failed);
2. a state change that makes the plan inconsistent: after each command the C-space reactor
   posts the telemetry; the move reactor replans only when the next planned command can no
   longer be achieved from the actual state (the paper: "re-planning is only required when the
   planned position of the subsequent move can no longer be achieved"). The route's map is
   state too: every camera terrain refines the route cells it covers
   (:meth:`~athlete_opt.route.RoutePlanner.refine`), and before each chassis goal the route
   reactor replans if the rest of its route now costs clearly more than the best route on the
   refined map (cause ``map_changed``);
3. the operator editing a goal (a :class:`~athlete_opt.executive.operator.Decision` with
   ``CHANGE_GOAL``) or rejecting a suggestion.

A refused command (force-sensor drift) is answered with a ``Recalibrate`` — offered to the
operator like any other command — and retried.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from athlete_opt import commands as cmd
from athlete_opt.errors import AthleteOptError, InvalidInput
from athlete_opt.executive.operator import Action, AutoApprove, Operator, Suggestion
from athlete_opt.executive.plandb import PlanDatabase, TokenStatus
from athlete_opt.executive.terrain_memory import TerrainMemory
from athlete_opt.geometry import Pose2, se3_from_pose2, wrap_angle
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["Executive", "ExecutiveResult", "Replan"]


@dataclass
class Replan:
    """One replanning event.

    Attributes:
        level: the reactor that replanned (``route``, ``chassis``, ``move``, ``cspace``).
        cause: ``goal_failed``, ``state_changed``, ``operator``, ``command_failed``,
            ``refused``.
        detail: what happened, in words.
        t: simulated time [s] when it happened.
    """

    level: str
    cause: str
    detail: str
    t: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        return {"level": self.level, "cause": self.cause, "detail": self.detail, "t": self.t}


@dataclass
class ExecutiveResult:
    """Outcome of :meth:`Executive.run`.

    Attributes:
        status: ``OK`` when the robot reached the goal; else why not (``NO_PATH``,
            ``TIPPED``, ``TIMEOUT`` …).
        commands: the commands executed, in order.
        replans: every replanning event, in order.
        log_path: the plan database's JSON log (None if not logged).
        planning_time: wall time [s] per level (route, chassis, move, cspace).
        simulated_time: simulated seconds of execution.
        min_margin: smallest support margin [m] over the executed plan's stances.
        max_torque_ratio: largest |tau|/limit seen in execution telemetry.
        message: why it stopped.
        db: the plan database.
    """

    status: Status
    commands: list[cmd.Command]
    replans: list[Replan]
    log_path: Path | None
    planning_time: dict[str, float]
    simulated_time: float
    min_margin: float
    max_torque_ratio: float
    message: str
    db: PlanDatabase = field(repr=False)
    results: list[Any] = field(default_factory=list, repr=False)

    @property
    def success(self) -> bool:
        """True when the goal was reached."""
        return self.status is Status.OK

    def counts(self) -> dict[str, int]:
        """Executed commands by kind."""
        out: dict[str, int] = {}
        for c in self.commands:
            out[c.kind] = out.get(c.kind, 0) + 1
        return out

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary (what ``athlete-opt demo`` writes to summary.json)."""
        causes: dict[str, int] = {}
        for r in self.replans:
            causes[f"{r.level}:{r.cause}"] = causes.get(f"{r.level}:{r.cause}", 0) + 1
        return {
            "success": self.success,
            "status": self.status.value,
            "message": self.message,
            "commands_by_kind": self.counts(),
            "n_commands": len(self.commands),
            "replans": len(self.replans),
            "replan_causes": causes,
            "simulated_time_s": round(self.simulated_time, 3),
            "planning_time_s": {k: round(v, 4) for k, v in self.planning_time.items()},
            "min_margin_m": round(self.min_margin, 4) if math.isfinite(self.min_margin) else None,
            "max_torque_ratio": round(self.max_torque_ratio, 4),
            "log_path": str(self.log_path) if self.log_path else None,
        }


class _GoalFailed(Exception):
    """A reactor's goal could not be achieved (carries the reason upward)."""

    def __init__(
        self, reason: str, where: np.ndarray | None = None, toward: np.ndarray | None = None
    ) -> None:
        super().__init__(reason)
        self.reason = reason
        self.where = where
        self.toward = toward  # the route point just ahead of the robot when it got stuck


class _Tipped(Exception):
    pass


class Executive:
    """Closed-loop planning and execution with an operator in the loop.

    Args:
        robot: the robot model.
        sim: the robot to drive (an :class:`athlete_opt.sim.Simulator`, or anything with
            ``state()``, ``execute(cmd)``, ``observe_terrain()``, ``satellite_map(cell)`` and
            ``robot``).
        operator: reviews every suggestion (default :class:`AutoApprove`).
        log_path: JSON log of the plan database (default: none).
        horizon: how far ahead [m] chassis goals are posted along the route (default: the
            cameras' range, ``sim.cameras.max_range`` or 10 m, less the hexagon's radius, the
            wheel and 0.5 m, so that the target's feet are in view).
        move_horizon: how much of the chassis plan [m] one move plan covers.
        margin: support margin [m] required of every planned stance.
        max_cycles: budget of chassis goals for one run (default: 3 per horizon length of the
            straight line to the goal, at least 40); beyond it the run stops with ``TIMEOUT``.
        max_retries: replans a reactor attempts before failing its goal upward.
        goal_tolerance: distance [m] to the goal that counts as arrived.
        plan_trajectories: refine every step with the C-space planner before review.
        progress: callable receiving one-line progress messages (e.g. ``print``).
        memory: the terrain memory fusing camera observations (default
            :class:`~athlete_opt.executive.terrain_memory.TerrainMemory` with the simulator's
            stereo noise model).
        strain_threshold: torque utilisation (|tau| / limit, measured) above which a leg of a
            six-foot stance counts as strained after a command: rolling on uneven ground
            builds internal forces between the wheels that the planners' force model does
            not have, so the strained legs are lifted and put down (``Recalibrate``, offered
            to the operator) before the next command needs their reserve.
        reroute_gain: before each chassis goal the route is replanned on the camera-refined
            map; the new route replaces the old one when it costs less than ``(1 -
            reroute_gain)`` times the rest of the old one (hysteresis), in [0, 1).
        waypoint_tolerance: distance [m] from an intermediate chassis goal (a route point, not
            the run's goal) that counts as reached when no chassis plan gets within a lattice
            step of the point itself.
    """

    def __init__(
        self,
        robot: AthleteModel,
        sim: Any,
        operator: Operator | None = None,
        log_path: str | Path | None = None,
        horizon: float | None = None,
        move_horizon: float = 4.0,
        margin: float = 0.1,
        max_cycles: int | None = None,
        max_retries: int = 3,
        goal_tolerance: float = 0.5,
        plan_trajectories: bool = True,
        progress: Any = None,
        memory: TerrainMemory | None = None,
        strain_threshold: float = 0.6,
        reroute_gain: float = 0.1,
        waypoint_tolerance: float = 1.5,
    ) -> None:
        if not isinstance(robot, AthleteModel):
            raise InvalidInput("robot must be an AthleteModel")
        for name in ("state", "execute", "observe_terrain"):
            if not callable(getattr(sim, name, None)):
                raise InvalidInput(f"sim must provide {name}()")
        self.robot = robot
        self.sim = sim
        self.operator = operator or AutoApprove()
        self.log_path = Path(log_path) if log_path is not None else None
        if horizon is None:
            view = float(getattr(getattr(sim, "cameras", None), "max_range", 10.0))
            reach = robot.NOMINAL_FOOT_RADIUS + robot.leg.wheel_radius + 0.5
            horizon = max(2.0, view - reach)
        if not math.isfinite(float(horizon)) or float(horizon) <= 0:
            raise InvalidInput(f"horizon must be a positive distance [m], got {horizon!r}")
        self.horizon = float(horizon)
        self.move_horizon = float(move_horizon)
        self.margin = float(margin)
        if max_cycles is not None and (
            isinstance(max_cycles, bool)
            or not isinstance(max_cycles, (int, np.integer))
            or max_cycles < 1
        ):
            raise InvalidInput(f"max_cycles must be a positive integer or None, got {max_cycles!r}")
        self._max_cycles = None if max_cycles is None else int(max_cycles)
        self.max_cycles = 40 if max_cycles is None else int(max_cycles)
        self.max_retries = int(max_retries)
        self.goal_tolerance = float(goal_tolerance)
        self.plan_trajectories = bool(plan_trajectories)
        self.progress = progress or (lambda msg: None)
        if not 0.0 < float(strain_threshold) <= 1.0:
            raise InvalidInput(f"strain_threshold must be in (0, 1], got {strain_threshold!r}")
        self.strain_threshold = float(strain_threshold)
        self.db = PlanDatabase(self.log_path, clock=self._now)
        self.memory = memory if memory is not None else TerrainMemory()
        self._local: Terrain | None = None
        self._route_map: Any = None  # the route planner, refined by every observation
        self.reroute_gain = _number(reroute_gain, "reroute_gain", lo=0.0, hi=1.0, hi_open=True)
        self.waypoint_tolerance = _number(waypoint_tolerance, "waypoint_tolerance", lo=0.0)
        if self.waypoint_tolerance <= 0.0:
            raise InvalidInput("waypoint_tolerance must be a positive distance [m]")
        self.move_timeout = 30.0
        self._begin()

    def _begin(self) -> None:
        """Reset the per-run state: what a run reports and the budgets it spends.

        The plan database and the terrain memory carry over from run to run.
        """
        self.replans: list[Replan] = []
        self.executed: list[cmd.Command] = []
        self.results: list[Any] = []
        self.planning_time = {"route": 0.0, "chassis": 0.0, "move": 0.0, "cspace": 0.0}
        self.stances: list[Stance] = []
        self.max_torque_ratio = 0.0
        self._blocked: list[tuple[float, float, float]] = []  # (x, y, radius) the route avoids
        self._cycles = 0
        self._t0_sim = self._now()
        self._failed: list[cmd.Command] = []
        self._recal_failures = 0
        self._wp_done = 0  # waypoints visited

    # ------------------------------------------------------------------ utilities
    def _now(self) -> float:
        try:
            return float(self.sim.state().t)
        except (AttributeError, AthleteOptError, TypeError):
            return 0.0

    def _replan(self, level: str, cause: str, detail: str) -> None:
        r = Replan(level, cause, detail, self._now())
        self.replans.append(r)
        self.progress(f"[replan] {level}: {cause}: {detail}")

    def current_stance(self, terrain: Terrain | None = None) -> Stance:
        """The planner's view of the robot: the measured chassis pose and feet.

        Feet in contact are snapped to the (observed) terrain when one is given.
        """
        st = self.sim.state()
        q = np.asarray(st.q, dtype=float)
        contacts = np.asarray(st.contacts, dtype=bool)
        stance = self.robot.stance_from_q(q, contacts)
        if terrain is None:
            return stance
        feet = stance.feet.copy()
        z = terrain.height_at(feet[:, :2], outside="nan")
        ok = contacts & np.isfinite(z)
        feet[ok, 2] = z[ok]
        pose = stance.pose2
        chassis = se3_from_pose2(pose, stance.height)
        normals = stance.normals.copy()
        if ok.any():
            normals[ok] = terrain.normal_at(feet[ok, :2])
        wheels = np.array([q[self.robot.wheel_q_index(i)] for i in range(6)])
        try:
            return Stance.from_feet(self.robot, chassis, feet, contacts, normals, wheels=wheels)
        except AthleteOptError:
            return stance

    # ------------------------------------------------------------------ the loop
    def run(
        self,
        goal_xy: Any,
        satellite: Terrain | None = None,
        waypoints: Any = (),
        cell_size: float | None = None,
    ) -> ExecutiveResult:
        """Drive the robot to ``goal_xy`` (world, m) and return what happened.

        Args:
            goal_xy: the route goal.
            satellite: the low-resolution map for the route (default ``sim.satellite_map()``).
            waypoints: route waypoints visited in order.
            cell_size: route grid cell [m] (default: the route planner's).
        """
        goal = np.asarray(goal_xy, dtype=float).reshape(-1)
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise InvalidInput(f"goal_xy must be a finite (x, y), got {goal_xy!r}")
        if satellite is None:
            satellite = self.sim.satellite_map()
        self.satellite = satellite
        self._route_map = None
        self._begin()
        if self._max_cycles is None:
            here = np.asarray(self.sim.state().q[:2], dtype=float)
            legs = math.ceil(float(np.linalg.norm(goal - here)) / self.horizon)
            self.max_cycles = max(40, 3 * legs)
        self.waypoints = [tuple(map(float, w)) for w in waypoints]
        self.cell_size = cell_size
        status, message = Status.OK, "goal reached"
        top = self.db.post(
            "route", "goto", {"goal": goal.tolist(), "waypoints": self.waypoints}, owner="operator"
        )
        try:
            self._route_reactor(top.id, goal)
            self.db.set_status(top.id, TokenStatus.ACHIEVED, "robot at the goal")
        except _GoalFailed as exc:
            status, message = Status.NO_PATH, exc.reason
            self.db.set_status(top.id, TokenStatus.FAILED, exc.reason)
        except _Tipped as exc:
            status, message = Status.TIPPED, str(exc)
            self.db.set_status(top.id, TokenStatus.FAILED, message)
        except _Budget as exc:
            status, message = Status.TIMEOUT, str(exc)
            self.db.set_status(top.id, TokenStatus.FAILED, message)
        except _Stuck as exc:
            status, message = Status.FAILED, str(exc)
            self.db.set_status(top.id, TokenStatus.FAILED, message)
        except AthleteOptError as exc:  # e.g. the robot left the map: stop, say why
            status, message = Status.FAILED, f"{type(exc).__name__}: {exc}"
            self.db.set_status(top.id, TokenStatus.FAILED, message)
        margins = [self._margin(s) for s in self.stances]
        return ExecutiveResult(
            status=status,
            commands=list(self.executed),
            replans=list(self.replans),
            log_path=self.log_path,
            planning_time=dict(self.planning_time),
            simulated_time=self._now() - self._t0_sim,
            min_margin=min(margins) if margins else math.inf,
            max_torque_ratio=self.max_torque_ratio,
            message=message,
            db=self.db,
            results=list(self.results),
        )

    @staticmethod
    def _margin(stance: Stance) -> float:
        from athlete_opt.stability import support_margin

        return float(support_margin(stance))

    # ------------------------------------------------------------------ route reactor
    @property
    def route_map(self) -> Any:
        """The route planner: the satellite map refined by the camera terrains (None before run).

        See :meth:`~athlete_opt.route.RoutePlanner.refine`; ``observed_mask`` says which cells
        the cameras have replaced.
        """
        return self._route_map

    def _route_planner(self) -> Any:
        """The route planner on the satellite map, refined by what the cameras have seen."""
        from athlete_opt.route import RoutePlanner

        if self._route_map is None:
            kw = {} if self.cell_size is None else {"cell_size": self.cell_size}
            self._route_map = RoutePlanner(self.satellite, **kw)
        return self._route_map

    def _route_plan(self, start: np.ndarray, goal: np.ndarray) -> Any:
        t0 = time.perf_counter()
        plan = self._route_planner().plan(
            tuple(start),
            tuple(goal),
            waypoints=tuple(self.waypoints[self._wp_done :]),
            keep_out=self._blocked,
            leave_start=True,  # the robot stands in its cell, whatever the map says of it
        )
        self.planning_time["route"] += time.perf_counter() - t0
        return plan

    def _refine_route_map(self, local: Terrain, here: np.ndarray) -> None:
        """Route cells the camera map covers take its data (not the robot's own cell)."""
        t0 = time.perf_counter()
        rp = self._route_planner()
        try:
            self._route_map = rp.refine(local, keep=[tuple(here)])
        except AthleteOptError:  # a camera map too coarse for the route cells: keep the old map
            pass
        self.planning_time["route"] += time.perf_counter() - t0

    def _check_route(
        self, cells: list[tuple[int, int]], here: np.ndarray, goal: np.ndarray
    ) -> None:
        """Raise :class:`_Reroute` if the refined map makes the rest of the route too dear.

        The rest of the current route (from the robot's cell, joined to the nearest route cell
        next to it) is priced on the refined map, keep-out discs included; a new route wins if
        it costs less than ``(1 - reroute_gain)`` times that (hysteresis: no flip-flopping
        between near-equal routes).
        """
        if self._route_map is None or not self._route_map.observed_mask.any() or not cells:
            return
        new = self._route_plan(here, goal)
        if not new.status.success or list(new.cells) == list(cells):
            return
        me = self._route_map.cell_of(here)
        ring = [max(abs(r - me[0]), abs(c - me[1])) for r, c in cells]
        k = len(ring) - 1 - int(np.argmin(ring[::-1]))  # the furthest along of the nearest
        if ring[k] > 1:
            old = math.inf  # the robot is off its route: the route no longer describes it
        else:
            rest = list(cells[k:]) if ring[k] == 0 else [me, *cells[k:]]
            old = new.cost_of(rest) if len(rest) > 1 else 0.0
        if new.cost < (1.0 - self.reroute_gain) * old:
            raise _Reroute(
                f"the cameras changed the route map: the rest of the route costs {old:.0f} s, a "
                f"new route {new.cost:.0f} s"
            )

    def _route_reactor(self, token_id: int, goal: np.ndarray) -> None:
        """Plan the route, follow it, reroute when a chassis goal fails or the map changes.

        Every failure keeps the route out of the place where it happened, so the reroutes
        end (the grid is finite); ``max_retries`` bounds the failures within 1.5 route cells
        of one place, and ``max_cycles`` the chassis goals of the whole run.
        """
        failed_at: list[np.ndarray] = []
        while True:
            here = self.current_stance().pose2
            if self._arrived(goal):
                return
            rplan = self._route_plan(here.xy, goal)
            if not rplan.status.success:
                raise _GoalFailed(
                    f"route planner: {rplan.status.value}: {getattr(rplan, 'message', '')}"
                )
            rtok = self.db.post(
                "route",
                "route",
                {"xy": np.round(rplan.xy, 3).tolist(), "cost": float(rplan.cost)},
                owner="route",
                parent=token_id,
                status=TokenStatus.PLANNED,
            )
            self.progress(f"[route] {len(rplan.xy)} waypoints, cost {rplan.cost:.1f}")
            try:
                self._follow_route(
                    rtok.id, np.asarray(rplan.xy, dtype=float), goal, list(rplan.cells)
                )
                self.db.set_status(rtok.id, TokenStatus.ACHIEVED, "goal reached")
                return
            except _GoalFailed as exc:
                self.db.set_status(rtok.id, TokenStatus.FAILED, exc.reason)
                here = self.current_stance().pose2  # where the robot is now
                where = exc.where if exc.where is not None else here.xy
                cell = self._route_cell()
                dist = float(np.linalg.norm(np.asarray(where) - here.xy))
                if dist < 0.75 * cell and exc.toward is not None:
                    # stuck where it stands: what blocks it lies ahead on the route; keep out
                    # of the route cell just ahead
                    ahead = float(np.linalg.norm(np.asarray(exc.toward) - here.xy))
                    if ahead >= 0.75 * cell:
                        where, dist = np.asarray(exc.toward, dtype=float), ahead
                if dist < 0.75 * cell:
                    raise _GoalFailed(
                        f"{exc.reason} (at the robot's own position: nothing to reroute around)"
                    ) from exc
                if np.linalg.norm(np.asarray(where) - goal) < 0.75 * cell:
                    raise _GoalFailed(
                        f"{exc.reason} (at the goal itself: no route can avoid it; move the goal)"
                    ) from exc
                where = np.asarray(where, dtype=float)
                near = sum(float(np.linalg.norm(w - where)) < 1.5 * cell for w in failed_at)
                if near >= self.max_retries:
                    raise
                failed_at.append(where)
                # keep out of the failed goal (never over the robot's own cell) and of what
                # the cameras showed impassable: the satellite map got it wrong
                radius = min(2.0, max(0.25, dist - cell))
                self._blocked.append((float(where[0]), float(where[1]), radius))
                self._blocked.extend(self._observed_keep_out(here.xy))
                self._replan(
                    "route",
                    "goal_failed",
                    f"reroute around ({where[0]:.1f}, {where[1]:.1f}): {exc.reason}",
                )
            except _Reroute as exc:
                self.db.set_status(rtok.id, TokenStatus.FAILED, f"superseded: {exc}")
                self._replan("route", "map_changed", str(exc))
            except _GoalChanged as exc:
                goal = exc.goal
                self.db.update_params(token_id, {"goal": goal.tolist()}, "operator changed goal")
                self._replan("route", "operator", f"new goal ({goal[0]:.1f}, {goal[1]:.1f})")

    def _observed_keep_out(self, here: np.ndarray) -> list[tuple[float, float, float]]:
        """Route cells the cameras saw impassable, as keep-out discs (not the robot's own).

        The observed terrain is classified the way the route planner classifies the satellite
        map (:class:`~athlete_opt.route.RoutePlanner` on the camera map, route-sized cells, on
        the camera map's own grid); each impassable cell becomes a disc of half a cell around
        its centre. The refined route map already excludes those cells; the discs, on a grid
        offset from the route's, widen them by up to half a cell, so that a route replanned
        after a failure keeps the robot's footprint (a route cell wide) off the obstacle.
        """
        from athlete_opt.route import CellClass, RoutePlanner

        if self._local is None:
            return []
        cell = self._route_cell()
        try:
            rp = RoutePlanner(self._local, cell_size=cell, edge_margin=0.0)
        except AthleteOptError:
            return []
        rows, cols = np.nonzero(rp.cell_class == CellClass.IMPASSABLE)
        if rows.size == 0:
            return []
        centres = rp.cell_center(np.column_stack([rows, cols]))
        r = 0.5 * rp.cell_size
        far = np.linalg.norm(centres - np.asarray(here)[None, :], axis=1) > rp.cell_size + r
        return [(float(x), float(y), r) for x, y in centres[far]]

    def _arrived(self, xy: Any, tolerance: float | None = None) -> bool:
        """Chassis within ``tolerance`` (default ``goal_tolerance``) of ``xy``, six feet down."""
        st = self.sim.state()
        tol = self.goal_tolerance if tolerance is None else tolerance
        near = float(np.linalg.norm(np.asarray(st.q[:2]) - np.asarray(xy))) <= tol
        return near and bool(np.all(st.contacts))

    def _route_cell(self) -> float:
        """Cell size [m] of the route grid (what a blocked disc is rounded up to)."""
        return float(self._route_planner().cell_size)

    def _horizon_point(
        self, xy: np.ndarray, here: np.ndarray, goal: np.ndarray, distance: float | None = None
    ) -> np.ndarray:
        """The route point ``distance`` (default ``horizon``) metres ahead of ``here``, or the goal.

        Straight-line distance. ``here`` is first projected onto the route polyline; the search
        runs forward from there, so route points the robot has already passed are never
        targets again.
        """
        horizon = self.horizon if distance is None else float(distance)
        if np.linalg.norm(goal - here) <= horizon:
            return goal
        pts = np.vstack([np.asarray(xy, dtype=float).reshape(-1, 2), goal])
        start, k0 = pts[0], 0
        best = math.inf
        for k in range(len(pts) - 1):
            a, b = pts[k], pts[k + 1]
            ab = b - a
            u = float(np.clip((here - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
            d = float(np.linalg.norm(a + u * ab - here))
            if d < best - 1e-9:
                best, start, k0 = d, a + u * ab, k
        rest = np.vstack([start, pts[k0 + 1 :]])
        for k in range(1, len(rest)):
            if np.linalg.norm(rest[k] - here) > horizon:
                a, b = rest[k - 1], rest[k]
                lo, hi = 0.0, 1.0
                for _ in range(40):
                    mid = 0.5 * (lo + hi)
                    if np.linalg.norm(a + mid * (b - a) - here) > horizon:
                        hi = mid
                    else:
                        lo = mid
                return a + lo * (b - a)
        return goal

    def _follow_route(
        self, rtok: int, xy: np.ndarray, goal: np.ndarray, cells: list[tuple[int, int]]
    ) -> None:
        while True:
            here = self.current_stance().pose2
            if self._arrived(goal):
                return
            # a waypoint within a route cell of the robot is visited: reroutes skip it
            while (
                self._wp_done < len(self.waypoints)
                and float(np.linalg.norm(here.xy - np.asarray(self.waypoints[self._wp_done])))
                <= self._route_cell()
            ):
                self._wp_done += 1
            self._check_route(cells, here.xy, goal)
            self._cycles += 1
            if self._cycles > self.max_cycles:
                raise _Budget(f"stopped after {self.max_cycles} planning cycles")
            target = self._horizon_point(xy, here.xy, goal)
            ctok = self.db.post(
                "chassis", "at", {"xy": np.round(target, 3).tolist()}, owner="route", parent=rtok
            )
            try:
                final = bool(np.linalg.norm(target - goal) < 1e-9)
                self._chassis_reactor(ctok.id, target, final)
                self.db.set_status(ctok.id, TokenStatus.ACHIEVED, "chassis goal reached")
            except _GoalFailed as exc:
                # the chassis reactor has already retried: fail the route upward
                self.db.set_status(ctok.id, TokenStatus.DISALLOWED, exc.reason)
                now = self.current_stance().pose2.xy
                raise _GoalFailed(
                    f"chassis goal ({target[0]:.1f}, {target[1]:.1f}) failed: {exc.reason}",
                    where=exc.where if exc.where is not None else target,
                    toward=self._horizon_point(xy, now, goal, 1.25 * self._route_cell()),
                ) from exc

    # ------------------------------------------------------------------ chassis reactor
    def _observe(self) -> Terrain:
        """New camera terrain fused into the terrain memory; the planners' map of this window.

        See :class:`~athlete_opt.executive.terrain_memory.TerrainMemory`: observations are
        averaged by their noise, single-cell spikes are median-filtered and blind spots (behind
        the legs, under the robot) near known ground are filled (the paper: "fill in some
        blindspot information").
        """
        t0 = time.perf_counter()
        local = self.sim.observe_terrain()
        viewpoint = np.asarray(self.sim.state().q[:3], dtype=float)
        local = self.memory.update(local, viewpoint)
        self._local = local
        self.planning_time["cspace"] += time.perf_counter() - t0
        self._refine_route_map(local, viewpoint[:2])
        self.db.post(
            "telemetry",
            "terrain",
            {"known_fraction": float(local.known_fraction)},
            owner="cspace",
            status=TokenStatus.ACHIEVED,
        )
        return local

    def _chassis_plan(
        self, local: Terrain, start: Pose2, target: np.ndarray, tolerance: float | None = None
    ) -> tuple[Any, list[Pose2]]:
        """A chassis plan to ``target`` and the poses to follow (the plan's, or see below).

        The chassis planner's model freezes the feet in the nominal hexagon; the robot may
        stand where that hexagon puts a foot on a rock (after a step), so the model rejects
        its very start. Then the plan starts from one of the three nearest poses the model
        accepts (rings of a lattice step out to 1 m, three yaws), and the poses to follow are
        the actual start and that plan's: the move planner gets from the real stance onto it.
        """
        from athlete_opt.chassis import ChassisPlanner

        t0 = time.perf_counter()
        cp = ChassisPlanner(self.robot, local)
        goal = Pose2(float(target[0]), float(target[1]), start.yaw)
        kw = {"tolerance": tolerance, "yaw_tolerance": math.pi}
        plan = cp.plan(start, goal, **kw)
        lead_in: list[Pose2] = []
        if not plan.status.success and not _feasible(cp, start):
            candidates = [p for p in _nearby_poses(start, cp.step, cp.yaw_step) if _feasible(cp, p)]
            for p in candidates[:3]:  # the nearest three: a goal none reaches is the goal's fault
                alt = cp.plan(p, goal, **kw)
                if alt.status.success:
                    self._replan(
                        "chassis",
                        "start_infeasible",
                        f"{plan.message}; planning from ({p.x:.2f}, {p.y:.2f}) m, "
                        f"{math.degrees(p.yaw):.0f} deg instead",
                    )
                    plan, lead_in = alt, [start]
                    break
        if plan.status.success and not lead_in and len(plan.poses) > 2:
            # operators prefer the simple motion: keep the straight line to the plan's end (a
            # translation at the start's yaw, then a turn in place to the end's) when it is
            # feasible and needs no more foot elevation events than the plan
            end = plan.poses[-1]
            n = max(2, int(math.ceil(start.distance(end) / 0.25)) + 1)
            line = [
                Pose2(float(x), float(y), start.yaw)
                for x, y in zip(
                    np.linspace(start.x, end.x, n), np.linspace(start.y, end.y, n), strict=True
                )
            ]
            if abs(wrap_angle(end.yaw - start.yaw)) > 1e-6:
                line.append(Pose2(end.x, end.y, end.yaw))
            try:
                ev = cp.evaluate(line)
            except AthleteOptError:
                ev = None
            if ev is not None and ev.status.success and ev.n_events <= plan.n_events:
                plan = ev
        self.planning_time["chassis"] += time.perf_counter() - t0
        return plan, [*lead_in, *plan.poses]

    def _chassis_reactor(self, ctok: int, target: np.ndarray, final: bool = True) -> None:
        """Reach the chassis goal ``target`` (within one lattice step).

        An intermediate goal (not ``final``) is a point on a coarse route: if no plan reaches
        it, anywhere within ``waypoint_tolerance`` of it will do (the exact point may put a
        foot on a rock).
        """
        failures = 0
        avoid: list[np.ndarray] = []
        tol: float | None = None  # None: the chassis planner's default (one lattice step)
        while True:
            local = self._observe()
            if avoid:
                local = _with_obstacles(local, avoid)
            here = self.current_stance(local)
            if self._arrived(target, tol):
                return
            cplan, poses = self._chassis_plan(local, here.pose2, target, tol)
            if not cplan.status.success and tol is None and not final:
                tol = self.waypoint_tolerance
                self._replan(
                    "chassis",
                    "goal_relaxed",
                    f"no plan to ({target[0]:.1f}, {target[1]:.1f}): {cplan.message}; accepting "
                    f"any pose within {tol:.1f} m of it",
                )
                if self._arrived(target, tol):
                    return
                cplan, poses = self._chassis_plan(local, here.pose2, target, tol)
            if not cplan.status.success:
                raise _GoalFailed(
                    f"chassis planner: {cplan.status.value}: {getattr(cplan, 'message', '')}",
                    where=target,
                )
            self.db.set_status(ctok, TokenStatus.PLANNED, f"{len(poses)} poses")
            prefix = _prefix(poses, self.move_horizon)
            ftok = self.db.post(
                "frame",
                "at",
                {"pose": list(prefix[-1].as_array().round(3))},
                owner="chassis",
                parent=ctok,
            )
            try:
                self._move_reactor(ftok.id, here, prefix, local)
                self.db.set_status(ftok.id, TokenStatus.ACHIEVED, "frame goal reached")
                failures = 0
            except _GoalFailed as exc:
                self.db.set_status(ftok.id, TokenStatus.DISALLOWED, exc.reason)
                failures += 1
                if failures > self.max_retries:
                    raise _GoalFailed(
                        f"move planner failed {failures} times: {exc.reason}", where=exc.where
                    ) from exc
                if exc.where is not None:
                    avoid.append(np.asarray(exc.where, dtype=float))
                self._replan("chassis", "goal_failed", exc.reason)

    # ------------------------------------------------------------------ move reactor
    def _move_reactor(self, ftok: int, stance: Stance, poses: list[Pose2], local: Terrain) -> None:
        from athlete_opt.moves import MovePlanner

        failures = 0
        while True:
            t0 = time.perf_counter()
            mp = MovePlanner(self.robot, local, margin=self.margin)
            mplan = mp.plan(
                stance,
                poses,
                max_moves=10,
                timeout=self.move_timeout,
                max_nodes=150,
                exclude=self._failed,
            )
            self.planning_time["move"] += time.perf_counter() - t0
            if not mplan.commands:
                raise _GoalFailed(
                    mplan.failed_goal or "no move makes progress", where=np.array(poses[-1].xy)
                )
            self.progress(
                f"[move] {len(mplan.commands)} commands ({mplan.status.value}, "
                f"{mplan.solve_time:.2f} s)"
            )
            for c, why in zip(mplan.commands, mplan.rationale, strict=True):
                self.db.post(
                    _leg_timeline(c),
                    c.kind,
                    {"describe": c.describe(), "why": why},
                    owner="move",
                    parent=ftok,
                    status=TokenStatus.PLANNED,
                )
            outcome = self._cspace_reactor(ftok, mplan, local)
            if outcome == "done":
                if mplan.status is Status.OK:
                    return
                # partial plan executed: continue from the new state towards the frame goal
                stance = self.current_stance(local)
                failures += 0 if _advanced(mplan) else 1
                last = mplan.failed_goal or "a partial plan made no progress"
            else:
                failures += 1
                stance = self.current_stance(local)
                self._replan("move", outcome[0], outcome[1])
                last = f"{outcome[0]}: {outcome[1]}"
            if failures > self.max_retries:
                raise _GoalFailed(
                    f"moves failed {failures} times, the last: {last}",
                    where=np.array(poses[-1].xy),
                )
            s_here = stance.pose2
            if self._arrived(poses[-1].xy):
                return
            poses = _from_nearest(poses, s_here)

    # ------------------------------------------------------------------ C-space reactor
    def _refine(
        self, commands: list[cmd.Command], stances: list[Stance], start: Stance, terrain: Terrain
    ) -> tuple[list[cmd.Command], list[str]]:
        """C-space: joint trajectories for steps (a JointMove each); others pass through."""
        if not self.plan_trajectories:
            return list(commands), []
        from athlete_opt import trajectory

        out, notes = [], []
        prev = start
        for c, st in zip(commands, stances, strict=True):
            if isinstance(c, cmd.Step):
                t0 = time.perf_counter()
                tr = trajectory.plan_step(self.robot, prev, c.leg, np.asarray(c.target), terrain)
                self.planning_time["cspace"] += time.perf_counter() - t0
                if not tr.status.success:
                    self._failed.append(c)  # do not propose this step again
                    raise _CommandFailed(
                        "cspace",
                        f"no trajectory for {c.describe()}: "
                        f"{tr.status.value} {getattr(tr, 'message', '')}",
                    )
                out.append(tr.as_command())
                notes.append(f"{c.describe()} as a {tr.t[-1]:.1f} s joint trajectory")
            else:
                out.append(c)
            prev = st
        return out, notes

    def _cspace_reactor(self, ftok: int, mplan: Any, local: Terrain) -> str | tuple[str, str]:
        try:
            refined, notes = self._refine(mplan.commands, mplan.stances, mplan.start, local)
        except _CommandFailed as exc:
            return ("goal_failed", exc.reason)
        sugg = Suggestion(
            refined, list(mplan.rationale), level="move", context={"plan": mplan, "notes": notes}
        )
        decision = self.operator.review(sugg)
        self.db.post(
            "commands",
            "review",
            {"action": decision.action.value, "reason": decision.reason, "n": len(refined)},
            owner="cspace",
            parent=ftok,
            status=TokenStatus.ACHIEVED,
        )
        if decision.action is Action.REJECT:
            # nothing runs; the planners replan from a fresh observation and ask again (the
            # operator edits the commands or changes the goal to get something different)
            return ("operator", f"operator rejected: {decision.reason}")
        if decision.action is Action.CHANGE_GOAL:
            raise _GoalChanged(np.asarray(decision.goal["goal_xy"], dtype=float))
        to_run = decision.commands if decision.action is Action.MODIFY else refined
        planned = mplan.stances if decision.action is not Action.MODIFY else [None] * len(to_run)
        for k, c in enumerate(to_run):
            res = self._execute(c, ftok)
            if res.status is Status.TIPPED:
                raise _Tipped(f"the robot tipped executing {c.describe()}")
            if res.status is Status.REFUSED:
                ok = self._recalibrate(ftok, tuple(getattr(res, "legs", ())))
                if not ok:
                    return ("refused", f"{c.describe()} refused, recalibration did not help")
                res = self._execute(c, ftok)
            if res.status.success or res.status is Status.SLIPPED:
                self._unstrain(ftok, res)
            if res.status is Status.SLIPPED:
                # the command ran but a wheel slid: replan from the actual state
                return ("state_changed", f"{c.describe()} slipped: {getattr(res, 'message', '')}")
            if not res.status.success:
                if k < len(mplan.commands):
                    self._failed.append(mplan.commands[k])
                if res.status in (Status.TORQUE_LIMIT, Status.TRACKING_ERROR, Status.FAILED):
                    self._relax(ftok, getattr(res, "message", ""))
                return (
                    "command_failed",
                    f"{c.describe()}: {res.status.value} {getattr(res, 'message', '')}",
                )
            # state monitoring: does the next planned command still hold from the actual state?
            if k + 1 < len(to_run) and planned[k] is not None:
                why = self._inconsistent(planned[k], to_run[k + 1], mplan, k + 1)
                if why:
                    return ("state_changed", why)
        return "done"

    def _relax(self, ftok: int, message: str = "") -> None:
        """After an aborted command: relieve the strained legs before replanning.

        An aborted command leaves the servos pushing towards a pose the robot did not reach, the
        wheels holding the tangential load by friction, and perhaps a foot in the air. The
        references are moved to the measured pose; then feet left off the ground are put down
        (``Recalibrate`` lifts a leg and lowers it until it touches), and each standing leg
        whose joint the failure names (a torque limit) is lifted and put down again, which lets
        its wheel and joints unload.
        """
        q = np.asarray(self.sim.state().q, dtype=float)
        legs_all = tuple(range(6))
        qq = np.concatenate([q[self.robot.q_indices(i)] for i in legs_all])
        relax = cmd.JointMove(
            legs=legs_all,
            t=np.array([0.0, 1.0]),
            q=np.vstack([qq, qq]),
            label="relax after an aborted command",
        )
        self._replan("cspace", "command_failed", "relax the servos and unload the strained legs")
        res = self._execute(relax, ftok)
        contacts = np.asarray(res.state.contacts, dtype=bool)
        named = {int(m) for m in re.findall(r"leg(\d)_", message)}
        down = tuple(int(i) for i in np.flatnonzero(~contacts))
        strained = tuple(sorted(i for i in named if contacts[i]))
        if down:
            self._execute(cmd.Recalibrate(legs=down), ftok)
        if strained:
            self._execute(cmd.Recalibrate(legs=strained), ftok)

    def _strained_legs(self, state: Any) -> list[tuple[int, float]]:
        """Legs of a six-foot stance working above ``strain_threshold``, most strained first."""
        tau = getattr(state, "tau", None)
        if tau is None or not np.all(state.contacts):
            return []
        ratio = _utilization(self.robot, np.asarray(tau, dtype=float))
        per_leg = [float(ratio[self.robot.v_indices(i)].max()) for i in range(6)]
        out = [(i, r) for i, r in enumerate(per_leg) if r > self.strain_threshold]
        return sorted(out, key=lambda t: -t[1])

    def _unstrain(self, ftok: int, res: Any) -> None:
        """Lift and put down the legs a command left strained (internal forces), if any."""
        strained = self._strained_legs(res.state)
        if not strained:
            return
        legs = tuple(i for i, _ in strained)
        what = ", ".join(f"leg {i} at {r:.2f}" for i, r in strained)
        d = self.operator.review(
            Suggestion(
                [cmd.Recalibrate(legs=legs)],
                [
                    f"standing legs strained ({what} of their torque limits, internal forces "
                    "from the last command): lift and put them down to release them"
                ],
                level="cspace",
            )
        )
        if d.action is Action.REJECT:
            return
        self._replan("cspace", "state_changed", f"release strained legs: {what}")
        self._execute(cmd.Recalibrate(legs=legs), ftok)

    def _recalibrate(self, ftok: int, legs: tuple[int, ...] = ()) -> bool:
        """Offer a ``Recalibrate`` of the drifted ``legs`` (all six if the refusal named none).

        Only the named legs are lifted: lifting a sound leg on a stance that can barely spare
        one is a needless risk. When ``max_retries + 1`` recalibrations in a row have failed,
        the run stops (:class:`_Stuck`): every command would be refused, and retrying shakes
        the robot until it tips.
        """
        rc = cmd.Recalibrate(legs) if legs else cmd.Recalibrate()
        d = self.operator.review(
            Suggestion(
                [rc],
                ["motors refused the command: force sensors drifted; recalibrate and retry"],
                level="cspace",
            )
        )
        if d.action is Action.REJECT:
            return False
        self._replan("cspace", "refused", f"recalibrate and retry: {rc.describe()}")
        res = self._execute(rc, ftok)
        if res.status.success:
            self._recal_failures = 0
            return True
        self._recal_failures += 1
        if self._recal_failures > self.max_retries:
            raise _Stuck(
                f"the motors refuse every command (force-sensor drift) and {rc.describe()} "
                f"failed {self._recal_failures} times in a row ({res.status.value}: "
                f"{getattr(res, 'message', '')}); the stance cannot spare the leg: recalibrate "
                "it by hand or move the robot by hand to easier ground"
            )
        if res.status in (Status.TORQUE_LIMIT, Status.TRACKING_ERROR, Status.FAILED):
            self._relax(ftok, getattr(res, "message", ""))
        return False

    def _execute(self, c: cmd.Command, ftok: int) -> Any:
        tok = self.db.post(
            "commands",
            c.kind,
            {"describe": c.describe()},
            owner="cspace",
            parent=ftok,
            status=TokenStatus.DISPATCHED,
        )
        self.progress(f"[exec] {c.describe()}")
        res = self.sim.execute(c)
        self.results.append(res)
        self.executed.append(c)
        st = res.state
        ratio = _torque_ratio(self.robot, getattr(res, "telemetry", None), st)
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

    def _inconsistent(self, planned: Stance, nxt: cmd.Command, mplan: Any, k: int) -> str:
        """Why ``nxt`` can no longer be achieved from the actual state ('' if it can)."""
        actual = self.current_stance()
        drift = float(np.linalg.norm(actual.chassis.translation - planned.chassis.translation))
        if isinstance(nxt, (cmd.Step, cmd.JointMove)):
            leg = nxt.leg if isinstance(nxt, cmd.Step) else nxt.legs[0]
            target = (
                np.asarray(nxt.target) if isinstance(nxt, cmd.Step) else mplan.stances[k].feet[leg]
            )
            try:
                self.robot.leg_ik(leg, actual.chassis, target)
            except AthleteOptError as exc:
                return f"after drifting {drift:.2f} m the next step is out of reach: {exc}"
            lifted = actual.with_contacts([c and i != leg for i, c in enumerate(actual.contacts)])
            if self._margin(lifted) < 0.0:
                return f"after drifting {drift:.2f} m leg {leg} can no longer be lifted"
            if isinstance(nxt, cmd.JointMove) and drift > 0.05:
                return f"chassis drifted {drift:.2f} m: the joint trajectory is stale"
            return ""
        if drift > 0.3:
            return f"chassis drifted {drift:.2f} m from the plan"
        return ""


class _Stuck(Exception):
    """The robot cannot execute anything any more (e.g. recalibration keeps failing)."""


class _Budget(Exception):
    pass


class _Reroute(Exception):
    """The refined route map has a clearly cheaper route than the one being followed."""


class _GoalChanged(Exception):
    def __init__(self, goal: np.ndarray) -> None:
        super().__init__("goal changed")
        self.goal = goal


class _CommandFailed(Exception):
    def __init__(self, level: str, reason: str) -> None:
        super().__init__(reason)
        self.level = level
        self.reason = reason


def _leg_timeline(c: cmd.Command) -> str:
    if isinstance(c, cmd.Step):
        return f"leg{c.leg}"
    return "frame"


def _prefix(poses: list[Pose2], length: float) -> list[Pose2]:
    """The chassis-plan poses within ``length`` metres of travel from the start."""
    out = [poses[0]]
    total = 0.0
    for a, b in zip(poses[:-1], poses[1:], strict=True):
        total += a.distance(b) + 2.5 * abs(wrap_angle(b.yaw - a.yaw))
        out.append(b)
        if total >= length:
            break
    return out


def _from_nearest(poses: list[Pose2], here: Pose2) -> list[Pose2]:
    """The remaining plan from the pose nearest ``here`` (which replaces it)."""
    d = [p.distance(here) for p in poses]
    k = int(np.argmin(d))
    rest = poses[k + 1 :]
    return [here, *rest] if rest else [here, poses[-1]]


def _advanced(mplan: Any) -> bool:
    return bool(mplan.progress) and mplan.progress[-1] > 0.05


def _number(
    value: Any, name: str, lo: float = -math.inf, hi: float = math.inf, hi_open: bool = False
) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``[lo, hi)`` if ``hi_open``).

    Raises:
        InvalidInput: naming ``name``, for anything else.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(v) or v < lo or v > hi or (hi_open and v == hi):
        bound = f"[{lo:g}, {hi:g}{')' if hi_open else ']'}"
        raise InvalidInput(f"{name} must be a finite number in {bound}, got {value!r}")
    return v


def _feasible(cp: Any, pose: Pose2) -> bool:
    """Whether the chassis planner's model accepts ``pose`` (False off its map)."""
    try:
        return bool(cp.check_pose(pose)["feasible"])
    except AthleteOptError:
        return False


def _nearby_poses(start: Pose2, step: float, yaw_step: float, reach: float = 1.0) -> list[Pose2]:
    """Poses around ``start``, nearest first.

    Rings of ``step`` out to ``reach`` [m], 8 directions a ring, yaws ``start.yaw`` and
    ``start.yaw +- yaw_step``.
    """
    out = []
    n_rings = max(1, int(math.floor(reach / step + 1e-9)))
    for k in range(1, n_rings + 1):
        r = k * step
        for j in range(8):
            a = start.yaw + j * math.pi / 4.0
            for dyaw in (0.0, yaw_step, -yaw_step):
                out.append(
                    Pose2(start.x + r * math.cos(a), start.y + r * math.sin(a), start.yaw + dyaw)
                )
    return out


def _with_obstacles(t: Terrain, spots: list[np.ndarray], radius: float = 1.0) -> Terrain:
    """A copy of ``t`` with unknown (NaN) discs where the move planner failed."""
    xx, yy = np.meshgrid(t.x, t.y)
    mask = np.zeros(t.shape, bool)
    for s in spots:
        mask |= (xx - s[0]) ** 2 + (yy - s[1]) ** 2 <= radius * radius
    return t.with_unknown(mask)


def _utilization(robot: AthleteModel, tau: np.ndarray) -> np.ndarray:
    """``|tau| / effort limit`` per row of ``tau`` (``(..., nv)``); 0 on the base rows."""
    lim = np.asarray(robot.effort_limit, dtype=float)
    return np.abs(tau) / np.where(lim > 0, lim, np.inf)


def _torque_ratio(robot: AthleteModel, telemetry: Any, state: Any) -> float:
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
    return float(np.max(_utilization(robot, np.vstack(taus))))
