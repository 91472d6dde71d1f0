"""MovePlanner: the rolls, steps, chassis shifts and rotations that follow a chassis plan.

After the ATHLETE planning paper's move planner: a depth-first chronological backtracking search
(:mod:`~athlete_opt.moves.search`) whose branches at every node come from Algorithm 1
(SELECT-GOOD-MOVES, :mod:`~athlete_opt.moves.generate`): the roll, if the maximum rollable
distance along the chassis plan (:mod:`~athlete_opt.moves.roll`) is positive, has the highest
priority; then steps (``p`` foothold candidates per leg, from the foothold QP) and chassis
shifts (from the chassis-shift QP), ordered by the progress they make.

Progress is measured along the chassis plan with ``s`` [m] (:class:`~athlete_opt.moves.path.
ChassisPath`). World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from athlete_opt.commands import Command
from athlete_opt.errors import InvalidInput, OffMap
from athlete_opt.geometry import Pose2, wrap_angle
from athlete_opt.moves.feasibility import Feasibility, margin_of
from athlete_opt.moves.generate import Move, MoveGenerator, end_lag
from athlete_opt.moves.ground import GroundModel
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.plan import MovePlan, RollOutcome
from athlete_opt.moves.roll import RollModel
from athlete_opt.moves.search import Node, depth_first, settled
from athlete_opt.moves.settings import MoveBudget, MoveSettings
from athlete_opt.moves.shift_path import SHIFT_JOINT_MARGIN
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = ["MovePlanner"]


class MovePlanner:
    """Plans rolls, steps, shifts and rotations along a chassis plan (Algorithm 1 + DFS).

    Args:
        robot: the robot model.
        terrain: the local terrain (the cameras' view).
        margin: required support margin [m] of every stance in the plan (CoM to the support
            polygon's boundary), also while a leg is lifted.
        p: foothold (and shift) candidates per leg (Algorithm 1's ``p``).
        branch: how many of the prioritized step/shift moves a node may try (the paper keeps
            "only a small subset of the 7p prioritized moves").
        mu: friction coefficient (> 0) for the torque/force checks.
        ds: roll increment [m] along the chassis plan.
        max_step: highest rise or drop [m] a rolling wheel can pass (default 0.4 x wheel
            radius).
        max_slope: steepest terrain [rad] a wheel rolls on or a foot stands on.
        lift_clearance: clearance [m] of a lifted wheel above the terrain it passes over.
        max_lifted: most legs lifted at once during a roll (1-3).
        belly_clearance: clearance [m] kept between the chassis and the terrain under it; the
            roll raises the chassis (active compliance) when the ground rises under it.
        max_torque_ratio: largest joint torque utilisation (|tau| / limit, at the best force
            distribution) a planned stance may need. Below 1 on purpose: the real robot's
            legs share the load as their servos and compliance settle, not optimally (the
            simulator shows ~1.4x the optimum with a leg lifted).
        lookahead: how far [m] a foot that does not block the roll may step ahead of its place
            in the nominal hexagon (along the chassis plan, at most to its end) and still
            count it as progress.
        max_shift: largest chassis shift [m] one ShiftChassis may make (a large shift puts a
            folded leg under the CoM, which then carries most of the load).
        step_pull: weight [1/m] of the foothold QP's pull towards where a step aims: the
            foot's hexagon place ``lookahead + 1 / step_pull`` further along the plan (at most
            its end). The QP pulls to ``aim - direction / step_pull``, so an unconstrained
            step lands on the aim and a constrained one as near it as reach, support and
            acceptable terrain allow; a strong pull keeps the stance near the hexagon, which
            keeps the legs that must be lifted later liftable.
        solver: QP backend name (a ``qpsolvers`` backend) for the force and foothold QPs.
        shift_joint_margin: margin [rad] a chassis shift keeps each planted hip yaw from its
            limits at the end of its path (:func:`~athlete_opt.moves.shift_path.check_shift_path`;
            a robot executing open loop drifts 1-2 cm per command, which took a shift planned
            0.02 rad inside a limit past it). A search that finds no plan keeping it is run once
            more with the limits only (0) on what is left of its budget, and that plan's
            ``message`` says so: in a closed loop
            the executive replans from the measured stance, where the margin is a preference.

    Raises:
        InvalidInput: a robot or terrain of the wrong type, a number not finite or out of
            range, a count not a positive integer.
        UnknownName: ``solver`` is not an installed backend (the message lists them).
    """

    def __init__(
        self,
        robot: AthleteModel,
        terrain: Terrain,
        margin: float = 0.1,
        p: int = 3,
        branch: int = 6,
        mu: float = 0.5,
        ds: float = 0.05,
        max_step: float | None = None,
        max_slope: float = math.radians(25.0),
        lift_clearance: float = 0.15,
        max_lifted: int = 2,
        belly_clearance: float = 0.15,
        max_torque_ratio: float = 0.7,
        lookahead: float = 0.5,
        max_shift: float = 1.0,
        step_pull: float = 2.0,
        solver: str = "proxqp",
        shift_joint_margin: float = SHIFT_JOINT_MARGIN,
    ) -> None:
        if not isinstance(robot, AthleteModel):
            raise InvalidInput(f"robot must be an AthleteModel, got {type(robot).__name__}")
        if not isinstance(terrain, Terrain):
            raise InvalidInput(f"terrain must be a Terrain, got {type(terrain).__name__}")
        if max_step is None:
            max_step = 0.4 * float(robot.leg.wheel_radius)
        elif isinstance(max_step, (int, float)) and not isinstance(max_step, bool):
            if not max_step > 0:  # nan and <= 0 refused (0 is the settings' "default" mark)
                raise InvalidInput(f"max_step must be a finite number > 0 [m], got {max_step}")
        self.settings = MoveSettings(
            margin=margin, p=p, branch=branch, mu=mu, ds=ds, max_step=max_step,
            max_slope=max_slope, lift_clearance=lift_clearance, max_lifted=max_lifted,
            belly_clearance=belly_clearance, max_torque_ratio=max_torque_ratio,
            lookahead=lookahead, max_shift=max_shift, step_pull=step_pull, solver=solver,
            shift_joint_margin=shift_joint_margin,
        )  # fmt: skip
        self.robot = robot
        self.terrain = terrain
        cfg = self.settings
        self.r_wheel = float(robot.leg.wheel_radius)
        self.feasibility = Feasibility(robot, terrain, cfg)
        self.ground = GroundModel(robot, terrain, cfg.max_step, cfg.max_slope, cfg.belly_clearance)
        self.roll_model = RollModel(robot, terrain, cfg, self.feasibility, self.ground)
        self.generator = MoveGenerator(robot, cfg, self.feasibility, self.roll_model)

    def __getattr__(self, name: str) -> Any:
        """The settings read as attributes (``planner.margin``, ``planner.mu``, ...)."""
        settings = self.__dict__.get("settings")
        if settings is not None and name in MoveSettings.__dataclass_fields__:
            return getattr(settings, name)
        raise AttributeError(f"{type(self).__name__!r} has no attribute {name!r}")

    # ------------------------------------------------------------------ parts, for notebooks
    def is_stable(self, stance: Stance) -> bool:
        """Support margin >= ``margin`` and torque utilisation <= ``max_torque_ratio``."""
        return self.feasibility.is_stable(stance)

    def max_roll(self, stance: Stance, path: ChassisPath, s0: float, s_stop: float) -> RollOutcome:
        """The maximum roll from ``stance`` at progress ``s0`` towards ``s_stop`` (no search)."""
        return self.roll_model.max_roll(stance, path, s0, s_stop)

    def select_good_moves(
        self,
        stance: Stance,
        path: ChassisPath,
        s: float | None = None,
        budget: MoveBudget | None = None,
    ) -> list[Move]:
        """Algorithm 1 at ``stance``: its moves, most favoured first (for inspection)."""
        s0 = path.project(stance.pose2) if s is None else float(s)
        return list(self.generator.select_good_moves(stance, s0, path, budget or MoveBudget()))

    def settled(self, stance: Stance, path: ChassisPath, tolerance: float | None) -> bool:
        """All feet down, none more than ``tolerance`` [m] behind its place at the path's end.

        "Behind" is along the final direction of travel, from the foot's place in the nominal
        hexagon of the last chassis pose (a foot may end ahead of it or beside it: its place
        may be on a rock).
        """
        return settled(self.robot, stance, path, tolerance)

    # ------------------------------------------------------------------ search
    def _evaluation_counts(self) -> dict[str, int]:
        """QPs and checks solved so far: the planner's own and its recentring moves' wider ones."""
        out = dict(self.feasibility.counts)
        for k, v in self.generator.recentring.counts.items():
            out[k] = out.get(k, 0) + v
        return out

    def plan(
        self,
        stance: Stance,
        chassis_plan: Any,
        max_moves: int = 10,
        timeout: float | None = None,
        max_nodes: int = 100,
        goal_tolerance: float = 0.05,
        backtrack: bool = True,
        exclude: Sequence[Command] = (),
        settle_tolerance: float | None = 0.6,
    ) -> MovePlan:
        """Plan moves from ``stance`` to the end of ``chassis_plan``.

        The budget counts (moves, expansions): the same input gives the same plan on any
        machine under any load. ``timeout`` adds a wall-clock limit only when given.

        Args:
            stance: the current stance (must be statically stable).
            chassis_plan: a successful :class:`~athlete_opt.chassis.ChassisPlan` (its
                ``poses``) or a sequence of :class:`Pose2` (one pose: go there from the
                stance's pose).
            max_moves: search depth (moves; a roll across several plan segments is one move).
            timeout: optional wall-time limit [s] (None: no clock, the default).
            max_nodes: expansion budget.
            goal_tolerance: progress [m] short of the end that counts as reached.
            backtrack: False gives the pure greedy planner (always the first move of
                Algorithm 1, never an alternative) for comparison.
            exclude: commands not to propose again (a step of the same leg within 0.15 m of
                the same target, a shift within 0.05 m, a roll within 0.1 m): what failed in
                execution or what the operator rejected.
            settle_tolerance: the plan ends only when every foot is in contact and none is
                more than this distance [m] behind its place in the nominal hexagon of the
                last chassis pose (along the direction of travel): no leg is left stretched
                behind, e.g. below a ledge the others have climbed (None: any six-foot stance
                at the end counts).

        Returns:
            A :class:`MovePlan`; when the end is not reached, the deepest-progress plan found
            with status ``PARTIAL`` (or ``NO_PATH`` / ``NODE_LIMIT`` / ``TIMEOUT`` if nothing
            moved) and ``failed_goal``.

        Raises:
            InvalidInput: a bad argument (the message names it), a chassis plan that failed
                (its status is not OK) or is empty, or a start stance that is not stable.
            UnknownName: never here (the solver is checked by the constructor).
        """
        t0 = time.perf_counter()
        budget = MoveBudget(
            max_moves=max_moves, max_nodes=max_nodes, timeout=timeout,
            goal_tolerance=goal_tolerance, backtrack=backtrack,
            exclude=tuple(exclude) if isinstance(exclude, (list, tuple)) else exclude,
            settle_tolerance=settle_tolerance,
        )  # fmt: skip
        if not isinstance(stance, Stance):
            raise InvalidInput(f"stance must be a Stance, got {type(stance).__name__}")
        if stance.q.shape != (self.robot.model.nq,):
            raise InvalidInput("the stance belongs to a robot with a different model")
        path = self._path(stance, chassis_plan)
        m0 = margin_of(stance)
        if m0 < 0:
            raise InvalidInput(
                f"the start stance is not statically stable (margin {m0:.3f} m); shift the "
                "chassis or put the lifted feet down first"
            )
        evals0 = self._evaluation_counts()
        root = Node(stance, path.project(stance.pose2), 0)
        out = depth_first(self.robot, self.generator, root, path, budget)
        note = ""
        left = budget.max_nodes - out.nodes
        if budget.timeout is not None:
            left = left if time.perf_counter() - t0 < budget.timeout else 0
        if not out.found and left > 0 and self.settings.shift_joint_margin > 0:
            # no plan whose shifts keep the margin: the limits only, with what is left of the
            # budget (the two searches together spend at most ``max_nodes``)
            rest = dataclasses.replace(
                budget,
                max_nodes=left,
                timeout=None
                if budget.timeout is None
                else budget.timeout - (time.perf_counter() - t0),
            )
            self.generator.joint_margin = 0.0
            try:
                second = depth_first(self.robot, self.generator, root, path, rest)
            finally:
                self.generator.joint_margin = self.settings.shift_joint_margin
            spent = out.nodes + second.nodes
            if second.found or second.node.s > out.node.s:
                out = second
                note = (
                    f"no plan keeps the shifts' {self.settings.shift_joint_margin:.3f} rad "
                    "hip-yaw margin; planned with the joint limits only"
                )
            out.nodes = spent
        result = out.node
        status = out.status
        failed = None
        if not out.found:
            if result is not root:
                status = Status.PARTIAL
            why = out.blocked
            if not why:
                probe = self.max_roll(result.stance, path, result.s, path.length)
                why = probe.blocked or "no move makes progress"
            pose = path.pose_at(result.s)
            failed = (
                f"reach the end of the chassis plan (progress {path.length:.2f} m, pose "
                f"({path.poses[-1].x:.2f}, {path.poses[-1].y:.2f}, {path.poses[-1].yaw:.2f})): "
                f"stuck at progress {result.s:.2f} m near ({pose.x:.2f}, {pose.y:.2f}) after "
                f"{len(result.commands)} commands ({out.status.value}): {why}"
            )
        evals = {k: v - evals0.get(k, 0) for k, v in self._evaluation_counts().items()}
        return MovePlan(
            status=status,
            commands=result.commands,
            stances=result.stances,
            rationale=result.rationale,
            progress=result.progress,
            margins=result.margins,
            goal_progress=path.length,
            failed_goal=failed,
            nodes_expanded=out.nodes,
            solve_time=time.perf_counter() - t0,
            start=stance,
            message="; ".join(x for x in (note, failed or "") if x),
            evaluations=evals,
        )

    def _path(self, stance: Stance, chassis_plan: Any) -> ChassisPath:
        """The chassis plan as a path; a failed ChassisPlan is refused."""
        status = getattr(chassis_plan, "status", None)
        if status is not None:
            if status is not Status.OK:
                msg = getattr(chassis_plan, "message", "")
                raise InvalidInput(
                    f"the chassis plan failed (status {getattr(status, 'value', status)}"
                    + (f": {msg}" if msg else "")
                    + "); replan the chassis, or pass its poses explicitly to follow a partial "
                    "chassis plan"
                )
            poses = chassis_plan.poses
        else:
            poses = chassis_plan
        if isinstance(poses, Pose2):
            poses = [poses]
        with np.errstate(over="ignore", invalid="ignore"):  # absurd poses are refused below
            path = ChassisPath(poses)
        xy = np.array([p.xy for p in path.poses])
        off = np.flatnonzero(~np.atleast_1d(self.terrain.contains(xy)))
        if off.size:
            x0, x1, y0, y1 = self.terrain.bounds
            raise OffMap(
                f"chassis plan pose {int(off[0])} {path.poses[int(off[0])]} is off the terrain "
                f"map (x in [{x0:g}, {x1:g}] m, y in [{y0:g}, {y1:g}] m); plan the chassis on "
                "this terrain, or pass poses on it"
            )
        if len(path.poses) == 1:
            only, here = path.poses[0], stance.pose2
            if only.distance(here) > 1e-9 or abs(wrap_angle(only.yaw - here.yaw)) > 1e-9:
                path = ChassisPath([here, only])
        return path

    def end_lag(self, stance: Stance, path: ChassisPath) -> Any:
        """``(6,)`` how far [m] each foot is behind its hexagon place at the path's end."""
        return end_lag(self.robot, stance, path)
