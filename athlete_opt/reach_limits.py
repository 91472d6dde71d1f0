"""The feet's vertical reach in the nominal stance: a fact about the robot's legs.

Route and chassis planners both use it (the route's climbable rise, the chassis planner's
reach constraints); it sits below both. :func:`reach_limits` derives the numbers from the leg
geometry and confirms them with the robot's IK when an :class:`~athlete_opt.robot.
AthleteModel` is given; without one it uses the shipped robot's link lengths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import Pose2

if TYPE_CHECKING:
    from athlete_opt.robot import AthleteModel

__all__ = [
    "SHIPPED_FOOT_RADIUS",
    "SHIPPED_HIP_HEIGHT",
    "SHIPPED_LEG",
    "ReachLimits",
    "reach_limits",
]

# The shipped robot's numbers (robot_model/README.md), used when no AthleteModel is given.
SHIPPED_LEG = {
    "hip_radius": 1.375,
    "hip_offset": 0.2,
    "thigh": 1.1,
    "shin": 1.1,
    "fork": 0.3,
    "wheel_radius": 0.25,
}
"""Leg geometry of the shipped robot [m]."""
SHIPPED_FOOT_RADIUS = 2.5
"""Nominal foot distance from the chassis centre [m]."""
SHIPPED_HIP_HEIGHT = 1.3
"""Nominal hip plane height above the mean foot height [m]."""


@dataclass(frozen=True)
class ReachLimits:
    """How far the feet of a nominal stance can be above / below each other [m].

    Attributes:
        rise: highest a foot may be above the mean foot height (> 0).
        drop: lowest a foot may be below the mean foot height (< 0).
        spread: largest height difference between any two feet, ``rise - drop``.
        climb: highest ledge the robot can climb, ``min(6/5 rise, -6/5 drop, spread)``.
        roll_height: highest bump a wheel rolls over, half the wheel radius.
        hip_height: chassis (hip plane) height above the mean foot height used.
        foot_radius: foot distance from the chassis centre used.
        extension_margin: slack kept short of full leg extension.
        source: ``"ik"`` (checked with the robot's closed-form IK) or ``"geometry"`` (closed
            form from the link lengths).
    """

    rise: float
    drop: float
    spread: float
    climb: float
    roll_height: float
    hip_height: float
    foot_radius: float
    extension_margin: float
    source: str


def reach_limits(
    robot: AthleteModel | None = None,
    hip_height: float | None = None,
    foot_radius: float | None = None,
    extension_margin: float = 0.05,
) -> ReachLimits:
    """Derive the feet's vertical reach in the nominal stance from the leg geometry.

    With the chassis level at ``H = hip_height`` above the mean foot height and a foot at
    ``R = foot_radius`` from the chassis centre, radially below its hip (the nominal hexagon),
    the ankle is ``rho = R - hip_radius - hip_offset`` (0.925 m) horizontally from the
    hip-pitch axis and ``a = ankle_to_ground`` (0.55 m) above the contact point. For a foot at
    height ``delta`` relative to the mean foot height:

    * drop: the ankle must be within ``L - m`` of the hip-pitch axis (``L = thigh + shin``,
      ``m = extension_margin``): ``(H - a - delta)^2 + rho^2 <= (L - m)^2``, so
      ``delta >= drop = H - a - sqrt((L - m)^2 - rho^2)`` (-1.19 m);
    * rise: a stance leg pushes down on its wheel, so its ankle must not rise above the
      hip-pitch axis: ``delta <= rise = H - a`` (+0.75 m). The bare kinematics would allow
      ~2.7 m, the leg reaching upward like an arm, which is no stance;
    * spread: any two feet differ by at most ``rise - drop`` (1.94 m);
    * climb: going up a ledge of height ``h``, the first foot on top with five below is
      ``5 h / 6`` above the mean and the last foot below with five on top ``5 h / 6`` below it,
      so ``h <= climb = min(6/5 rise, -6/5 drop, spread)`` (0.90 m);
    * roll_height: a wheel rolls over a bump up to half its radius (0.125 m).

    With a robot, the drop is confirmed with :meth:`~athlete_opt.robot.AthleteModel.
    leg_ik_batch` (joint limits included); if the IK stops short of the closed form, the IK
    value is used.

    Args:
        robot: the robot; None uses the shipped robot's link lengths.
        hip_height: hip plane above the mean foot height [m]; default the nominal 1.3 m.
        foot_radius: foot distance from the chassis centre [m]; default the nominal 2.5 m.
        extension_margin: slack short of full extension [m], >= 0.

    Returns:
        The :class:`ReachLimits`.

    Raises:
        InvalidInput: non-positive or non-finite arguments, or a stance the legs cannot reach
            at all.
    """
    if robot is not None:
        g = robot.leg
        leg = {
            "hip_radius": g.hip_radius,
            "hip_offset": g.hip_offset,
            "thigh": g.thigh,
            "shin": g.shin,
            "fork": g.fork,
            "wheel_radius": g.wheel_radius,
        }
        h_nom = robot.NOMINAL_HIP_HEIGHT
        r_nom = robot.NOMINAL_FOOT_RADIUS
    else:
        leg = dict(SHIPPED_LEG)
        h_nom, r_nom = SHIPPED_HIP_HEIGHT, SHIPPED_FOOT_RADIUS
    hh = positive(h_nom if hip_height is None else hip_height, "hip_height [m]")
    rf = positive(r_nom if foot_radius is None else foot_radius, "foot_radius [m]")
    margin = positive(extension_margin, "extension_margin [m]", allow_zero=True)
    a2g = leg["fork"] + leg["wheel_radius"]
    rho = rf - leg["hip_radius"] - leg["hip_offset"]
    reach = leg["thigh"] + leg["shin"] - margin
    if reach <= abs(rho):
        raise InvalidInput(
            f"foot_radius {rf:g} m is beyond the legs' reach ({reach + abs(rho):.3g} m from the "
            "centre); use a smaller foot_radius"
        )
    rise = hh - a2g
    drop = hh - a2g - math.sqrt(reach * reach - rho * rho)
    source = "geometry"
    if robot is not None:
        from athlete_opt.geometry import se3_from_pose2

        chassis = se3_from_pose2(Pose2(0.0, 0.0, 0.0), hh)
        zs = np.linspace(drop - 0.05, rise, 801)
        targets = np.column_stack([np.full_like(zs, rf), np.zeros_like(zs), zs])
        _, _, ok = robot.leg_ik_batch(0, chassis, targets, extension_margin=margin)
        if not ok.any():
            raise InvalidInput(
                f"no foot height is reachable at foot_radius {rf:g} m with the hips "
                f"{hh:g} m up; check the stance"
            )
        # lowest height of the reachable run that contains the nominal (mean) foot height
        nominal = int(np.argmin(np.abs(zs)))
        if ok[nominal]:
            k = nominal
            while k > 0 and ok[k - 1]:
                k -= 1
            if k > 0:  # refine between the last unreachable and the first reachable height
                fine = np.linspace(zs[k - 1], zs[k], 201)
                tf = np.column_stack([np.full_like(fine, rf), np.zeros_like(fine), fine])
                okf = robot.leg_ik_batch(0, chassis, tf, extension_margin=margin)[2]
                drop = max(drop, float(fine[int(np.argmax(okf))]))
            else:
                drop = max(drop, float(zs[0]))
        source = "ik"
    if rise <= 0.0:
        raise InvalidInput(
            f"hip_height {hh:g} m puts the ankles above the hips: the feet cannot rise; use "
            "a larger hip_height"
        )
    spread = rise - drop
    climb = min(1.2 * rise, -1.2 * drop, spread)
    return ReachLimits(
        rise=rise,
        drop=drop,
        spread=spread,
        climb=climb,
        roll_height=0.5 * leg["wheel_radius"],
        hip_height=hh,
        foot_radius=rf,
        extension_margin=margin,
        source=source,
    )


def positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """``value`` as a finite float ``> 0`` (``>= 0`` with ``allow_zero``).

    Raises:
        InvalidInput: not a number, not finite or out of range (the message names ``name``).
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InvalidInput(f"{name} must be {'>= 0' if allow_zero else '> 0'} and finite, got {v}")
    return v
