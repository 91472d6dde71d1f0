"""What the simulated robot refuses before anything moves: joint limits, absurd values, time caps.

A real robot's onboard software rejects a command it cannot or must not run; the simulator does
the same, before the first servo reference changes:

* **joint limits** -- a :class:`~athlete_opt.commands.JointMove` sample beyond a joint's URDF
  position limits raises :class:`~athlete_opt.errors.InvalidInput` naming the joint, the sample,
  the value and the limits;
* **absurd values** -- lengths (step targets, lift heights, shifts, roll distances) beyond
  :data:`MAX_LENGTH` and yaws beyond :data:`MAX_ANGLE` raise ``InvalidInput``;
* **duration cap** -- every command's planned duration, and every ``hold``, is bounded by
  ``Limits.max_duration`` (600 s by default): a longer one raises ``InvalidInput``, so no call
  simulates for more than the cap plus the monitor's 30 s time-out;
* **the map** -- :func:`off_map` lists the points the terrain map does not cover: ``reset`` on a
  stance the map does not cover raises :class:`~athlete_opt.errors.OffMap`, a step or roll that
  would end off the map returns ``Status.OFF_MAP`` without moving, and a wheel that leaves the
  map while a command runs aborts it (``Status.OFF_MAP``: no ground there).
"""

from __future__ import annotations

import math

import numpy as np

from athlete_opt.commands import Command, JointMove, Roll, Rotate, ShiftChassis, Step
from athlete_opt.errors import InvalidInput
from athlete_opt.robot import AthleteModel
from athlete_opt.terrain import Terrain

__all__ = [
    "JOINT_TOLERANCE",
    "MAX_ANGLE",
    "MAX_LENGTH",
    "check_command",
    "check_duration",
    "check_joint_limits",
    "hermite_extrema",
    "is_number",
    "off_map",
]

MAX_LENGTH = 1.0e4
"""Largest length [m] a command may name (10 km: beyond any map the robot works on)."""

MAX_ANGLE = 1.0e3
"""Largest yaw [rad] a command may name (about 160 turns)."""

JOINT_TOLERANCE = 1.0e-6
"""How far [rad] past a URDF position limit a JointMove sample may be (rounding)."""

_JOINTS = ("hip_yaw", "hip_pitch", "knee_pitch", "knee_roll", "ankle_pitch", "ankle_roll")


def is_number(value: object) -> bool:
    """Whether ``value`` is a real number (int or float, numpy's too) and not a bool."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def check_duration(what: str, duration: float, cap: float) -> None:
    """Refuse a simulated ``duration`` [s] beyond ``cap`` [s].

    Raises:
        InvalidInput: ``duration > cap``; the message says how to split the command.
    """
    if duration > cap:
        raise InvalidInput(
            f"{what} would take {duration:.4g} s of simulated time, more than the cap of "
            f"{cap:g} s (Limits.max_duration): split it into shorter commands"
        )


def hermite_extrema(t: np.ndarray, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """The exact lowest and highest value of each joint's cubic Hermite curve on each segment.

    On segment ``k`` (``s = (t - t_k) / h`` in [0, 1], ``h = t_{k+1} - t_k``) the curve is
    ``p(s) = h00 q_k + h10 h v_k + h01 q_{k+1} + h11 h v_{k+1}`` (the interpolation of
    :class:`~athlete_opt.sim.controllers.joint_move.JointMoveController`); its derivative
    ``p'(s) = a s^2 + b s + c`` with ``a = 6 (q_k - q_{k+1}) + 3 h (v_k + v_{k+1})``,
    ``b = 6 (q_{k+1} - q_k) - h (4 v_k + 2 v_{k+1})``, ``c = h v_k``: the extrema are at the
    ends or at the real roots of ``p'`` inside (0, 1) (closed form).

    Args:
        t: sample times ``(n,)`` [s], increasing.
        q: positions ``(n, m)`` [rad].
        v: velocities ``(n, m)`` [rad/s].

    Returns:
        ``(lo, s_lo, hi, s_hi)``, each ``(n - 1, m)``: the extreme values [rad] and where they
        are (``s`` in [0, 1]) per segment and joint.
    """
    h = np.diff(t)[:, None]
    q0, q1 = q[:-1], q[1:]
    m0, m1 = h * v[:-1], h * v[1:]
    a = 6.0 * (q0 - q1) + 3.0 * (m0 + m1)
    b = 6.0 * (q1 - q0) - 4.0 * m0 - 2.0 * m1
    c = m0
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    quad = np.abs(a) > 1e-12 * (np.abs(b) + np.abs(c) + 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        # the stable pair of roots: r1 = (-b - sign(b) root) / (2 a), r2 = c / (a r1)
        w = -0.5 * (b + np.copysign(root, b))
        r1 = np.where(quad, w / a, np.where(b != 0.0, -c / b, 0.0))
        r2 = np.where(quad & (w != 0.0), c / w, 0.0)
    ok = disc >= 0.0
    cand = [np.zeros_like(a), np.ones_like(a)]
    for r in (r1, r2):
        cand.append(np.where(ok & np.isfinite(r), np.clip(r, 0.0, 1.0), 0.0))
    s = np.stack(cand)
    s2, s3 = s * s, s * s * s
    p = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * m0 + (3 * s2 - 2 * s3) * q1
    p = p + (s3 - s2) * m1
    i_lo, i_hi = np.argmin(p, axis=0), np.argmax(p, axis=0)
    pick = np.take_along_axis
    return (
        pick(p, i_lo[None], 0)[0],
        pick(s, i_lo[None], 0)[0],
        pick(p, i_hi[None], 0)[0],
        pick(s, i_hi[None], 0)[0],
    )


def check_joint_limits(robot: AthleteModel, cmd: JointMove) -> None:
    """Refuse a JointMove whose samples, or the curve between them, leave the URDF limits.

    Without velocities the executor interpolates linearly, so the samples bound the curve;
    with velocities ``cmd.v`` the cubic Hermite curve can overshoot between samples, so the
    exact extrema of each segment (:func:`hermite_extrema`) are checked too.

    Raises:
        InvalidInput: the first offending joint, sample (or segment and time), value and
            limits.
    """
    for k, leg in enumerate(cmd.legs):
        lo, hi = robot.leg_limits(leg)
        q = cmd.q[:, 6 * k : 6 * k + 6]
        over = (q < lo - JOINT_TOLERANCE) | (q > hi + JOINT_TOLERANCE)
        if over.any():
            s, j = (int(i) for i in np.argwhere(over)[0])
            raise InvalidInput(
                f"JointMove sample {s} (t = {cmd.t[s]:.3f} s) sets leg{leg}_{_JOINTS[j]} to "
                f"{q[s, j]:.3f} rad, beyond its limits [{lo[j]:.3f}, {hi[j]:.3f}] rad: "
                "refused before moving (replan within the joint limits)"
            )
    if cmd.v is None:
        return
    t = np.asarray(cmd.t, dtype=float)
    for k, leg in enumerate(cmd.legs):
        lo, hi = robot.leg_limits(leg)
        cols = slice(6 * k, 6 * k + 6)
        p_lo, s_lo, p_hi, s_hi = hermite_extrema(t, cmd.q[:, cols], cmd.v[:, cols])
        over = (p_lo < lo - JOINT_TOLERANCE) | (p_hi > hi + JOINT_TOLERANCE)
        if over.any():
            g, j = (int(i) for i in np.argwhere(over)[0])
            high = bool(p_hi[g, j] > hi[j] + JOINT_TOLERANCE)
            value, s = (p_hi[g, j], s_hi[g, j]) if high else (p_lo[g, j], s_lo[g, j])
            tm = t[g] + s * (t[g + 1] - t[g])
            raise InvalidInput(
                f"JointMove's cubic Hermite interpolation (velocities v) between samples {g} and "
                f"{g + 1} takes leg{leg}_{_JOINTS[j]} to {value:.4f} rad at t = {tm:.3f} s, "
                f"beyond its limits [{lo[j]:.3f}, {hi[j]:.3f}] rad although the samples are "
                "within: refused before moving (lower the velocities near the limit, add "
                "samples, or omit v for linear interpolation)"
            )


def _length(owner: str, name: str, value: float | np.ndarray) -> None:
    big = float(np.max(np.abs(value)))
    if big > MAX_LENGTH:
        raise InvalidInput(
            f"{owner}.{name} of {big:.3g} m is absurd (more than {MAX_LENGTH:g} m): refused"
        )


def check_command(robot: AthleteModel, cmd: Command, cap: float) -> None:
    """The checks that need no simulation: joint limits, absurd values, the duration cap.

    Args:
        robot: the robot (its joint limits).
        cmd: the command.
        cap: the duration cap [s] (``Limits.max_duration``).

    Raises:
        InvalidInput: the command is refused (the message names the value and the bound).
    """
    if isinstance(cmd, JointMove):
        check_duration(f"JointMove of legs {list(cmd.legs)}", cmd.duration, cap)
        check_joint_limits(robot, cmd)
    elif isinstance(cmd, Step):
        _length("Step", "target", cmd.target)
        _length("Step", "lift_height", cmd.lift_height)
    elif isinstance(cmd, ShiftChassis):
        _length("ShiftChassis", "delta", cmd.delta)
    elif isinstance(cmd, Roll):
        _length("Roll", "distance", cmd.distance)
        for e in cmd.schedule:
            if e.height is not None:
                _length("LegEvent", "height", e.height)
    if isinstance(cmd, (Roll, Rotate)) and abs(cmd.dyaw) > MAX_ANGLE:
        raise InvalidInput(
            f"{type(cmd).__name__}.dyaw of {cmd.dyaw:.3g} rad is absurd (more than "
            f"{MAX_ANGLE:g} rad): refused"
        )


def off_map(terrain: Terrain, xy: np.ndarray) -> np.ndarray:
    """Indices of the points ``(n, 2)`` (world xy [m]) the terrain map does not cover."""
    xmin, xmax, ymin, ymax = terrain.bounds
    p = np.asarray(xy, dtype=float).reshape(-1, 2)
    bad = ~((p[:, 0] >= xmin) & (p[:, 0] <= xmax) & (p[:, 1] >= ymin) & (p[:, 1] <= ymax))
    return np.flatnonzero(bad | ~np.isfinite(p).all(axis=1))


def describe_bounds(terrain: Terrain) -> str:
    """``x in [a, b], y in [c, d] m`` of the terrain map."""
    xmin, xmax, ymin, ymax = terrain.bounds
    return f"x in [{xmin:.2f}, {xmax:.2f}], y in [{ymin:.2f}, {ymax:.2f}] m"


def roll_duration(distance: float, dyaw: float, radius: float, speed: float) -> float:
    """A lower bound [s] of a roll's duration: its longest wheel path at ``speed`` [m/s]."""
    return max(abs(distance), abs(dyaw) * radius) / speed if speed > 0 else math.inf
