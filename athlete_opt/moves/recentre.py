"""Un-sticking moves: what Algorithm 1 does for a leg whose joints stop every roll.

A stance measured on rough ground can stand with its chassis tilted and a leg at (or just
inside) a joint limit. A roll levels the chassis and carries the feet with it, so such a leg can
stop every roll from the first increment on (:func:`roll_stuck_legs`); and lifting the leg a
roll must lift re-seats the chassis height on the other feet, which can push one of *them*
past a limit (:func:`lift_stuck_legs`). No roll and no progress-ranked step frees such a leg;
the paper's answer is to recentre it: step it back towards its place in the nominal hexagon,
after the chassis shift that lets it be lifted if it cannot be lifted as it stands.

A leg can also be stuck by the executive's memory: a step that failed in execution (refused,
aborted, failed in the dry run) is not proposed again, nor any step of that leg within 0.15 m
of it, and the foothold QP's ``p`` candidates often lie within a few centimetres of each other.
A foot a roll lifted over rough ground then has no way down, and every roll waits for it.
:meth:`Recentring.foothold` asks the same foothold QP for ``WIDER_CANDIDATES`` times as many
candidates (the same constraints: reach, support margin, torque, acceptable terrain) so that
the ones away from the failed targets are found.

That shift is the chassis-shift QP's (:func:`athlete_opt.footholds.solve_shift`), which keeps
the chassis clear of the highest terrain within the shift bound of its footprint (wherever a
shift that large could take it). On rough ground a rock a metre away makes the full-size
shift infeasible although a few centimetres would free the leg; :class:`Recentring` then asks
for the same shift within smaller bounds (:data:`FREEING_SHIFT_BOUNDS`): the same QP, the same
exact checks (reach, clearance of the terrain within the smaller bound, support margin, joint
torques), over a smaller region. The QP's reach polygons are a conservative (linearized,
margined) model of the legs' workspace, and a foot at its hip yaw limit sits on their edge:
for such a leg the QP can find no shift at any bound although a few centimetres would free
it. :meth:`Recentring.sampled_shift` then tries horizontal shifts of a few lengths in eight
directions with the exact checks (every planted foot's IK within the URDF limits all along the
shift, its wheel kept as it stands, as the robot flies it; the freed leg liftable straight
up, the chassis clear of the terrain it can sweep, the support margin and joint torques with
that leg lifted). World frame: x forward, y left, z up [m].
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pinocchio as pin

from athlete_opt.geometry import Pose2, se3_from_pose2, wrap_angle
from athlete_opt.moves.feasibility import Feasibility, margin_of, stance_key
from athlete_opt.moves.path import ChassisPath
from athlete_opt.moves.settings import MoveSettings
from athlete_opt.moves.shift_path import check_shift_path, planted_shift
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = [
    "FREEING_SHIFT_BOUNDS",
    "FreeingShift",
    "MIN_RECENTRE_GAIN",
    "RECENTRE_BONUS",
    "Recentring",
    "SAMPLED_SHIFTS",
    "WIDER_CANDIDATES",
    "roll_stuck_legs",
]

#: Rank bonus [m] of a recentring step of a leg whose joints stop the roll (a joint past its
#: URDF limit, or the foot out of reach, from the chassis one roll increment on), and of the
#: shift that lets it be lifted: no other move lets the robot roll on until that leg has moved.
RECENTRE_BONUS = 5.0
#: Least distance [m] a recentring step must bring a foot nearer its hexagon place.
MIN_RECENTRE_GAIN = 0.05
#: Shift bounds [m] (on ``|dx|``, ``|dy|``) tried, largest first, for a leg that stops the
#: roll when the planner's ``max_shift`` finds no shift that lets it be lifted.
FREEING_SHIFT_BOUNDS = (0.5, 0.25)
#: Foothold candidates per leg asked of the foothold QP, as a multiple of the planner's ``p``,
#: for a leg whose every candidate repeats a command that failed in execution.
WIDER_CANDIDATES = 3
#: Shift lengths [m] sampled (in 8 directions) when no shift QP finds a shift for a stuck leg.
SAMPLED_SHIFTS = (0.05, 0.1, 0.15, 0.2, 0.3)
#: Height [m] a freed leg must be liftable to, straight up (the foothold QP's lift test).
LIFT_HEIGHT = 0.3
#: Shifts shorter than this [m] are no move.
_MIN_SHIFT = 0.01


def roll_stuck_legs(
    robot: AthleteModel, stance: Stance, s: float, path: ChassisPath, ds: float
) -> frozenset[int]:
    """Legs in contact whose joints stop a roll from ``stance`` (at progress ``s``).

    A roll carries the feet with the chassis and levels it (no roll, no pitch, at the
    stance's height): a leg whose foot the levelled chassis cannot reach there or one
    increment ``ds`` [m] on, or reaches only with a joint past its URDF limit, blocks every
    roll until it is stepped nearer its place (a stance measured on rough ground can stand
    with its chassis tilted and a hip yaw just inside its limit that the level chassis
    would push past it).
    """
    here, p0, p1 = stance.pose2, path.pose_at(s), path.pose_at(min(s + ds, path.length))
    d = p1.xy - p0.xy
    yaw = float(wrap_angle(here.yaw + p1.yaw - p0.yaw))
    ahead = Pose2(here.x + float(d[0]), here.y + float(d[1]), yaw)
    rel = here.inverse_transform(stance.feet[:, :2])
    out = set()
    for pose in (here, ahead):
        chassis = se3_from_pose2(pose, stance.height)
        xy = pose.transform(rel)
        for leg in np.flatnonzero(stance.contacts):
            target = np.array([[xy[leg, 0], xy[leg, 1], stance.feet[leg, 2]]])
            _, _, ok = robot.leg_ik_batch(int(leg), chassis, target)
            if not ok[0]:
                out.add(int(leg))
    return frozenset(out)


@dataclass(frozen=True)
class FreeingShift:
    """A sampled chassis shift that lets a leg be lifted (the fields a shift move reads).

    Attributes:
        status: ``OK``.
        shift: ``(3,)`` chassis translation [m], world frame (``dz`` = 0).
        stance: the stance after the shift (feet fixed).
        margin: support margin [m] with the freed leg lifted.
    """

    status: Status
    shift: np.ndarray
    stance: Stance
    margin: float


class Recentring:
    """The wider checks that free a leg stuck as the module docstring says, memoised.

    Each is the planner's own memoised check (:class:`~athlete_opt.moves.feasibility.
    Feasibility`) under settings that differ in one bound only: ``WIDER_CANDIDATES`` x ``p``
    foothold candidates, or a ``max_shift`` of :data:`FREEING_SHIFT_BOUNDS`.

    Args:
        robot: the robot model.
        terrain: the terrain the feet stand on.
        settings: the planner's validated settings.
    """

    def __init__(self, robot: AthleteModel, terrain: Terrain, settings: MoveSettings) -> None:
        self.robot = robot
        self.terrain = terrain
        self.settings = settings
        self._wide = Feasibility(robot, terrain, replace(settings, p=WIDER_CANDIDATES * settings.p))
        self._sampled: dict[tuple[Any, ...], FreeingShift | None] = {}
        self._bounded = [
            Feasibility(robot, terrain, replace(settings, max_shift=b)) for b in self.bounds()
        ]

    @property
    def counts(self) -> dict[str, int]:
        """QPs solved by these checks (foothold, shift), as :attr:`Feasibility.counts`."""
        out = dict(self._wide.counts)
        for f in self._bounded:
            for k, v in f.counts.items():
                out[k] += v
        return out

    def bounds(self) -> tuple[float, ...]:
        """The shift bounds [m] tried after the planner's ``max_shift``, largest first."""
        top = self.settings.max_shift
        return tuple(b for b in FREEING_SHIFT_BOUNDS if b < top - 1e-9)

    def shift(
        self,
        stance: Stance,
        leg: int,
        direction: tuple[float, ...] | None = None,
        max_torque: float | None = None,
    ) -> Any:
        """The shift that lets ``leg`` be lifted, within the largest bound that has one.

        The chassis-shift QP (:func:`athlete_opt.footholds.solve_shift`) with ``|dx|, |dy|``
        bounded by each of :meth:`bounds` in turn; the first OK answer longer than 1 cm.

        Args:
            stance: the stance before the shift.
            leg: the leg to lift afterwards.
            direction: ``(2,)`` direction of progress, or None for the smallest shift.
            max_torque: largest torque utilisation of the swing stance (default: the
                planner's ``max_torque_ratio``).

        Returns:
            A :class:`~athlete_opt.footholds.shift.ShiftResult` with status OK, or None if
            no bound has one.
        """
        ratio = self.settings.max_torque_ratio if max_torque is None else float(max_torque)
        for feas in self._bounded:
            sh = feas.shift(stance, int(leg), direction=direction, max_torque=ratio)
            if sh is not None and sh.status is Status.OK:
                if float(np.linalg.norm(sh.shift)) >= _MIN_SHIFT:
                    return sh
        return self.sampled_shift(stance, int(leg), direction, ratio)

    def sampled_shift(
        self,
        stance: Stance,
        leg: int,
        direction: tuple[float, ...] | None = None,
        max_torque: float | None = None,
    ) -> FreeingShift | None:
        """The shortest sampled horizontal shift after which ``leg`` can be lifted.

        Lengths :data:`SAMPLED_SHIFTS` in eight directions, shortest first (ties: the most
        along ``direction``; None: the first direction). A shift counts when, with the feet
        and their wheels fixed, every planted leg's IK stays within the URDF limits along the
        whole path (:func:`~athlete_opt.moves.shift_path.check_shift_path`), ``leg``'s foot can
        be raised ``LIFT_HEIGHT`` straight up in reach, the chassis bottom stays
        ``belly_clearance`` above the highest terrain within its radius plus the shift, and
        the stance with ``leg`` lifted keeps the support margin and the joint torques
        (``max_torque``, default ``max_torque_ratio``).
        """
        cfg = self.settings
        ratio = cfg.max_torque_ratio if max_torque is None else float(max_torque)
        key = (stance_key(stance), int(leg), direction, ratio)
        if key in self._sampled:
            return self._sampled[key]
        u = np.zeros(2) if direction is None else np.asarray(direction, dtype=float)[:2]
        ang = np.arange(8) * (np.pi / 4.0)
        dirs = np.column_stack([np.cos(ang), np.sin(ang)])
        order = np.argsort(-(dirs @ u), kind="stable")
        found = None
        for length in SAMPLED_SHIFTS:
            for k in order:
                d = np.array([*(length * dirs[k]), 0.0])
                found = self._freeing(stance, int(leg), d, ratio)
                if found is not None:
                    break
            if found is not None:
                break
        self._sampled[key] = found
        return found

    def _freeing(self, stance: Stance, leg: int, d: np.ndarray, ratio: float) -> Any:
        """The exact checks of the shift ``d`` for lifting ``leg``; the shift or None.

        The planted legs along the path with the IK the robot's shift controller flies
        (:func:`~athlete_opt.moves.shift_path.check_shift_path`: feet and wheels kept as they
        stand), the end stance being the one the robot then stands in
        (:func:`~athlete_opt.moves.shift_path.planted_shift`).
        """
        # the cheap checks first: the lift from the shifted chassis, the belly clearance
        chassis = pin.SE3(stance.chassis.rotation, stance.chassis.translation + d)
        pts = stance.feet[leg] + np.outer(np.linspace(0.0, LIFT_HEIGHT, 7), [0.0, 0.0, 1.0])
        _, _, ok = self.robot.leg_ik_batch(leg, chassis, pts)
        if not np.all(ok):
            return None
        radius, half = _chassis_shape(self.robot)
        ground = _highest(
            self.terrain, stance.chassis.translation[:2], radius + float(np.linalg.norm(d))
        )
        if float(chassis.translation[2]) - half < ground + self.settings.belly_clearance:
            return None
        path = check_shift_path(self.robot, stance, d)
        if not path.ok:
            return None
        new = planted_shift(self.robot, stance, path)
        swing = new.with_contacts([bool(c) and i != leg for i, c in enumerate(new.contacts)])
        m = margin_of(swing)
        if m < self.settings.margin - 1e-9 or not self._wide.torque_ok(swing, ratio):
            return None
        return FreeingShift(Status.OK, d, new, m)

    def foothold(self, stance: Stance, leg: int, **kw: Any) -> Any:
        """The foothold QP with ``WIDER_CANDIDATES`` x ``p`` candidates.

        Args:
            stance: the stance before the step.
            leg: the leg to step.
            **kw: :func:`athlete_opt.footholds.solve_foothold`'s other arguments (direction,
                nominal, pull, ...).

        Returns:
            The :class:`~athlete_opt.footholds.foothold.FootholdResult`, or None if the QP
            raised :class:`~athlete_opt.errors.SolveError`.
        """
        return self._wide.foothold(stance, int(leg), **kw)


def _chassis_shape(robot: AthleteModel) -> tuple[float, float]:
    """Radius and belly depth below the chassis origin [m] (:meth:`AthleteModel.chassis_shape`)."""
    shape = robot.chassis_shape()
    return shape.radius, shape.depth


def _highest(terrain: Terrain, xy: np.ndarray, radius: float) -> float:
    """Highest known terrain [m] within ``radius`` of ``xy`` (-inf if none is known)."""
    sub = terrain.crop(xy, radius)
    gx, gy = np.meshgrid(sub.x, sub.y)
    z = np.where(np.hypot(gx - xy[0], gy - xy[1]) <= radius, sub.elevation, np.nan)
    return float(np.nanmax(z)) if np.isfinite(z).any() else -np.inf
