"""Helpers the onboard controllers share: minimum-jerk timing, the delta IK, load targets."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.geometry import convex_hull, wrap_angle

if TYPE_CHECKING:
    from athlete_opt.sim.onboard import Measurement, Onboard

__all__ = [
    "MAX_OFFSET",
    "SPEED_FRACTION",
    "desired_loads",
    "flip_wrist",
    "hip_levers",
    "interp",
    "leg_ik",
    "min_jerk",
    "path_duration",
    "sag_offset",
    "support_polygon",
]


SPEED_FRACTION = 0.6
"""Fraction of a joint's velocity limit the controllers' paths use."""

MAX_OFFSET = 0.15
"""Largest sag offset [rad] kept by the delta IK (beyond: another IK branch)."""


def min_jerk(tau: float) -> float:
    """Minimum-jerk time scaling ``s(tau)``, ``tau`` clipped to [0, 1]."""
    t = min(max(tau, 0.0), 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def path_duration(path: np.ndarray, vlim: np.ndarray, t_min: float) -> float:
    """Minimum-jerk duration [s] of a joint path ``(K, n)`` within ``SPEED_FRACTION * vlim``.

    The samples are equally spaced in the path parameter ``u``, so a joint moves at
    ``|dq_k| (K - 1) du/dt`` on segment ``k``; with ``du/dt <= 1.875 / T`` the duration is set
    by the steepest segment (the total length ``L`` for a uniform path; a path that is fast on
    a few segments -- a wrist near its singularity -- gets the time it needs there).
    """
    if len(path) < 2:
        return t_min
    steep = np.abs(np.diff(path, axis=0)).max(axis=0) * (len(path) - 1)
    return max(t_min, float(np.max(1.875 * steep / (SPEED_FRACTION * vlim))))


def interp(u: np.ndarray, qs: np.ndarray, s: float) -> np.ndarray:
    """Piecewise-linear interpolation of samples ``qs (K, n)`` at parameters ``u (K,)``."""
    if s <= u[0]:
        return qs[0].copy()
    if s >= u[-1]:
        return qs[-1].copy()
    k = int(np.searchsorted(u, s)) - 1
    w = (s - u[k]) / (u[k + 1] - u[k])
    return (1.0 - w) * qs[k] + w * qs[k + 1]


def sag_offset(qref_leg: np.ndarray, q_ik: np.ndarray) -> np.ndarray:
    """Sag offset ``(6,)`` of a leg: ``q_ref - q_ik`` on the three big joints.

    The wrist carries little torque and may switch IK branch when the wheel steers, so it gets
    none; an offset above 0.15 rad (a different IK branch) is dropped.
    """
    off = np.zeros(6)
    d = np.asarray(wrap_angle(qref_leg[:3] - q_ik[:3]), dtype=float)
    if np.max(np.abs(d)) <= MAX_OFFSET:
        off[:3] = d
    return off


def flip_wrist(q: np.ndarray) -> np.ndarray:
    """The other wrist solution ``(n, 6)`` of leg angles ``q``.

    The same fork axis with the wheel turned by pi about it (axle and rolling direction
    reversed): ``R' = Rx(a) Ry(b) Rz(c) Rx(pi)`` re-expressed in the wrist's X-Y-Z angles (knee
    roll, ankle pitch, ankle roll).
    """
    a, b, c = q[:, 3], q[:, 4], q[:, 5]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    # entries of R = Rx(a) Ry(b) Rz(c) needed below; R' = R diag(1, -1, -1)
    r00, r01, r02 = cb * cc, -cb * sc, sb
    r12 = -sa * cb
    r22 = ca * cb
    out = q.copy()
    out[:, 4] = np.arcsin(np.clip(-r02, -1.0, 1.0))
    out[:, 3] = np.arctan2(r12, -r22)
    out[:, 5] = np.arctan2(r01, r00)
    return out


def leg_ik(
    sim: Onboard,
    leg: int,
    chassis: pin.SE3,
    targets: np.ndarray,
    heading: float,
    near: np.ndarray,
    max_jump: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leg IK whose wheel orientation is continuous with the joint angles ``near`` ``(6,)``.

    The closed-form IK chooses between the two orientations of the wheel (rolling direction
    ``+-heading``) by the smaller wrist angles, which flips the wrist by pi when the heading
    crosses the tie (a wheel steered tangentially sits exactly on it). A controller must not do
    that under load, so of the two wrist solutions the one closer to ``near`` is kept (if it is
    within the joint limits).

    With ``max_jump`` [rad] (incremental tracking, where any real motion is small), a solution
    whose wrist is farther than that from ``near`` -- a +-pi joint wrapped at its limit -- is not
    ok: the servo would spin the wrist round under load.

    Returns:
        ``q (n, 6)``, ``miss (n,)``, ``ok (n,)`` as :meth:`AthleteModel.leg_ik_batch`.
    """
    pts = np.asarray(targets, dtype=float).reshape(-1, 3)
    q, miss, ok = sim.robot.leg_ik_batch(leg, chassis, pts, heading=heading)
    if len(pts) == 1:  # the controllers' case: the same on floats (no numpy per-call cost)
        return _pick_wrist_one(sim, leg, q, miss, ok, near, max_jump)
    alt = flip_wrist(q)
    lo, hi = sim.robot.leg_limits(leg)
    alt_ok = np.all((alt >= lo - 1e-9) & (alt <= hi + 1e-9), axis=1) & (miss <= 0.0)
    d1 = np.max(np.abs(np.asarray(wrap_angle(q[:, 3:] - near[3:]))), axis=1)
    d2 = np.max(np.abs(np.asarray(wrap_angle(alt[:, 3:] - near[3:]))), axis=1)
    take = alt_ok & ((d2 < d1) | ~ok)
    q = np.where(take[:, None], alt, q)
    ok = np.where(take, True, ok)
    # unwrap the +-pi wrist joints next to ``near`` when the limits allow
    for j in (3, 5):
        cand = near[j] + np.asarray(wrap_angle(q[:, j] - near[j]))
        inside = (cand >= lo[j]) & (cand <= hi[j])
        q[:, j] = np.where(inside, cand, q[:, j])
    if max_jump is not None:
        ok = ok & (np.max(np.abs(q[:, 3:] - near[3:]), axis=1) <= max_jump)
    return q, miss, ok


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _pick_wrist_one(
    sim: Onboard,
    leg: int,
    q: np.ndarray,
    miss: np.ndarray,
    ok: np.ndarray,
    near: np.ndarray,
    max_jump: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`leg_ik`'s choice of wrist for one target, on Python floats."""
    lo, hi = sim.robot.leg_limits(leg)
    lo_l, hi_l, nr = lo.tolist(), hi.tolist(), near.tolist()
    qs = q[0].tolist()
    a, b, c = qs[3], qs[4], qs[5]
    ca, sa, cb, sb, cc, sc = (
        math.cos(a),
        math.sin(a),
        math.cos(b),
        math.sin(b),
        math.cos(c),
        (math.sin(c)),
    )
    # flip_wrist on floats
    alt = qs[:3] + [
        math.atan2(-sa * cb, -(ca * cb)),
        math.asin(min(1.0, max(-1.0, -sb))),
        math.atan2(-cb * sc, cb * cc),
    ]
    good = bool(ok[0])
    alt_ok = float(miss[0]) <= 0.0 and all(
        lo_l[j] - 1e-9 <= alt[j] <= hi_l[j] + 1e-9 for j in range(6)
    )
    d1 = max(abs(_wrap(qs[j] - nr[j])) for j in (3, 4, 5))
    d2 = max(abs(_wrap(alt[j] - nr[j])) for j in (3, 4, 5))
    if alt_ok and (d2 < d1 or not good):
        qs, good = alt, True
    for j in (3, 5):  # unwrap the +-pi wrist joints next to ``near`` when the limits allow
        cand = nr[j] + _wrap(qs[j] - nr[j])
        if lo_l[j] <= cand <= hi_l[j]:
            qs[j] = cand
    if max_jump is not None:
        good = good and max(abs(qs[j] - nr[j]) for j in (3, 4, 5)) <= max_jump
    return np.array([qs]), miss, np.array([good])


def desired_loads(
    weight: float,
    feet_xy: np.ndarray,
    com_xy: np.ndarray,
    levers: np.ndarray | None = None,
) -> np.ndarray | None:
    """Normal forces ``(n,)`` [N] that hold ``weight`` over the feet.

    ``argmin sum w_i F_i^2`` s.t. ``sum F = weight`` and ``sum F (p_i - com) = 0`` (moment
    balance about the centre of mass ``com_xy``), with ``w_i = levers_i^2`` (the horizontal
    hip-to-foot distances: a stretched leg's load costs more hip torque) or ``w_i = 1``
    (minimum norm: what a compliant PD-servoed stance settles to on flat ground). None with
    fewer than three feet or collinear feet.
    """
    if len(feet_xy) < 3:
        return None
    a = np.vstack([np.ones(len(feet_xy)), (feet_xy - com_xy).T])
    winv = np.ones(len(feet_xy)) if levers is None else 1.0 / np.maximum(levers, 0.3) ** 2
    try:
        aw = a * winv
        return aw.T @ np.linalg.solve(aw @ a.T, np.array([weight, 0.0, 0.0]))
    except np.linalg.LinAlgError:
        return None


def hip_levers(sim: Onboard, m: Measurement, legs: list[int]) -> np.ndarray:
    """Horizontal distances [m] from each leg's hip to its foot."""
    return np.array(
        [np.linalg.norm(m.feet[i, :2] - sim.robot.hip_position(i, m.base)[:2]) for i in legs]
    )


def support_polygon(points_xy: np.ndarray) -> np.ndarray:
    """Convex hull ``(m, 2)`` of the contact points (fewer than 3: the points themselves)."""
    if len(points_xy) < 3:
        return np.asarray(points_xy, dtype=float).reshape(-1, 2)
    return convex_hull(points_xy)
