"""Support polygon and static stability margin of a stance.

The support polygon is the convex hull of the feet in contact projected on the horizontal
plane; the stability margin is the signed distance from the CoM's projection to its boundary
(> 0 inside). Under gravity alone (no contact moments) a stance can only be in static
equilibrium if the margin is >= 0; friction and joint torques are checked separately by
:func:`athlete_opt.stability.contact_forces`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from athlete_opt.errors import InvalidInput
from athlete_opt.geometry import convex_hull, hull_signed_distance

if TYPE_CHECKING:
    from athlete_opt.stance import Stance

__all__ = ["hull_margin", "support_margin", "support_polygon"]


def support_polygon(stance: Stance) -> np.ndarray:
    """Convex hull ``(m, 2)`` (world xy [m], counter-clockwise) of the feet in contact.

    Fewer than three feet in contact (or collinear feet) give a degenerate hull with
    ``m < 3`` rows: the segment or point they span (``(0, 2)`` with no contact).
    """
    return convex_hull(stance.feet[stance.contacts, :2])


def hull_margin(points: np.ndarray, point: np.ndarray) -> float:
    """Signed distance [m] from ``point`` (its xy) to the boundary of ``hull(points)`` (xy).

    Positive inside (distance to the nearest edge), negative outside (minus the distance to the
    hull); ``-inf`` for no points.

    Raises:
        InvalidInput: ``points`` is not ``(n, 2)`` / ``(n, 3)`` or ``point`` not finite.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise InvalidInput(f"points must have shape (n, 2) or (n, 3), got {p.shape}")
    c = np.asarray(point, dtype=float).ravel()
    if c.size < 2 or not np.all(np.isfinite(c[:2])):
        raise InvalidInput(f"point must be a finite (2,) or (3,) array, got {c}")
    if p.shape[0] == 0:
        return -np.inf
    return hull_signed_distance(p[:, :2], c[:2])


def support_margin(stance: Stance, com: np.ndarray | None = None) -> float:
    r"""Static stability margin [m] of ``stance``.

    .. math::  m = \operatorname{sd}\big(\Pi_{xy}\,c,\ \operatorname{hull}\{\Pi_{xy}
       p_i : i \text{ in contact}\}\big)

    the signed distance from the horizontal projection of the CoM ``c`` to the boundary of the
    support polygon: the distance to the nearest edge inside (> 0), minus the distance to the
    polygon outside (< 0). With fewer than three feet in contact the polygon is degenerate and
    the margin is <= 0 (``-inf`` with no contact).

    Args:
        stance: the stance (its contact flags choose the feet).
        com: CoM to use instead of ``stance.com`` (``(2,)`` or ``(3,)``, world [m]).

    Raises:
        InvalidInput: ``com`` is not a finite 2- or 3-vector.
    """
    if com is None:  # the stance's own CoM: finite (3,) by construction
        return stance.cached("support_margin", lambda: _own_margin(stance))
    c = np.asarray(com, dtype=float).ravel()
    if c.shape not in ((2,), (3,)) or not np.all(np.isfinite(c)):
        raise InvalidInput(f"com must be a finite (2,) or (3,) array, got {np.shape(com)}")
    return hull_margin(stance.feet[stance.contacts], c)


def _own_margin(stance: Stance) -> float:
    """:func:`support_margin` of ``stance`` at its own CoM (computed)."""
    feet = stance.feet[stance.contacts]
    if feet.shape[0] == 0:
        return -np.inf
    return hull_signed_distance(feet[:, :2], stance.com.tolist())
