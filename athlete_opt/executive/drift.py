r"""Force-sensor drift seen from the joint torques: which legs to recalibrate before they refuse.

Each foot's force sensor drifts with use, and the motors refuse every command once one has
drifted too far (:class:`athlete_opt.sim.faults.Faults`: the robot's own check). The refusal
comes wherever the robot happens to stand, perhaps on four feet with a neighbour's knee at its
limit, where the leg cannot be lifted to re-zero its sensor (base camp seed 4 at x = 61 m).
The executive can see the drift coming: in a static stance the servos' measured torques hold
the foot force, ``tau = g(q) - J_i(q)^T f_i`` on the joints of leg ``i``, so

.. math:: \hat f_i = \arg\min_f |J_{i,\text{big}}^T f - (g - \tau)_{i,\text{big}}|^2

over the big joints (hip yaw, hip pitch, knee pitch: the wrist torques also depend on where the
rim touches) estimates the force the sensor should read, and ``sensed - n . f_hat`` is the
sensor's drift. Recalibrating a drifted leg while the stance can spare it
(:func:`athlete_opt.executive.reactors.cspace.maintain`) keeps the refusal from coming at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput, SolveError
from athlete_opt.robot import AthleteModel
from athlete_opt.stability.forces import ForceResult
from athlete_opt.stability.support import support_margin
from athlete_opt.stance import Stance
from athlete_opt.status import Status
from athlete_opt.terrain import Terrain

__all__ = [
    "BIG_JOINTS",
    "RECALIBRATION_LIFT",
    "UNLOAD_DIRECTIONS",
    "UNLOAD_HEIGHTS",
    "UNLOAD_LENGTHS",
    "UNLOAD_MAX_SHIFT",
    "UNLOAD_REFINE",
    "UNLOAD_UTILIZATION",
    "UnloadingShift",
    "estimated_drift",
    "foot_forces_from_torques",
    "lifted_forces",
    "lifted_utilization",
    "unloading_shift",
]

BIG_JOINTS = 3
"""Joints from the hip that carry the foot force in the estimate (hip yaw, hip pitch, knee)."""


def foot_forces_from_torques(robot: AthleteModel, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Foot forces ``(6, 3)`` [N] (ground on foot, world frame) that the joint torques hold.

    Static equilibrium of each leg: ``tau_j = g_j(q) - (J_i^T f_i)_j`` on the
    :data:`BIG_JOINTS` joints of leg ``i`` (foot Jacobian :meth:`AthleteModel.foot_jacobian`,
    translational, world-aligned), solved for ``f_i`` in the least-squares sense. A leg in the
    air gives about zero; during fast motion the estimate includes the inertial torques.

    Args:
        robot: the robot model.
        q: configuration ``(nq,)``.
        tau: joint torques ``(nv,)`` [N m] (the servos' measured torques; base rows ignored).
    """
    q = np.asarray(q, dtype=float)
    tau = np.asarray(tau, dtype=float)
    residual = robot.gravity(q) - tau
    out = np.zeros((6, 3))
    for leg in range(6):
        jac = robot.foot_jacobian(q, leg)
        cols = robot.v_indices(leg)[:BIG_JOINTS]
        out[leg] = np.linalg.lstsq(jac[:, cols].T, residual[cols], rcond=None)[0]
    return out


def estimated_drift(
    robot: AthleteModel, q: np.ndarray, tau: np.ndarray, sensed: np.ndarray
) -> np.ndarray:
    """Force-sensor drift ``(6,)`` [N] per leg: ``sensed`` minus the torques' vertical force.

    Args:
        robot: the robot model.
        q: configuration ``(nq,)``.
        tau: joint torques ``(nv,)`` [N m].
        sensed: force-sensor readings ``(6,)`` [N] (normal force plus drift).
    """
    f = foot_forces_from_torques(robot, q, tau)
    return np.asarray(sensed, dtype=float) - f[:, 2]


UNLOAD_UTILIZATION = 0.8
"""Torque utilisation [-] the unloading shift aims the lift at (the best force distribution of
the shifted stance with the due leg lifted): below the executive's ``SPARE_UTILIZATION``
(0.85), which the measured stance must still pass after the shift, as the onboard weight
distribution is not the best one."""

UNLOAD_LENGTHS = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
"""Horizontal shift lengths [m] sampled (in :data:`UNLOAD_DIRECTIONS` directions), shortest
first."""

UNLOAD_HEIGHTS = (0.0, 0.05, 0.1, -0.05)
"""Chassis height changes [m] sampled with each horizontal shift (a lower chassis bends the
knees more, a higher one less: which one unloads a joint depends on the stance)."""

UNLOAD_DIRECTIONS = 8
"""Horizontal directions sampled, evenly spaced (the first away from the due foot)."""

UNLOAD_REFINE = 48
"""Shifts [-] the compass search from the best sample may check (a counted budget)."""

UNLOAD_MAX_SHIFT = (0.5, 0.2)
"""Bounds [m] of the refined shift: horizontal length, ``|dz|``."""

RECALIBRATION_LIFT = 0.1
"""Height [m] the robot lifts a foot to re-zero its sensor (``Recalibrate``)."""


@dataclass(frozen=True)
class UnloadingShift:
    """A chassis shift after which a leg can be lifted within a torque utilisation.

    Attributes:
        status: ``OK`` (``shift`` found); ``TORQUE_LIMIT`` (no candidate within the limit);
            ``UNREACHABLE`` (no candidate the planted legs can follow).
        leg: the leg to lift after the shift.
        shift: ``(3,)`` chassis translation [m], world frame (zeros if none).
        stance: the stance after the shift as the robot flies it (planted wheels kept:
            :func:`athlete_opt.moves.shift_path.planted_shift`), None if none.
        utilization: best-distribution torque utilisation [-] with ``leg`` lifted after the
            shift (NaN if none).
        before: the same without a shift [-] (NaN: no distribution in the model).
        source: ``"qp"`` (:func:`athlete_opt.footholds.solve_shift`) or ``"sampled"``.
        candidates: shifts checked (a counted budget: the same stance gives the same answer).
        message: why not (empty when OK).
    """

    status: Status
    leg: int
    shift: np.ndarray
    stance: Stance | None
    utilization: float
    before: float
    source: str = ""
    candidates: int = 0
    message: str = ""

    @property
    def success(self) -> bool:
        """True only when ``status`` is OK."""
        return self.status.success

    def summary(self) -> str:
        """One line (what the plan log says)."""
        if not self.success:
            return (
                f"no chassis shift unloads leg {self.leg} ({self.candidates} checked, "
                f"{self.before:.2f} x an effort limit without one): {self.message}"
            )
        return (
            f"chassis shift by {np.round(self.shift, 3).tolist()} m ({self.source}, "
            f"{self.candidates} checked) lets leg {self.leg} lift at {self.utilization:.2f} x an "
            f"effort limit (at {self.before:.2f} x without it)"
        )


def lifted_forces(
    robot: AthleteModel, stance: Stance, leg: int, q: np.ndarray | None = None
) -> ForceResult | None:
    """The best force distribution of ``stance`` with ``leg`` lifted (None: no verdict).

    :func:`athlete_opt.stability.contact_forces` (min-max over the force distributions, joint
    effort limits, friction) at joint angles ``q`` (None: the stance's own), with ``leg`` out
    of contact. None where the model has no distribution at all (a solve that fails, or a
    status other than OK / TORQUE_LIMIT, or a utilisation that is not finite).
    """
    from athlete_opt.stability import contact_forces

    lifted = stance.with_contacts([bool(c) and i != leg for i, c in enumerate(stance.contacts)])
    try:
        fr = contact_forces(robot, lifted, q=stance.q if q is None else q)
    except (InvalidInput, SolveError):
        return None
    if fr.status not in (Status.OK, Status.TORQUE_LIMIT) or not math.isfinite(
        float(fr.max_utilization)
    ):
        return None
    return fr


def lifted_utilization(robot: AthleteModel, stance: Stance, leg: int) -> float:
    """Best-distribution torque utilisation [-] of ``stance`` with ``leg`` lifted (NaN: none).

    :func:`lifted_forces` at the stance's own joint angles.
    """
    fr = lifted_forces(robot, stance, leg)
    return math.nan if fr is None else float(fr.max_utilization)


def unloading_shift(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    terrain: Terrain,
    limit: float = UNLOAD_UTILIZATION,
    margin: float = 0.1,
    clearance: float = 0.3,
    aim: float | None = None,
) -> UnloadingShift:
    r"""The chassis shift after which ``leg`` can be lifted within ``limit`` of the torques.

    Every foot stays where it stands and the chassis translates by ``d`` (world frame); after
    the shift the stance with ``leg`` lifted must hold with every joint within ``limit`` x its
    effort limit in the best force distribution (:func:`lifted_utilization`) and keep the CoM
    ``margin`` [m] inside the other feet's polygon; the planted legs must follow the whole
    shift with their wheels as they stand, the IK the robot flies it with
    (:func:`athlete_opt.moves.shift_path.check_shift_path`), ``leg`` must reach its foot
    :data:`RECALIBRATION_LIFT` above the ground from the shifted chassis, and the chassis
    bottom stay ``clearance`` [m] above the highest terrain it can sweep.

    First the samples :data:`UNLOAD_LENGTHS` x :data:`UNLOAD_HEIGHTS` x
    :data:`UNLOAD_DIRECTIONS`, shortest first: of the samples of the shortest length that
    reach ``aim`` (default ``limit``), the one with the lowest utilisation (the least
    disturbance of the plan). If none does, a compass search (:data:`UNLOAD_REFINE` shifts,
    within :data:`UNLOAD_MAX_SHIFT`) lowers the utilisation from the best sample: the
    torques of a stretched leg fall steeply along a few directions the samples straddle.
    Last, the chassis-shift QP (:func:`athlete_opt.footholds.solve_shift` with
    ``lift_leg=leg`` and ``max_torque=limit``, its progress direction away from the due
    foot), whose answer must pass the same checks. No clock: the same stance gives the same
    shift.

    Args:
        robot: the robot model.
        stance: the stance now (every foot standing), with its measured joint angles.
        leg: the leg to lift after the shift.
        terrain: the terrain the chassis must clear (the camera map).
        limit: largest torque utilisation [-] of the lift after the shift.
        margin: CoM margin [m] of the lift after the shift.
        clearance: chassis bottom above the terrain [m].
        aim: utilisation [-] a sample must reach to end the sampling (<= ``limit``).

    Returns:
        The :class:`UnloadingShift` (a failure is a status with a message).
    """
    aim = limit if aim is None else min(float(aim), limit)
    before = lifted_utilization(robot, stance, leg)
    others = [j for j in stance.contact_legs if j != leg]
    away = np.mean(stance.feet[others, :2], axis=0) - stance.feet[leg, :2]
    away = away / max(float(np.linalg.norm(away)), 1e-9)
    rejected: dict[str, int] = {}
    evaluate = _Evaluator(robot, stance, leg, terrain, margin, clearance, rejected)

    def result(d: np.ndarray, got: tuple[Stance, float], source: str) -> UnloadingShift:
        return UnloadingShift(Status.OK, leg, d, got[0], got[1], before, source, evaluate.checked)

    ang = math.atan2(away[1], away[0]) + np.arange(UNLOAD_DIRECTIONS) * (
        2.0 * math.pi / UNLOAD_DIRECTIONS
    )
    top: tuple[float, np.ndarray] | None = None  # lowest utilisation of any sample
    for length in UNLOAD_LENGTHS:
        best: tuple[np.ndarray, tuple[Stance, float]] | None = None
        for dz in UNLOAD_HEIGHTS:
            for a in ang:
                d = np.array([length * math.cos(a), length * math.sin(a), dz])
                got = evaluate(d)
                if got is None:
                    continue
                if top is None or got[1] < top[0] - 1e-9:
                    top = (got[1], d)
                if got[1] <= aim and (best is None or got[1] < best[1][1] - 1e-9):
                    best = (d, got)
        if best is not None:
            return result(best[0], best[1], "sampled")
    if top is not None:
        d = _compass(evaluate, top[1], top[0], aim)
        got = evaluate(d)
        if got is not None and got[1] <= limit:
            return result(d, got, "refined")
        rejected[f"refined to {top[0] if got is None else got[1]:.2f} x an effort limit"] = 1
    qp = _shift_qp(robot, stance, leg, terrain, away, margin, limit, clearance, rejected)
    if qp is not None:
        got = evaluate(qp)
        if got is not None and got[1] <= limit:
            return result(qp, got, "qp")
    torque = any("effort limit" in k for k in rejected)
    tally = ", ".join(f"{k}: {v}" for k, v in sorted(rejected.items(), key=lambda kv: -kv[1]))
    return UnloadingShift(
        Status.TORQUE_LIMIT if torque else Status.UNREACHABLE,
        leg,
        np.zeros(3),
        None,
        math.nan,
        before,
        "",
        evaluate.checked,
        f"rejected {tally}",
    )


class _Evaluator:
    """The exact checks of one shift ``d`` for lifting ``leg``: (stance after, utilisation).

    None when the shift is out (the reason counted in ``rejected``): the lift out of reach,
    the chassis too low, a planted leg unable to follow, the CoM margin; the utilisation is
    returned whatever it is (the caller compares it with its limit).
    """

    def __init__(
        self,
        robot: AthleteModel,
        stance: Stance,
        leg: int,
        terrain: Terrain,
        margin: float,
        clearance: float,
        rejected: dict[str, int],
    ) -> None:
        self.robot, self.stance, self.leg, self.terrain = robot, stance, leg, terrain
        self.margin, self.clearance, self.rejected = margin, clearance, rejected
        self.memo: dict[bytes, tuple[Stance, float] | None] = {}
        self.checked = 0

    def reject(self, why: str) -> None:
        self.rejected[why] = self.rejected.get(why, 0) + 1

    def __call__(self, d: np.ndarray) -> tuple[Stance, float] | None:
        from athlete_opt.moves.shift_path import check_shift_path, planted_shift

        key = np.round(d, 6).tobytes()
        if key in self.memo:
            return self.memo[key]
        self.checked += 1
        robot, stance, leg = self.robot, self.stance, self.leg
        out = None
        chassis = pin.SE3(stance.chassis.rotation, stance.chassis.translation + d)
        up = stance.feet[leg] + np.outer(np.linspace(0.0, RECALIBRATION_LIFT, 4), [0.0, 0.0, 1.0])
        path = None
        if not np.all(robot.leg_ik_batch(leg, chassis, up)[2]):
            self.reject(f"leg {leg} cannot lift its foot")
        elif _belly_low(robot, self.terrain, chassis, float(np.linalg.norm(d[:2])), self.clearance):
            self.reject("the chassis too close to the terrain")
        elif not (path := check_shift_path(robot, stance, d)).ok:
            self.reject(f"planted leg {path.leg} cannot follow the shift")
        else:
            new = planted_shift(robot, stance, path)
            swing = new.with_contacts([bool(c) and i != leg for i, c in enumerate(new.contacts)])
            u = lifted_utilization(robot, new, leg)
            if support_margin(swing) < self.margin - 1e-9:
                self.reject(f"CoM margin below {self.margin:.2f} m")
            elif not math.isfinite(u):
                self.reject("no force distribution")
            else:
                out = (new, u)
        self.memo[key] = out
        return out


def _compass(evaluate: _Evaluator, d0: np.ndarray, u0: float, aim: float) -> np.ndarray:
    """Compass search from ``d0`` (utilisation ``u0``) lowering the lift's utilisation.

    Six moves (+-x, +-y, +-z) of the current step; the best improving one is taken, else the
    step halves; it stops at ``aim``, or after :data:`UNLOAD_REFINE` shifts checked, within
    :data:`UNLOAD_MAX_SHIFT`.
    """
    d, u = np.array(d0, dtype=float), float(u0)
    step = np.array([0.1, 0.1, 0.05])
    checked = 0
    while checked < UNLOAD_REFINE and step[0] >= 0.0124 and u > aim:
        best = None
        for k in range(3):
            for sign in (1.0, -1.0):
                c = d.copy()
                c[k] += sign * step[k]
                if np.linalg.norm(c[:2]) > UNLOAD_MAX_SHIFT[0] + 1e-9:
                    continue
                if abs(c[2]) > UNLOAD_MAX_SHIFT[1] + 1e-9:
                    continue
                checked += 1
                got = evaluate(c)
                if got is not None and got[1] < u - 1e-4 and (best is None or got[1] < best[1]):
                    best = (c, got[1])
        if best is None:
            step = step / 2.0
        else:
            d, u = best
    return d


def _shift_qp(
    robot: AthleteModel,
    stance: Stance,
    leg: int,
    terrain: Terrain,
    away: np.ndarray,
    margin: float,
    limit: float,
    clearance: float,
    rejected: dict[str, int],
) -> np.ndarray | None:
    """The chassis-shift QP's shift for lifting ``leg`` (None if it has none)."""
    from athlete_opt import footholds

    try:
        qp = footholds.solve_shift(
            robot,
            stance,
            leg,
            terrain,
            direction=away,
            margin=margin,
            max_torque=limit,
            lift_height=RECALIBRATION_LIFT,
            clearance=clearance,
        )
    except SolveError as exc:  # no QP answer
        rejected[f"shift QP: {exc}"] = 1
        return None
    if not qp.success or float(np.linalg.norm(qp.shift)) < 0.01:
        rejected[f"shift QP {qp.status.value}"] = 1
        return None
    return np.asarray(qp.shift, dtype=float)


def _belly_low(
    robot: AthleteModel, terrain: Terrain, chassis: pin.SE3, reach: float, clearance: float
) -> bool:
    """Whether the chassis bottom comes within ``clearance`` of the terrain it can sweep."""
    shape = robot.chassis_shape()
    radius, half = shape.radius, shape.depth
    xy = chassis.translation[:2]
    sub = terrain.crop(xy, radius + reach)
    gx, gy = np.meshgrid(sub.x, sub.y)
    z = np.where(np.hypot(gx - xy[0], gy - xy[1]) <= radius + reach, sub.elevation, np.nan)
    if not np.isfinite(z).any():
        return False
    return float(chassis.translation[2]) - half < float(np.nanmax(z)) + clearance
