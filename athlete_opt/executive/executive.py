"""The executive: four planners as reactors on one plan database, driving the robot.

After the paper's architecture (IDEA / T-REX coordination): each reactor owns timelines in the
:class:`~athlete_opt.executive.plandb.PlanDatabase`, posts goals only to the reactor just below
it and monitors only that one — route -> chassis -> move -> C-space (which talks to the robot
through the :class:`~athlete_opt.executive.context.RunContext`); see
:mod:`athlete_opt.executive.reactors`. Replanning is triggered by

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

A run killed part-way (a crash, SIGKILL) is continued with ``resume=True`` on the same log: the
plan database comes back from the log, the tokens the crash left open are closed as
interrupted, the robot's state is read afresh and the route is planned again from where the
robot stands (``route:resumed``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from athlete_opt.errors import AthleteOptError, InvalidInput
from athlete_opt.executive.context import RunContext
from athlete_opt.executive.link import RobotLink, check_link
from athlete_opt.executive.operator import AutoApprove, Operator
from athlete_opt.executive.plandb import PlanDatabase, Token, TokenStatus
from athlete_opt.executive.reactors import route
from athlete_opt.executive.reactors.handoff import Cause, RouteGoal
from athlete_opt.executive.result import ExecutiveResult, Replan
from athlete_opt.executive.settings import (
    DEFAULT_MOVE_BUDGET,
    Settings,
    check_number,
    check_xy,
)
from athlete_opt.executive.signals import OutOfBudget, Stuck, Tipped
from athlete_opt.executive.terrain_memory import TerrainMemory
from athlete_opt.robot import AthleteModel
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["Executive", "ExecutiveResult", "Replan"]


class Executive:
    """Closed-loop planning and execution with an operator in the loop.

    Args:
        robot: the robot model.
        sim: the robot to drive: a :class:`~athlete_opt.executive.link.RobotLink` (an
            :class:`athlete_opt.sim.Simulator`, or anything with ``state()``, ``execute(cmd)``,
            ``observe_terrain()`` and ``satellite_map()``).
        operator: reviews every suggestion (default :class:`AutoApprove`).
        log_path: JSON Lines log of the plan database (default: none). An existing file is
            refused unless ``resume``.
        horizon: how far ahead [m] chassis goals are posted along the route (default: the
            cameras' range, ``sim.cameras.max_range`` or 10 m, less the hexagon's radius, the
            wheel and 0.5 m, so that the target's feet are in view).
        move_horizon: how much of the chassis plan [m] one move plan covers, > 0.
        margin: support margin [m] required of every planned stance, >= 0.
        max_cycles: budget of chassis goals for one run (default: 3 per horizon length of the
            straight line to the goal, at least 40); beyond it the run stops with ``TIMEOUT``.
        max_retries: replans a reactor attempts before failing its goal upward, >= 0.
        goal_tolerance: distance [m] to the goal that counts as arrived, > 0.
        plan_trajectories: refine every step with the C-space planner before review.
        progress: callable receiving one-line progress messages (e.g. ``print``).
        memory: the terrain memory fusing camera observations (default
            :class:`~athlete_opt.executive.terrain_memory.TerrainMemory`).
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
        resume: continue the run the log at ``log_path`` holds (see the module docstring); a
            log without an open goal is appended to.
        dry_run: run each suggested move plan in :func:`athlete_opt.sim.dry_run` on the
            executive's own terrain knowledge before the operator sees it; a plan whose dry
            run fails is replanned (cause ``dry_run_failed``) and never shown.
        move_timeout: wall-clock limit [s] of one move plan (None, the default: only the move
            planner's counted budget, so the same run gives the same plans under any load).
        chassis_time_limit: wall-clock limit [s] of one chassis plan (None: the chassis
            planner's default); the planners' node budgets bound them as well.
        sync: the plan log's sync policy (``"flush"``, ``"fsync"``, ``"none"``; see
            :mod:`athlete_opt.executive.plandb`).
        recalibrate_drift: force-sensor drift [N] past which a leg is recalibrated after a
            command while the stance can spare it (the drift is estimated from the joint
            torques, :mod:`athlete_opt.executive.drift`), > 0; None: only when the motors
            refuse a command, wherever the robot then stands.
        move_nodes: search expansions one move plan may spend, >= 1.
        move_budget: search expansions all the move plans of a run may spend together
            (default :data:`~athlete_opt.executive.settings.DEFAULT_MOVE_BUDGET`), >= 1, or
            None (unbounded). Counted, not timed: once spent the run stops with ``TIMEOUT``
            at the same plan on any machine; ``ExecutiveResult.budget`` reports what was
            spent.

    Raises:
        InvalidInput: any argument out of its range or of the wrong type (the message names
            it); ``log_path`` a directory; ``resume`` without a ``log_path``.
        PlanLogExists: ``log_path`` exists and ``resume`` is False (the file is not touched).
        PlanLogError: ``resume`` on a damaged log.
    """

    def __init__(
        self,
        robot: AthleteModel,
        sim: RobotLink,
        operator: Operator | None = None,
        log_path: str | Path | None = None,
        horizon: float | None = None,
        move_horizon: float = 4.0,
        margin: float = 0.1,
        max_cycles: int | None = None,
        max_retries: int = 3,
        goal_tolerance: float = 0.5,
        plan_trajectories: bool = True,
        progress: Callable[[str], None] | None = None,
        memory: TerrainMemory | None = None,
        strain_threshold: float = 0.6,
        reroute_gain: float = 0.1,
        waypoint_tolerance: float = 1.5,
        resume: bool = False,
        dry_run: bool = False,
        move_timeout: float | None = None,
        sync: str = "flush",
        chassis_time_limit: float | None = None,
        recalibrate_drift: float | None = 150.0,
        move_nodes: int = 150,
        move_budget: int | None = DEFAULT_MOVE_BUDGET,
    ) -> None:
        if not isinstance(robot, AthleteModel):
            raise InvalidInput(f"robot must be an AthleteModel, got {type(robot).__name__}")
        link = check_link(sim)
        operator = operator if operator is not None else AutoApprove()
        if not callable(getattr(operator, "review", None)):
            raise InvalidInput(f"operator must have a review(suggestion) method, got {operator!r}")
        if progress is not None and not callable(progress):
            raise InvalidInput(f"progress must be callable (e.g. print), got {progress!r}")
        if memory is not None and not isinstance(memory, TerrainMemory):
            raise InvalidInput(f"memory must be a TerrainMemory, got {type(memory).__name__}")
        if not isinstance(resume, bool):
            raise InvalidInput(f"resume must be True or False, got {resume!r}")
        if log_path is not None and not isinstance(log_path, (str, Path)):
            raise InvalidInput(f"log_path must be a file path, got {log_path!r}")
        if resume and log_path is None:
            raise InvalidInput("resume=True needs the log_path of the run to continue")
        if horizon is None:
            view = float(getattr(getattr(sim, "cameras", None), "max_range", 10.0))
            reach = robot.NOMINAL_FOOT_RADIUS + robot.leg.wheel_radius + 0.5
            horizon = max(2.0, view - reach)
        self.settings = Settings(
            horizon=horizon,
            move_horizon=move_horizon,
            margin=margin,
            max_cycles=max_cycles,
            max_retries=max_retries,
            goal_tolerance=goal_tolerance,
            plan_trajectories=plan_trajectories,
            strain_threshold=strain_threshold,
            reroute_gain=reroute_gain,
            waypoint_tolerance=waypoint_tolerance,
            move_timeout=move_timeout,
            chassis_time_limit=chassis_time_limit,
            dry_run=dry_run,
            recalibrate_drift=recalibrate_drift,
            move_nodes=move_nodes,
            move_budget=move_budget,
        )
        if dry_run:
            from athlete_opt import sim as _sim

            if not callable(getattr(_sim, "dry_run", None)):
                raise InvalidInput("dry_run=True needs athlete_opt.sim.dry_run (not installed)")
        self.robot = robot
        self.sim = link
        self.operator = operator
        self.progress = progress or (lambda msg: None)
        self.memory = memory if memory is not None else TerrainMemory()
        self.context = RunContext(
            robot, link, None, operator, self.settings, self.memory, self.progress
        )
        self.log_path = Path(log_path) if log_path is not None else None
        self.db = PlanDatabase(self.log_path, clock=self.context.now, resume=resume, sync=sync)
        self.context.db = self.db
        self.resume = resume
        self._runs = 0

    def __getattr__(self, name: str) -> Any:
        # the settings read as attributes: ex.horizon, ex.goal_tolerance, ex.max_retries, …
        settings = self.__dict__.get("settings")
        if settings is not None and hasattr(settings, name):
            return getattr(settings, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def route_map(self) -> Any:
        """The route planner: the satellite map refined by the camera terrains (None before run).

        See :meth:`~athlete_opt.route.RoutePlanner.refine`; ``observed_mask`` says which cells
        the cameras have replaced.
        """
        return self.context.route_map

    def current_stance(self, terrain: Terrain | None = None) -> Any:
        """The planner's view of the robot (see :meth:`RunContext.stance`), read afresh."""
        self.context.forget_state()
        return self.context.stance(terrain)

    # ------------------------------------------------------------------ the loop
    def run(
        self,
        goal_xy: Any,
        satellite: Terrain | None = None,
        waypoints: Any = (),
        cell_size: float | None = None,
    ) -> ExecutiveResult:
        """Drive the robot to ``goal_xy`` (world, m) and return what happened.

        The result is ``Status.OK`` only when the robot stands at the goal settled and
        supported (:mod:`athlete_opt.executive.arrival`: the chassis within
        ``goal_tolerance``, every foot within the move planner's settle tolerance of its
        place in the final hexagon, the support margin kept), after a settling plan at the
        goal if one was needed; ``Status.PARTIAL`` when the chassis got there and the feet
        could not be settled (the message names the legs and how far off they are).

        Args:
            goal_xy: the route goal ``(x, y)`` [m].
            satellite: the low-resolution map for the route (default ``sim.satellite_map()``).
            waypoints: route waypoints ``[(x, y), ...]`` [m] visited in order.
            cell_size: route grid cell [m] (default: the route planner's).

        Raises:
            InvalidInput: a goal or waypoint that is not a finite point, a satellite map that
                is not a Terrain, a cell size that is not positive.
        """
        ctx = self.context
        goal = check_xy(goal_xy, "goal_xy")
        try:
            wps = [tuple(map(float, check_xy(w, "a waypoint"))) for w in waypoints]
        except TypeError:
            raise InvalidInput(f"waypoints must be a list of (x, y), got {waypoints!r}") from None
        if cell_size is not None:
            cell_size = check_number(cell_size, "cell_size", lo=0.0, lo_open=True, unit="m")
        if satellite is None:
            if not callable(getattr(self.sim, "satellite_map", None)):
                raise InvalidInput("pass satellite=: the robot link has no satellite_map()")
            satellite = self.sim.satellite_map()
        if not isinstance(satellite, Terrain):
            raise InvalidInput(f"satellite must be a Terrain, got {type(satellite).__name__}")
        ctx.begin(satellite, wps, cell_size, self._max_cycles(goal))
        self.waypoints, self.satellite, self.cell_size = wps, satellite, cell_size
        top, resumed = self._goal_token(goal, wps)
        self._runs += 1
        status, message = self._drive(top, goal)
        self.db.sync_now()
        return ExecutiveResult(
            status=status,
            commands=list(ctx.executed),
            replans=list(ctx.replans),
            log_path=self.log_path,
            planning_time=dict(ctx.planning_time),
            simulated_time=ctx.now() - ctx.t0,
            min_margin=ctx.min_margin(),
            max_torque_ratio=ctx.max_torque_ratio,
            message=message,
            db=self.db,
            results=list(ctx.results),
            resumed=resumed,
            dry_runs=dict(ctx.dry_runs) if self.settings.dry_run else {},
            budget=ctx.budget(),
        )

    def _max_cycles(self, goal: np.ndarray) -> int:
        if self.settings.max_cycles is not None:
            return self.settings.max_cycles
        here = np.asarray(self.context.state().q[:2], dtype=float)
        legs = math.ceil(float(np.linalg.norm(goal - here)) / self.settings.horizon)
        return max(40, 3 * legs)

    def _drive(self, top: Token, goal: np.ndarray) -> tuple[Status, str]:
        """Run the route reactor on the goal token; the run's status and why."""
        try:
            out = route.achieve(self.context, RouteGoal(top.id, goal))
        except Tipped as exc:
            status, message = Status.TIPPED, str(exc)
        except OutOfBudget as exc:
            status, message = Status.TIMEOUT, str(exc)
        except Stuck as exc:
            status, message = Status.FAILED, str(exc)
        except AthleteOptError as exc:  # e.g. the robot left the map: stop, say why
            status, message = Status.FAILED, f"{type(exc).__name__}: {exc}"
        else:
            if out.achieved:
                self.db.set_status(top.id, TokenStatus.ACHIEVED, "robot at the goal")
                return Status.OK, f"goal reached: {out.reason}" if out.reason else "goal reached"
            # the chassis there, the stance not settled or supported: part of the goal
            unsettled = out.cause is Cause.UNSETTLED
            status = Status.PARTIAL if unsettled else Status.NO_PATH
            message = out.reason
        self.db.set_status(top.id, TokenStatus.FAILED, message)
        return status, message

    # ------------------------------------------------------------------ resume
    def _goal_token(self, goal: np.ndarray, waypoints: list) -> tuple[Token, bool]:
        """The route goal token of this run: the open one of a resumed log, or a new one."""
        params = {"goal": goal.tolist(), "waypoints": [list(w) for w in waypoints]}
        open_goals = [
            t
            for t in self.db.tokens(timeline="route", predicate="goto")
            if not t.final and self.resume and self._runs == 0
        ]
        if not open_goals:
            return self.db.post("route", "goto", params, owner="operator"), False
        top = open_goals[-1]
        self._close_interrupted(top)
        if top.params.get("goal") != params["goal"]:
            self.db.update_params(top.id, params, "resumed with a new goal")
        return top, True

    def _close_interrupted(self, top: Token) -> None:
        """Close the tokens a crash left open, record the resume and the robot's state."""
        ctx = self.context
        ctx.forget_state()
        open_tokens = [t for t in self.db.tokens() if not t.final and t.id != top.id]
        for t in open_tokens:
            why = (
                "interrupted while dispatched: its outcome is read from the robot's state"
                if t.status is TokenStatus.DISPATCHED
                else "interrupted: the executive stopped before this finished"
            )
            self.db.set_status(t.id, TokenStatus.FAILED, why)
        st = ctx.state()
        base = np.asarray(st.q[:3], dtype=float)
        self.db.post(
            "telemetry",
            "resume",
            {
                "goal_token": top.id,
                "interrupted": [t.id for t in open_tokens],
                "base": np.round(base, 4).tolist(),
                "contacts": [bool(b) for b in st.contacts],
            },
            owner="cspace",
            parent=top.id,
            status=TokenStatus.ACHIEVED,
        )
        ctx.replan(
            "route",
            "resumed",
            f"resumed goal token {top.id}: {len(open_tokens)} interrupted tokens closed; the "
            f"robot is at ({base[0]:.2f}, {base[1]:.2f}) m; the route is planned again from here",
        )
