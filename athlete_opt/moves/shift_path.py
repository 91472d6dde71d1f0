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

__all__ = ["ShiftPath", "check_shift_path", "planted_shift"]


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
        miss: [m] how far that sample's ankle is out of reach (0: a joint limit).
        message: why not (empty if ok).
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


def check_shift_path(
    robot: AthleteModel,
    stance: Stance,
    delta: np.ndarray,
    dyaw: float = 0.0,
    samples: int = PATH_SAMPLES,
) -> ShiftPath:
    """Whether the robot can shift its chassis by ``delta`` and turn it by ``dyaw`` from ``stance``.

    Every leg in contact keeps its foot and its fork frame (from the stance's joint angles)
    along ``samples`` equally spaced samples of the chassis path ``T(s)``
    (:func:`~athlete_opt.fork_ik.planted_leg_path`), as the robot's shift controller does.

    Args:
        robot: the robot model.
        stance: the stance before the shift.
        delta: ``(3,)`` chassis translation [m], world frame.
        dyaw: chassis turn about its origin [rad].
        samples: path samples (>= 2; the controller's :data:`~athlete_opt.fork_ik.PATH_SAMPLES`).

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
        paths[leg] = q
    return ShiftPath(True, d, float(dyaw), u, paths, -1, 1.0, 0.0, "")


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
