"""A chassis shift's path checked with the IK the robot flies it with: planted wheels kept.

The robot's shift controller (:class:`~athlete_opt.sim.controllers.shift.ShiftController`)
moves the chassis along a straight path with every foot on the ground fixed, its wheel as it
stands (:func:`~athlete_opt.fork_ik.planted_leg_path`: the fork frame the leg measures at the
start, kept in the world), and refuses the shift if any sample of any planted leg is out of
reach or past a joint limit. A shift the planner proposes must pass the same test, on the
same samples, from the stance's own joint angles; otherwise a stance measured with a wheel a
fraction of a degree off the vertical (whose upright re-solve needs a hip yaw past its limit)
gets a shift the robot refuses at 0 % of its path, or the planner drops one the robot could
fly. :func:`check_shift_path` is that test; :func:`planted_shift` the stance the robot stands
in afterwards. World frame: x forward, y left, z up [m].

The test also times the path as the controller does (:func:`shift_duration`) and refuses a
shift longer than :data:`MAX_SHIFT_DURATION`: a planted wheel whose wrist passes near its
singularity on the way (the fork frame kept in the world while the leg turns under it) must
turn its knee roll by up to ~pi within a few samples, and the controller slows the whole
shift down to that joint's speed limit. Such a shift lasts minutes while the feet carry the
chassis through a changing stance, and the wheels creep: the 0.5 m ledge square's 0.78 m
shift (planned 99 s, 467 s from the robot's measured stance) crept a wheel 0.068 m at
~0.15 mm/s, past the slip limit. An ordinary shift takes 1-30 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput
from athlete_opt.fork_ik import PATH_SAMPLES, fork_frame, planted_leg_path
from athlete_opt.geometry import rot_z
from athlete_opt.robot import AthleteModel
from athlete_opt.stance import Stance

__all__ = [
    "MAX_SHIFT_DURATION",
    "SHIFT_JOINT_MARGIN",
    "ShiftPath",
    "check_shift_path",
    "planted_shift",
    "shift_duration",
]

#: Longest a planned chassis shift may take [s] (its path at the controller's speed law,
#: :func:`shift_duration`). Wheels creep under a stance held for minutes while it changes
#: (~0.15 mm/s measured at 1.4 kN of tangential correction: the robot's 0.03 m slip limit in
#: ~200 s); ordinary shifts take 1-30 s, a wrist passing near its singularity 100-500 s.
MAX_SHIFT_DURATION = 60.0
#: The shift controller's timing law: a minimum-jerk path whose steepest segment runs at
#: ``_SPEED_FRACTION`` of the joint's velocity limit (peak speed factor ``_MIN_JERK_PEAK``),
#: at least ``_MIN_SHIFT_TIME`` [s].
#: Margin [rad] a planted leg's hip yaw keeps from its limits at the end of a shift: an
#: open-loop plan's chassis is a few cm off its stances when the shift starts (the rolls drift
#: ~1 cm each), and a hip yaw planned 0.020 rad inside its limit on the 0.1 m ledge at 30 deg
#: (1.1 m from the foot) was 0.006 rad past it from the chassis the robot reached.
SHIFT_JOINT_MARGIN = 0.035
_SPEED_FRACTION = 0.6
_MIN_JERK_PEAK = 1.875
_MIN_SHIFT_TIME = 1.0


@dataclass(frozen=True)
class ShiftPath:
    """The planted legs' joint paths of a chassis shift (what the robot's controller flies).

    Attributes:
        ok: every planted leg follows the whole path within reach and its joint limits.
        delta: ``(3,)`` chassis translation [m], world frame.
        dyaw: chassis turn about its origin [rad].
        u: ``(K,)`` path parameters of the samples, 0 to 1.
        q: ``{leg: (K, 6)}`` joint angles [rad] of each planted leg along the path (the legs
            checked before the first that fails, if one does).
        leg: the first planted leg that cannot follow (-1 if none).
        s: path parameter of its first failing sample (1.0 if none).
        miss: [m] how far that sample's ankle is out of reach (0: a joint limit; 0 also when
            the path is in reach but too slow).
        message: why not (empty if ok).
        duration: [s] the time the robot's controller takes along the path
            (:func:`shift_duration`; ``inf`` when a leg cannot follow).
    """

    ok: bool
    delta: np.ndarray
    dyaw: float
    u: np.ndarray
    q: dict[int, np.ndarray]
    leg: int
    s: float
    miss: float
    message: str
    duration: float = float("inf")


def check_shift_path(
    robot: AthleteModel,
    stance: Stance,
    delta: np.ndarray,
    dyaw: float = 0.0,
    samples: int = PATH_SAMPLES,
    joint_margin: float | None = None,
) -> ShiftPath:
    """Whether the robot can shift its chassis by ``delta`` and turn it by ``dyaw`` from ``stance``.

    Every leg in contact keeps its foot and its fork frame (from the stance's joint angles)
    along ``samples`` equally spaced samples of the chassis path ``T(s)``
    (:func:`~athlete_opt.fork_ik.planted_leg_path`), as the robot's shift controller does,
    and the whole path takes at most :data:`MAX_SHIFT_DURATION` at the controller's speed
    law (:func:`shift_duration`). At the end of the path each planted leg's hip yaw keeps
    ``joint_margin`` [rad] from its limits, or as much as it had at the start if that was
    less (a shift need not free a leg it leaves as it was): the robot flies the shift from the
    chassis it measures, which an open-loop plan reaches a few centimetres off its stances
    (each roll drifts ~1 cm), and a hip yaw planned at the limit then lands past it.

    Args:
        robot: the robot model.
        stance: the stance before the shift.
        delta: ``(3,)`` chassis translation [m], world frame.
        dyaw: chassis turn about its origin [rad].
        samples: path samples (>= 2; the controller's :data:`~athlete_opt.fork_ik.PATH_SAMPLES`).
        joint_margin: the hip yaws' margin [rad] at the end of the path (None:
            :data:`SHIFT_JOINT_MARGIN`; 0 checks only the limits).

    Returns:
        The :class:`ShiftPath`.

    Raises:
        InvalidInput: ``delta`` not a finite ``(3,)`` vector, ``dyaw`` not finite, fewer than 2
            samples.
    """
    d = np.array(delta, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise InvalidInput(f"shift must be a finite (3,) vector [m], got {delta!r}")
    if not isinstance(dyaw, (int, float, np.integer, np.floating)) or not np.isfinite(dyaw):
        raise InvalidInput(f"dyaw must be a finite number [rad], got {dyaw!r}")
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise InvalidInput(f"samples must be an integer >= 2, got {samples!r}")
    margin = SHIFT_JOINT_MARGIN if joint_margin is None else joint_margin
    if not isinstance(margin, (int, float, np.integer, np.floating)) or not margin >= 0.0:
        raise InvalidInput(f"joint_margin must be a number >= 0 [rad], got {joint_margin!r}")
    u = np.linspace(0.0, 1.0, int(samples))
    d.flags.writeable = False
    u.flags.writeable = False
    paths: dict[int, np.ndarray] = {}
    for leg in stance.contact_legs:
        q, miss, ok = planted_leg_path(
            robot, leg, stance.chassis, stance.leg_q(leg), d, float(dyaw), u
        )
        if not ok.all():
            k = int(np.argmin(ok))
            why = f"{miss[k]:.3f} m out of reach" if miss[k] > 0.0 else "a joint past its limit"
            msg = (
                f"chassis shift by {np.round(d, 3).tolist()} m, yaw {float(dyaw):.3f} rad: planted "
                f"leg {leg} (its wheel kept as it stands) cannot follow at {100 * u[k]:.0f} % of "
                f"the path ({why}); shift less or in another direction, or step that leg first"
            )
            return ShiftPath(False, d, float(dyaw), u, paths, leg, float(u[k]), float(miss[k]), msg)
        lo, hi = robot.leg_limits(leg)
        room = [min(q[k, 0] - lo[0], hi[0] - q[k, 0]) for k in (0, -1)]
        if room[1] < min(float(margin), room[0]) - 1e-9:
            msg = (
                f"chassis shift by {np.round(d, 3).tolist()} m, yaw {float(dyaw):.3f} rad ends "
                f"with planted leg {leg}'s hip yaw {room[1]:.3f} rad from its limit (< "
                f"{float(margin):.3f} rad: a chassis a few cm off the plan takes it past); shift "
                "less or in another direction, or step that leg first"
            )
            return ShiftPath(False, d, float(dyaw), u, paths, leg, 1.0, 0.0, msg)
        paths[leg] = q
    t = shift_duration(robot, paths)
    if t > MAX_SHIFT_DURATION:
        leg, j, k = _slowest(robot, paths)
        msg = (
            f"chassis shift by {np.round(d, 3).tolist()} m, yaw {float(dyaw):.3f} rad takes "
            f"{t:.0f} s (> {MAX_SHIFT_DURATION:.0f} s: the wheels creep under a stance held that "
            f"long): planted leg {leg}'s joint {j} turns "
            f"{abs(paths[leg][k + 1, j] - paths[leg][k, j]):.2f} rad between two samples at "
            f"{100 * u[k]:.0f} % of the path (its wrist near its singularity); shift less or "
            "in another direction, or step that leg first"
        )
        return ShiftPath(False, d, float(dyaw), u, paths, leg, float(u[k]), 0.0, msg, t)
    return ShiftPath(True, d, float(dyaw), u, paths, -1, 1.0, 0.0, "", t)


def shift_duration(robot: AthleteModel, paths: dict[int, np.ndarray]) -> float:
    r"""Time [s] the robot's shift controller takes along the planted legs' joint ``paths``.

    ``paths`` ``{leg: (K, 6)}`` [rad] on equally spaced path parameters (as
    :func:`check_shift_path` gives them). The controller moves every leg along one
    minimum-jerk time law, so the steepest segment of any joint sets the duration:

    .. math::

        T = \max\Big(T_{min},\; \max_{leg, j, k}
            \frac{1.875\, |q_{k+1,j} - q_{k,j}|\, (K - 1)}{0.6\, \dot q_{max,j}}\Big)

    (1.875 the peak of the minimum-jerk speed, 0.6 the fraction of each joint's velocity
    limit the controllers use, ``T_min`` = 1 s).
    """
    t = _MIN_SHIFT_TIME
    for leg, q in paths.items():
        if len(q) < 2:
            continue
        steep = np.abs(np.diff(q, axis=0)).max(axis=0) * (len(q) - 1)
        vlim = _SPEED_FRACTION * robot.velocity_limit[robot.v_indices(leg)]
        t = max(t, float(np.max(_MIN_JERK_PEAK * steep / vlim)))
    return t


def _slowest(robot: AthleteModel, paths: dict[int, np.ndarray]) -> tuple[int, int, int]:
    """(leg, joint, segment) of the steepest joint segment relative to its speed limit."""
    best, out = -1.0, (-1, 0, 0)
    for leg, q in paths.items():
        if len(q) < 2:
            continue
        rate = np.abs(np.diff(q, axis=0)) / robot.velocity_limit[robot.v_indices(leg)]
        k, j = np.unravel_index(int(np.argmax(rate)), rate.shape)
        if rate[k, j] > best:
            best, out = float(rate[k, j]), (int(leg), int(j), int(k))
    return out


def planted_shift(robot: AthleteModel, stance: Stance, path: ShiftPath) -> Stance:
    """The stance the robot stands in after the checked shift ``path`` from ``stance``.

    The chassis is ``T(1) C0`` (translated by ``path.delta``, turned by ``path.dyaw`` about its
    origin); planted legs at their last path sample (feet where they were, wheels as they
    stood); lifted legs ride along with their joints unchanged, as the robot's controller
    moves them (their feet move with the chassis). Pass the ``path`` :func:`check_shift_path`
    returned for this ``stance``.

    Raises:
        InvalidInput: ``path`` is not ok, or its planted legs are not ``stance``'s.
    """
    if not path.ok:
        raise InvalidInput(f"planted_shift needs a shift path that is ok: {path.message}")
    if sorted(path.q) != list(stance.contact_legs):
        raise InvalidInput(
            f"the shift path plants legs {sorted(path.q)}, the stance {list(stance.contact_legs)}"
        )
    c = stance.chassis
    chassis = pin.SE3(rot_z(path.dyaw) @ c.rotation, c.translation + path.delta)
    q = stance.q.copy()
    q[:7] = pin.SE3ToXYZQUAT(chassis)
    feet = stance.feet.copy()
    for leg in range(6):
        if leg in path.q:
            q[robot.q_indices(leg)] = path.q[leg][-1]
        else:
            feet[leg] = fork_frame(robot, leg, chassis, stance.leg_q(leg))[0]
    return Stance(chassis, feet, stance.contacts, q, robot.com(q), stance.normals, robot)
