"""The route polyline: from the route's cells to world points [m] along their swept corridors."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from athlete_opt.route.corridors import DIR_OF, HALF_DIRS, Corridors

__all__ = ["corridor_points"]

FloatArray = NDArray[np.float64]


def corridor_points(
    corr: Corridors | None,
    cells: list[tuple[int, int]],
    centres: FloatArray,
    start: FloatArray,
    goal: FloatArray,
    cell_size: float,
) -> FloatArray:
    """The route polyline ``(n, 2)`` [m]: each edge along its own swept corridor.

    A straight corridor offset from the cell centres' line (a gap off the grid) runs along its
    centre line, the line the footprint was swept along; a bent corridor along its pulled path
    through the free space. Two consecutive straight corridors meet where their centre lines cross,
    if that is inside their shared cell, else halfway between their ends there; a bent corridor is
    joined to its neighbours end to end (:func:`~athlete_opt.route.clearance.keep_clear` then keeps
    the joints off obstacles). Without corridors the points are the cell centres. The first and last
    points are ``start`` and ``goal``.

    Args:
        corr: the planner's corridors (None: none).
        cells: the route's cells ``(row, col)``, 8-neighbours in order.
        centres: their centres ``(n, 2)`` [m].
        start, goal: the route's end points [m].
        cell_size: the route cell side [m].
    """
    if len(cells) < 2:
        return np.stack([start, goal])
    lines: list[FloatArray | None] = []  # bent paths, oriented along the route
    shifts = np.zeros((len(cells) - 1, 2))
    for i, ((r0, c0), (r1, c1)) in enumerate(zip(cells[:-1], cells[1:], strict=True)):
        lines.append(None)
        if corr is None:
            continue
        dr, dc = r1 - r0, c1 - c0
        k = DIR_OF[(dr, dc)]
        hr, hc = HALF_DIRS[k]
        forward = (dr, dc) == (hr, hc)
        r, cc = (r0, c0) if forward else (r1, c1)
        if not corr.known[r, cc, k]:
            continue
        path = corr.paths.get((r, cc, k))
        if path is not None:
            lines[-1] = path if forward else path[::-1]
            continue
        norm = math.hypot(hr, hc)
        shifts[i] = np.array([-hr / norm, hc / norm]) * float(corr.offset[r, cc, k])
    pts = [start]
    h = 0.5 * cell_size
    for i in range(1, len(cells)):
        before, after = lines[i - 1], lines[i] if i < len(cells) - 1 else None
        if before is not None:  # the bent corridor's inner points (its ends are joints)
            pts.extend(before[1:-1])
        if i == len(cells) - 1:
            break
        centre = centres[i]
        if before is not None or after is not None:
            end = before[-1] if before is not None else centre + shifts[i - 1]
            begin = after[0] if after is not None else centre + shifts[i]
            pts.append(end)
            if not np.allclose(begin, end):
                pts.append(begin)
            continue
        end, begin = centre + shifts[i - 1], centre + shifts[i]
        u, w = centre - centres[i - 1], centres[i + 1] - centre
        cross = float(u[0] * w[1] - u[1] * w[0])
        joint = 0.5 * (end + begin)
        if abs(cross) > 1e-9:
            d = begin - end
            x = end + u * float(d[0] * w[1] - d[1] * w[0]) / cross
            if np.abs(x - centre).max() <= h:
                joint = x
        pts.append(joint)
    pts.append(goal)
    return np.array(pts, dtype=float)
