"""Swept route corridors: which route edges the robot's footprint fits through, at what price.

On fine terrain (camera maps, :data:`~athlete_opt.route.corridors.FINE_RESOLUTION` or finer) the
route planner prices each edge between two neighbouring cells by the ground the robot's footprint
covers on its way from one to the other, not by the two cells' whole-cell classes. Passability is a
property of the robot's free space, not of a straight line:

* **Free space.** ``F`` is the set of terrain samples where the footprint (radius ``R``) plus
  half the corridor margin fits: the distance from the sample's centre to the nearest
  obstacle sample's centre (the top of a rise a leg cannot climb) is at least
  ``R + margin / 2 - 0.15 res``. The tolerance sits in the digitization window measured on
  ridges at 0.1 m (random angles, offsets and thicknesses): the widest connection through a
  gap of width ``g`` keeps between ``g / 2 - 0.5 res`` (oblique faces: the 8-connected path
  zigzags about the gap's middle) and ``g / 2 + 0.7 res`` (faces along a diagonal of the
  samples) from the rock samples' centres, so at 0.1 m a gap of 6.1 m is free for the shipped
  robot (5.5 m wide plus its 0.5 m margin) and one of 5.8 m is not.
* **The cell's part of it.** Within the cell's window (the cell grown by half a cell on every
  side) ``F`` is labelled into 8-connected components (:func:`scipy.ndimage.label`); the
  component holding most of the cell's own samples is the cell's *representative* part ``F_c``
  (ties: the first in raster order). A route through the cell is a route through ``F_c``: a
  cell whose free samples fall into two parts with no connection nearby (a thin wall through
  it) is entered and left through the same part, so a route never slips through a wall by
  entering a cell on one side and leaving it on the other.
* **Straight corridors.** For lateral offsets ``s`` within half a cell, the footprint swept
  along the segment between the two cell centres shifted by ``s`` is passable when every point
  of it is in ``F`` and both ends lie in the cells' representative parts; its ``relief`` is the
  largest local rise within ``R`` of the line and its ``bowl`` the deepest footprint-scale
  depression along it. The offset with the cheapest price is kept; among those the one with
  the most room (up to a metre beyond the half width: the middle of a gap), then the smallest
  ``|s|``.
* **Bent corridors.** An edge no straight corridor crosses (a gap oblique to every edge
  direction, or one the cells' centres miss) is passable when the two cells' representative
  parts are connected in ``F`` within the union of the two cells' windows. Its price is that of
  the connection with the cheapest worst sample (a minimax path, found exactly by bisection over
  the window's sample prices, each step one labelling); its ``relief`` and ``bowl`` are the
  largest along that connection's path, and the path (shortened by line-of-sight pulls that
  stay in ``F`` at no worse price) is what the route polyline follows; its length over the
  cell centres' distance (``stretch``, >= 1) multiplies the edge's cost.
* **Edges to cells swept apart.** An edge priced by the cell rule (its two cells were never
  covered by one fine map together) never leaves or enters a swept cell through a side its
  representative part does not reach: the robot is somewhere in that part, so a wall or a
  gap too narrow for it along that side closes the side, while a cell whose centre the
  footprint does not fit (the mouth of a gap off the grid) stays open toward its free side.
  Between two cells swept apart, the two parts must also meet along the shared side (their
  extents along it overlap, within half a cell's quarter): a wall crossing the side between
  them closes it (:meth:`~athlete_opt.route.corridors.Corridors.cell_rule_closed`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from athlete_opt.route.bent import bent_corridor
from athlete_opt.route.corridors import HALF_DIRS, Corridors
from athlete_opt.route.free_space import cell_exits, cell_windows
from athlete_opt.route.layers import fine_layers
from athlete_opt.terrain import Terrain

__all__ = ["sweep_corridors"]

FloatArray = NDArray[np.float64]


def sweep_corridors(
    terrain: Terrain,
    origin: tuple[float, float],
    cell_size: float,
    shape: tuple[int, int],
    footprint: float,
    margin: float,
    obstacle: float,
    roll_slope: float,
    price: Any,
    cells: NDArray[np.bool_] | None = None,
    layers: dict[str, FloatArray] | None = None,
) -> Corridors:
    """Sweep the footprint along every edge whose two cells lie on ``terrain`` (see above).

    Args:
        terrain: the fine map (resolution a third of a cell or finer).
        origin, cell_size, shape: the route grid.
        footprint: the robot's footprint radius ``R`` [m].
        margin: lateral clearance kept beyond the footprint on either side, in total [m].
        obstacle: rise [m] a leg cannot climb.
        roll_slope: slope [rad] a wheel rolls up (not a rise).
        price: ``price(relief, bowl) -> cost multiplier`` (``inf`` for none), to rank offsets
            and connections.
        cells: only edges between these cells (None: all).
        layers: :func:`~athlete_opt.route.layers.fine_layers` of ``terrain`` if already computed.
    """
    if layers is None:
        layers = fine_layers(terrain, footprint, obstacle, math.tan(roll_slope))
    res = terrain.resolution
    tx0, ty0 = terrain.origin
    nrow, ncol = layers["clear"].shape
    rows, cols = shape
    out = Corridors.empty(shape)
    x0, x1, y0, y1 = terrain.bounds
    rr, cc = np.indices(shape)
    cx = origin[0] + cc * cell_size
    cy = origin[1] + rr * cell_size
    h = 0.5 * cell_size
    inside = (cx - h >= x0 - 0.5 * res) & (cx + h <= x1 + 0.5 * res)
    inside &= (cy - h >= y0 - 0.5 * res) & (cy + h <= y1 + 0.5 * res)
    if cells is not None:
        inside &= cells
    spacing = max(res, cell_size / 24.0)
    n_off = int(math.floor(h / spacing + 1e-9))
    offs = np.arange(-n_off, n_off + 1) * spacing
    offs = offs[np.argsort(np.abs(offs), kind="stable")]  # the smallest |s| wins ties
    half_width = footprint + 0.5 * margin
    need = half_width - 0.15 * res  # the digitization tolerance (module docstring)
    clear, relief, bowl = layers["clear"], layers["relief"], layers["bowl"]
    free = clear >= need
    win = cell_windows(free, terrain, origin, cell_size, inside)
    rep = win.rep
    out.exits[inside], out.spans[inside] = cell_exits(win, inside, terrain, need)
    bent: list[tuple[int, int, int, int, int]] = []
    for k, (dr, dc) in enumerate(HALF_DIRS):
        r2, c2 = rr + dr, cc + dc
        ok = inside & (r2 >= 0) & (r2 < rows) & (c2 >= 0) & (c2 < cols)
        ok[ok] &= inside[r2[ok], c2[ok]]
        er, ec = np.nonzero(ok)
        if er.size == 0:
            continue
        out.known[er, ec, k] = True
        length = cell_size * math.hypot(dr, dc)
        n_t = max(2, int(math.ceil(length / spacing)) + 1)
        t = np.linspace(0.0, 1.0, n_t)
        ux, uy = dc / math.hypot(dr, dc), dr / math.hypot(dr, dc)
        nx, ny = -uy, ux  # left normal
        for a in range(0, er.size, 256):
            sl = slice(a, min(er.size, a + 256))
            ax = cx[er[sl], ec[sl]][:, None, None]
            ay = cy[er[sl], ec[sl]][:, None, None]
            px = ax + t[None, None, :] * (dc * cell_size) + offs[None, :, None] * nx
            py = ay + t[None, None, :] * (dr * cell_size) + offs[None, :, None] * ny
            ic = np.clip(np.rint((px - tx0) / res).astype(np.intp), 0, ncol - 1)
            ir = np.clip(np.rint((py - ty0) / res).astype(np.intp), 0, nrow - 1)
            room = clear[ir, ic].min(axis=2)
            # in free space all along, from one cell's representative part to the other's
            blocked = (room < need) | ~(rep[ir[..., 0], ic[..., 0]] & rep[ir[..., -1], ic[..., -1]])
            rel = np.where(blocked, np.inf, relief[ir, ic].max(axis=2))
            bw = bowl[ir, ic].max(axis=2)
            mult = np.where(blocked, np.inf, price(rel, bw))
            # the cheapest offsets, then the most room (up to a metre beyond the half width:
            # the middle of a gap, not its side), then the first: the smallest |s|
            cheapest = mult <= mult.min(axis=1, keepdims=True) * (1.0 + 1e-9)
            room = np.where(cheapest, np.minimum(room, half_width + 1.0), -np.inf)
            best = np.argmax(room, axis=1)
            idx = np.arange(best.size)
            out.relief[er[sl], ec[sl], k] = rel[idx, best]
            out.bowl[er[sl], ec[sl], k] = np.where(np.isfinite(rel[idx, best]), bw[idx, best], 0.0)
            out.offset[er[sl], ec[sl], k] = offs[best]
        # no straight corridor between two cells with free parts: look for a bent one
        closed = ok & ~np.isfinite(out.relief[..., k]) & win.has
        closed[closed] &= win.has[r2[closed], c2[closed]]
        bent.extend(
            (int(i), int(j), k, int(i) + dr, int(j) + dc)
            for i, j in zip(*np.nonzero(closed), strict=True)
        )
    if bent:
        cost = np.where(free, price(relief, bowl), np.inf)
        for r, c, k, r2_, c2_ in bent:
            got = bent_corridor(r, c, r2_, c2_, win, free, cost)
            if got is None:
                continue
            pr, pc, keep = got
            out.relief[r, c, k] = float(relief[pr, pc].max())
            out.bowl[r, c, k] = float(bowl[pr, pc].max())
            line = np.stack([tx0 + pc[keep] * res, ty0 + pr[keep] * res], axis=1)
            out.paths[(r, c, k)] = line
            run = float(np.hypot(*np.diff(line, axis=0).T).sum())
            out.stretch[r, c, k] = max(1.0, run / (cell_size * math.hypot(*HALF_DIRS[k])))
    return out
