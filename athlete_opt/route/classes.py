"""Route cell classes: roll, step, impassable or unknown, from the cell features or the corridors.

A cell's class comes from its features (:mod:`athlete_opt.route.cells`) and the thresholds
(:mod:`athlete_opt.route.cost_model`): rollable, steppable or impassable by its slope, relief
and friction, unknown when too few of its samples are known. On fine terrain a cell is what
its best swept corridor is (:mod:`athlete_opt.route.sweep`): a piece of a ridge in a cell does
not close it when the robot's width fits past it. Arrays are ``(rows, cols)`` over the route
grid (rows = y).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from athlete_opt.route.corridors import Corridors
from athlete_opt.route.cost_model import RouteCostModel, RouteThresholds, corridor_multipliers
from athlete_opt.search import NEIGHBOURS

__all__ = ["CellClass", "classify", "classify_cells", "corridor_classed", "pad_of"]

FloatArray = NDArray[np.float64]


class CellClass(IntEnum):
    """Traversability class of a route cell."""

    ROLL = 0  # the wheels roll across it
    STEP = 1  # some legs will have to step
    IMPASSABLE = 2  # too steep, too rough, or rises too high to climb
    UNKNOWN = 3  # not enough elevation data (priced by RouteCostModel.unknown)


def pad_of(dr: int, dc: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """Padding that places the cells with an in-grid neighbour at ``(dr, dc)`` in the grid."""
    return ((max(0, -dr), max(0, dr)), (max(0, -dc), max(0, dc)))


def classify_cells(
    f: dict[str, FloatArray], t: RouteThresholds, model: RouteCostModel
) -> NDArray[np.int8]:
    """Per-cell :class:`CellClass` codes from the cell features ``f`` alone."""
    slope, relief = f["slope"], f["relief"]
    unknown = (f["known_fraction"] < model.min_known) | ~f["plane_valid"]
    with np.errstate(invalid="ignore"):
        imp = (slope > t.max_slope) | (relief > t.step_height - model.step_margin)
        imp |= np.tan(np.where(np.isfinite(slope), slope, 0.0)) > f["min_friction"]
        step = (relief > t.roll_height) | (slope > t.roll_slope)
    cls = np.full(slope.shape, CellClass.ROLL, dtype=np.int8)
    cls[step] = CellClass.STEP
    cls[imp] = CellClass.IMPASSABLE
    cls[unknown] = CellClass.UNKNOWN
    return cls


def corridor_classed(known: NDArray[np.bool_], best: FloatArray) -> NDArray[np.bool_]:
    """Cells classed and priced by their best swept corridor rather than their features.

    A cell with a swept corridor, unless every corridor swept so far is blocked while some
    of its edges are not swept yet (the camera map ended inside the neighbour): those
    edges are unknown, not blocked, so such a cell keeps its features' class and price.
    """
    rows, cols = known.shape[:2]
    in_grid = np.stack(
        [
            np.pad(np.ones((rows - abs(dr), cols - abs(dc)), dtype=bool), pad_of(dr, dc))
            for dr, dc, _ in NEIGHBOURS
        ],
        axis=2,
    )
    partial = (known != in_grid).any(axis=2)
    return known.any(axis=2) & ~(partial & ~np.isfinite(best))


def classify(
    features: dict[str, FloatArray],
    t: RouteThresholds,
    model: RouteCostModel,
    corr: Corridors | None,
) -> NDArray[np.int8]:
    """Per-cell :class:`CellClass` codes: by the best swept corridor where there is one.

    ``corr``: the planner's swept corridors (None: none; the features decide).
    """
    cls = classify_cells(features, t, model)
    if corr is None or not corr.known.any():
        return cls
    # on fine terrain a cell is what its best swept corridor is: a piece of a ridge in a
    # cell does not close it when the robot's width fits past it
    mult, known = corridor_multipliers(corr, t, model)
    slope = features["slope"]
    with np.errstate(invalid="ignore"):
        steep = (slope > t.max_slope) | (
            np.tan(np.where(np.isfinite(slope), slope, 0.0)) > features["min_friction"]
        )
        best = np.where(known, mult, np.inf).min(axis=2)
        step = (best > 1.0) | (slope > t.roll_slope)
    has = corridor_classed(known, best) & (cls != CellClass.UNKNOWN)
    new = np.where(step, CellClass.STEP, CellClass.ROLL).astype(np.int8)
    new[~np.isfinite(best) | steep] = CellClass.IMPASSABLE
    return np.where(has, new, cls).astype(np.int8)
