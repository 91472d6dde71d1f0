"""Helpers the onboard controllers share: minimum-jerk timing, the delta IK, load targets."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from athlete_opt.geometry import convex_hull, joint_travel, wrap_angle

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel
    from athlete_opt.sim.onboard import Measurement, Onboard

__all__ = [
    "MAX_OFFSET",
    "SPEED_FRACTION",
    "desired_loads",
    "flip_wrist",
    "hip_levers",
    "interp",
    "leg_ik",
    "leg_ik_floats",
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
    if len(pts) == 1 and isinstance(heading, (int, float)):
        tgt = pts[0].tolist()
        if all(map(math.isfinite, tgt)) and math.isfinite(heading):
            # the controllers' case: the same on floats (no numpy per-call cost)
            qs, miss1, ok1 = leg_ik_floats(sim.robot, leg, chassis, tgt, float(heading))
            return _pick_wrist_one(sim, leg, qs, miss1, ok1, near, max_jump)
    q, miss, ok = sim.robot.leg_ik_batch(leg, chassis, pts, heading=heading)
    if len(pts) == 1:
        return _pick_wrist_one(sim, leg, q[0].tolist(), float(miss[0]), bool(ok[0]), near, max_jump)
    alt = flip_wrist(q)
    lo, hi = sim.robot.leg_limits(leg)
    alt_ok = np.all((alt >= lo - 1e-9) & (alt <= hi + 1e-9), axis=1) & (miss <= 0.0)
    d1 = joint_travel(q[:, 3:], near[3:], lo[3:], hi[3:])  # as the servos would turn
    d2 = joint_travel(alt[:, 3:], near[3:], lo[3:], hi[3:])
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


def _unwrapped(a: float, near: float, lo: float, hi: float) -> float:
    """``a`` moved by 2 pi next to ``near`` when that stays within ``[lo, hi]`` (else ``a``).

    What the servo of a +-pi joint turns to: it cannot wrap past its limits, so a solution
    ``pi`` away by the wrapped angle may be ``2 pi - pi`` away by the joint's travel.
    """
    cand = near + _wrap(a - near)
    return cand if lo <= cand <= hi else a


def leg_ik_floats(
    robot: AthleteModel, leg: int, chassis: pin.SE3, target: list[float], heading: float
) -> tuple[list[float], float, bool]:
    """``robot.leg_ik_batch(leg, chassis, [target], heading=heading)`` for one target, on floats.

    The same closed form (wheel upright: fork along world ``-z``, rolling direction the world
    yaw ``heading`` [rad] projected orthogonal to it; knee up; of the two wrist solutions the
    one with the smaller ``|knee_roll| + |ankle_roll|`` among those within the limits) on Python
    floats: the batch's ~50 numpy calls cost ~100x the arithmetic for one target. The
    controllers' per-leg IK runs here (equal to the batch to rounding, tested).

    Args:
        robot: the robot.
        leg: leg index.
        chassis: chassis placement (world frame).
        target: foot contact point ``[x, y, z]`` [m], world frame (finite).
        heading: wheel rolling direction, world yaw [rad] (finite).

    Returns:
        ``q`` (6 floats, rad), ``miss`` [m], ``ok`` as the batch's first row.
    """
    g = robot.leg
    mf = robot.mount_frame(leg, chassis)
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = mf.rotation.tolist()
    tx, ty, tz = mf.translation.tolist()
    ax = target[0] - tx
    ay = target[1] - ty
    az = target[2] + g.ankle_to_ground - tz  # the ankle, upright wheel
    p0 = ax * m00 + ay * m10 + az * m20  # mount frame
    p1 = ax * m01 + ay * m11 + az * m21
    p2 = ax * m02 + ay * m12 + az * m22
    q0 = math.atan2(p1, p0)
    x = math.hypot(p0, p1) - g.hip_offset
    y = -p2
    d = math.hypot(x, y)
    l1, l2 = g.thigh, g.shin
    c2 = (d * d - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    miss = max(0.0, d - (l1 + l2), abs(l1 - l2) - d)
    q2 = math.acos(min(1.0, max(-1.0, c2)))
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    c0, s0 = math.cos(q0), math.sin(q0)
    cb, sb = math.cos(q1 + q2), math.sin(q1 + q2)
    # R_b = R_m Rz(q0) Ry(q1 + q2): the frame just before knee_roll
    k00, k01, k02 = c0 * cb, -s0, c0 * sb
    k10, k11, k12 = s0 * cb, c0, s0 * sb
    k20, k21, k22 = -sb, 0.0, cb
    b00 = m00 * k00 + m01 * k10 + m02 * k20
    b01 = m00 * k01 + m01 * k11 + m02 * k21
    b02 = m00 * k02 + m01 * k12 + m02 * k22
    b10 = m10 * k00 + m11 * k10 + m12 * k20
    b11 = m10 * k01 + m11 * k11 + m12 * k21
    b12 = m10 * k02 + m11 * k12 + m12 * k22
    b20 = m20 * k00 + m21 * k10 + m22 * k20
    b21 = m20 * k01 + m21 * k11 + m22 * k21
    b22 = m20 * k02 + m21 * k12 + m22 * k22
    # desired fork frame: x = -up = -e_z, z = the heading orthogonal to x, y = z cross x
    wx, wy, wz = math.cos(heading), math.sin(heading), 0.0
    dot = -wz
    zx, zy, zz = wx, wy, wz + dot
    zn = math.sqrt(zx * zx + zy * zy + zz * zz)
    if zn < 1e-6:  # heading along the fork (degenerate): the chassis x axis
        zx, zy, zz = m00, m10, m20 + (-m20)
        zn = math.sqrt(zx * zx + zy * zy + zz * zz)
    zx, zy, zz = zx / zn, zy / zn, zz / zn
    yx, yy, yz = -zy, zx, 0.0  # z x (0, 0, -1)
    # R_w = R_b^T [x y z]: the entries the wrist angles need
    w00 = -b20
    w01 = b00 * yx + b10 * yy + b20 * yz
    w02 = b00 * zx + b10 * zy + b20 * zz
    w12 = b01 * zx + b11 * zy + b21 * zz
    w22 = b02 * zx + b12 * zy + b22 * zz
    lo, hi = robot.leg_limits(leg)
    lo_l, hi_l = lo.tolist(), hi.tolist()
    best: list[float] | None = None
    best_cost, best_in = math.inf, False
    for f in (1.0, -1.0):  # heading w or -w: R_w Rx(pi) flips columns 1 and 2
        b = math.asin(min(1.0, max(-1.0, w02 * f)))
        a = math.atan2(-w12 * f, w22 * f)
        c = math.atan2(-w01 * f, w00)
        qq = [q0, q1, q2, a, b, c]
        inside = all(lo_l[j] - 1e-9 <= qq[j] <= hi_l[j] + 1e-9 for j in range(6))
        cost = abs(a) + abs(c) + (0.0 if inside else 1e3)
        if best is None or cost < best_cost:
            best, best_cost, best_in = qq, cost, inside
    assert best is not None
    return best, miss, miss <= 0.0 and best_in


def _pick_wrist_one(
    sim: Onboard,
    leg: int,
    qs: list[float],
    miss: float,
    good: bool,
    near: np.ndarray,
    max_jump: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`leg_ik`'s choice of wrist for one target (the IK's ``qs``), on Python floats."""
    lo, hi = sim.robot.leg_limits(leg)
    lo_l, hi_l, nr = lo.tolist(), hi.tolist(), near.tolist()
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
    alt_ok = miss <= 0.0 and all(lo_l[j] - 1e-9 <= alt[j] <= hi_l[j] + 1e-9 for j in range(6))
    d1 = max(abs(_unwrapped(qs[j], nr[j], lo_l[j], hi_l[j]) - nr[j]) for j in (3, 4, 5))
    d2 = max(abs(_unwrapped(alt[j], nr[j], lo_l[j], hi_l[j]) - nr[j]) for j in (3, 4, 5))
    if alt_ok and (d2 < d1 or not good):
        qs, good = alt, True
    for j in (3, 5):  # unwrap the +-pi wrist joints next to ``near`` when the limits allow
        cand = nr[j] + _wrap(qs[j] - nr[j])
        if lo_l[j] <= cand <= hi_l[j]:
            qs[j] = cand
    if max_jump is not None:
        good = good and max(abs(qs[j] - nr[j]) for j in (3, 4, 5)) <= max_jump
    return np.array([qs]), np.array([miss]), np.array([good])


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
