"""Per-sample layers of a fine (camera) terrain: local rises, obstacles, footprint relief, bowls.

What the swept corridors (:mod:`athlete_opt.route.sweep`) and the clearance layer
(:mod:`athlete_opt.route.clearance`) read from a fine map, one value per terrain sample (rows
= y, cols = x, the terrain's own grid): heights and distances in metres.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from athlete_opt.route.corridors import EIGHT
from athlete_opt.terrain import Terrain

__all__ = ["fine_layers"]

FloatArray = NDArray[np.float64]

_RISE_RADIUS = 0.5
"""Half-side [m] of the window over which a terrain sample's local rise is measured (about a
wheel diameter: what one step of a leg has to climb)."""


def fine_layers(
    terrain: Terrain, footprint: float, obstacle: float, roll_tan: float
) -> dict[str, FloatArray]:
    """Per terrain sample: distance to the nearest obstacle, footprint relief and bowl depth.

    * ``rise``: the largest ``|z_q - z_p| - (|q - p| - res) tan(roll_slope)`` over the samples
      ``q`` within ``_RISE_RADIUS`` of ``p`` along the 8 grid directions (a slope rises about
      nothing, a ledge its height);
    * ``obstacle``: the top of a rise a leg cannot climb, ``z_p - z_q - (|q - p| - res)
      tan(roll_slope) > obstacle`` for such a ``q`` (the climb limit less the step margin): the
      rock itself, not the ground at its foot; ``clear`` is the distance [m] from each sample's
      centre to the nearest obstacle sample's centre (inf without any); the layer
      ``obstacle`` holds the obstacles' outline (their samples with a neighbour that is not
      one), which is as near to any point outside as the whole obstacle and, unlike it, gives
      a point inside a thick rock a direction out (:func:`~athlete_opt.route.clearance.keep_clear`);
    * ``relief``: the largest ``rise`` within ``footprint`` (square window);
    * ``bowl`` [m]: the mean height over the square of side ``4 footprint`` minus that over
      the square of side ``2 footprint`` around the sample: exactly 0 on any plane (the linear
      terms cancel in centred windows), ``D R^2 / (2 r^2)`` at the bottom of a paraboloid bowl
      of depth ``D`` and radius ``r >= R``, negative on a rock. A bowl is ground the footprint
      sits in (all six feet work to get out), a rock is ground one foot steps over.
    """
    from scipy.ndimage import (
        binary_erosion,
        distance_transform_edt,
        maximum_filter,
        uniform_filter,
    )

    z = np.asarray(terrain.elevation, dtype=float)
    known = np.isfinite(z)
    res = terrain.resolution
    # rise: the largest height difference to a sample within the window, less what a wheel
    # rolls up over that distance (a slope is not a rise; a ledge or a rock is)
    n = max(1, int(round(_RISE_RADIUS / res)))
    zn = np.where(known, z, np.nan)
    rows, cols = z.shape
    top = np.zeros(z.shape)  # how far the sample stands above one within the window
    low = np.zeros(z.shape)  # how far it stands below one
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        for q in range(1, n + 1):
            sr, sc = q * dr, q * dc
            if sr >= rows or abs(sc) >= cols:
                continue
            # the pairs (p, p + q (dr, dc)) as two overlapping views
            pr, qr = slice(0, rows - sr), slice(sr, rows)
            pc, qc = (
                (slice(0, cols - sc), slice(sc, cols))
                if sc >= 0
                else (
                    slice(-sc, cols),
                    slice(0, cols + sc),
                )
            )
            # (the first sample spacing is the face of a ledge on the grid, not a slope)
            allow = (q - 1) * res * math.hypot(dr, dc) * roll_tan
            e = zn[pr, pc] - zn[qr, qc]
            up, down = e - allow, -e - allow
            np.fmax(top[pr, pc], up, out=top[pr, pc])
            np.fmax(low[pr, pc], down, out=low[pr, pc])
            np.fmax(top[qr, qc], down, out=top[qr, qc])
            np.fmax(low[qr, qc], up, out=low[qr, qc])
    rise = np.maximum(top, low)
    obst = top > obstacle
    clear = distance_transform_edt(~obst) * res if obst.any() else np.full(z.shape, np.inf)
    # the obstacles' outline: the same distances from outside, and a direction from inside
    outline = obst & ~binary_erosion(obst, structure=EIGHT, border_value=1)
    kf = max(1, 2 * int(round(footprint / res)) + 1)
    relief = maximum_filter(rise, size=kf, mode="nearest")
    w = known.astype(float)
    zf = np.where(known, z, 0.0)

    def box_mean(size: int) -> FloatArray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return uniform_filter(zf, size, mode="nearest") / uniform_filter(
                w, size, mode="nearest"
            )

    with np.errstate(invalid="ignore"):
        bowl = np.nan_to_num(box_mean(2 * kf - 1) - box_mean(kf), nan=0.0)
    return {"clear": clear, "relief": relief, "bowl": bowl, "obstacle": outline, "known": known}
