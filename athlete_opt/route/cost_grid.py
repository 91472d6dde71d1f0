"""The route's cost grid and edge costs of an objective, and the edges priced by their corridor.

Per cell ``(rows, cols)`` the cost per metre of the objective (``"time"`` [s/m], ``"distance"``
[-], ``"energy"`` [kJ/m]; ``inf`` = impassable) by the formulas of
:mod:`athlete_opt.route.cost_model`; per directed edge ``(rows, cols, 8)`` (the order of
:data:`athlete_opt.search.NEIGHBOURS`) its cost in the objective's units: the cell rule
``|c_a - c_b| (cost[a] + cost[b]) / 2``, or on fine terrain the footprint's swept corridor
(``length x mean roll cost of the two cells x the corridor's multiplier x its stretch``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from athlete_opt.errors import InvalidInput
from athlete_opt.route.classes import CellClass, corridor_classed
from athlete_opt.route.corridors import Corridors, directed
from athlete_opt.route.cost_model import RouteCostModel, RouteThresholds, corridor_multipliers
from athlete_opt.search import NEIGHBOURS, GridGraph, at_neighbours, cell_edges

__all__ = ["objective_grid", "swept_edges", "with_reward"]

FloatArray = NDArray[np.float64]


def objective_grid(
    objective: str,
    f: dict[str, FloatArray],
    cls: NDArray[np.int8],
    t: RouteThresholds,
    m: RouteCostModel,
    corr: Corridors | None,
    cell_size: float,
) -> tuple[FloatArray, FloatArray]:
    """Cost grid ``(rows, cols)`` and directed edge costs ``(rows, cols, 8)`` of ``objective``.

    ``f``: the cell features; ``cls``: the cell classes; ``corr``: the swept corridors (None:
    the cell rule everywhere); ``cell_size`` [m]. Both arrays are read-only.
    """
    slope = np.where(np.isfinite(f["slope"]), f["slope"], 0.0)
    relief = np.where(np.isfinite(f["relief"]), f["relief"], 0.0)
    tan = np.tan(slope)
    step_mult = m.step_factor * (
        1.0 + np.clip((relief - t.roll_height) / (t.step_height - t.roll_height), 0.0, 1.0)
    )
    slip = np.where(f["slippery_fraction"] > 0.5, m.slippery_factor, 1.0)
    if objective == "time":
        base = (1.0 + m.slope_time_factor * tan) / t.roll_speed
        unknown_cost = {"step": m.step_factor, "roll": 1.0}.get(m.unknown, math.inf)
        unknown_cost /= t.roll_speed
    elif objective == "energy":
        base = t.mass * m.gravity * (m.rolling_resistance + tan) / 1000.0
        e0 = t.mass * m.gravity * m.rolling_resistance / 1000.0
        unknown_cost = {"step": m.step_factor * e0, "roll": e0}.get(m.unknown, math.inf)
    else:  # distance
        base = np.ones_like(slope)
        unknown_cost = 1.0 if m.unknown in ("step", "roll") else math.inf
        step_mult = np.ones_like(slope)
        slip = np.ones_like(slope)
    roll_cost = base * slip
    cost = np.where(cls == CellClass.STEP, roll_cost * step_mult, roll_cost)
    cost = np.where(cls == CellClass.IMPASSABLE, math.inf, cost)
    cost = np.where(cls == CellClass.UNKNOWN, unknown_cost, cost)
    corridor = None
    if corr is not None and corr.known.any():
        mult, known = corridor_multipliers(corr, t, m)
        with np.errstate(invalid="ignore"):
            slope_step = np.where(f["slope"] > t.roll_slope, m.step_factor, 1.0)
            steep = (f["slope"] > t.max_slope) | (np.tan(slope) > f["min_friction"])
        if objective == "distance":
            mult = np.where(np.isfinite(mult), 1.0, math.inf)
            slope_step = np.ones_like(slope_step)
        unknown = cls == CellClass.UNKNOWN
        best = np.where(known, mult, np.inf).min(axis=2)
        has = corridor_classed(known, best) & ~unknown
        cell_mult = np.maximum(best, slope_step)
        cost = np.where(has & (cls != CellClass.IMPASSABLE), roll_cost * cell_mult, cost)
        corridor = (mult, known, np.where(steep, math.inf, roll_cost), slope_step, unknown)
    cost = np.ascontiguousarray(cost, dtype=float)
    cost.flags.writeable = False
    edges = cell_edges(cost, cell_size)
    if corridor is not None:
        mult, known, b, sm, unknown = corridor
        nb_b = at_neighbours(b, math.inf)
        nb_sm = at_neighbours(sm, 1.0)
        nb_unknown = at_neighbours(unknown, True)
        lengths = np.array([d for _, _, d in NEIGHBOURS]) * cell_size
        with np.errstate(invalid="ignore"):
            e = lengths * 0.5 * (b[..., None] + nb_b)
            e = e * np.maximum(mult, 0.5 * (sm[..., None] + nb_sm))
            e = e * directed(corr.stretch, 1.0)  # a bent corridor's length
        use = known & ~unknown[..., None] & ~nb_unknown
        edges = np.where(use, e, edges)
        # the cell rule: the robot leaves and enters a swept cell within its free part
        shut = corr.cell_rule_closed(0.125 * cell_size)
        edges = np.where(~use & shut, math.inf, edges)
    edges.flags.writeable = False
    return cost, edges


def with_reward(
    base: GridGraph, reward: ArrayLike, cell_size: float, corr: Corridors | None
) -> GridGraph:
    """``base`` less a per-cell ``reward`` (objective units per metre, >= 0), clipped at 0.

    Impassable cells and edges stay ``inf``. A swept edge (``corr`` knows some) loses the mean
    reward of its two cells per metre; elsewhere the cell rule prices the rewarded cells.

    Raises:
        InvalidInput: ``reward`` is not an array of numbers of the grid's shape, finite and >= 0.
    """
    try:
        r = np.asarray(reward, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput("reward must be an array of numbers") from None
    if r.shape != base.cost.shape:
        raise InvalidInput(
            f"reward must have the cost grid's shape {base.cost.shape} (rows = y, cols = x),"
            f" got {r.shape}"
        )
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise InvalidInput("reward must be finite and >= 0 in every cell")
    cost = np.where(np.isfinite(base.cost), np.maximum(base.cost - r, 0.0), math.inf)
    cost.flags.writeable = False
    if corr is None or not corr.known.any():
        return GridGraph(cost, cell_size)  # the cell rule on the rewarded cells
    # a swept edge loses the mean reward of its two cells per metre, never below zero
    lengths = np.array([d for _, _, d in NEIGHBOURS]) * cell_size
    rr = lengths * 0.5 * (r[..., None] + at_neighbours(r, 0.0))
    edges = np.where(np.isfinite(base.edges), np.maximum(base.edges - rr, 0.0), math.inf)
    return GridGraph(cost, cell_size, edges)


def swept_edges(corr: Corridors | None, cls: NDArray[np.int8]) -> NDArray[np.bool_]:
    """Directed edges ``(rows, cols, 8)`` priced by their swept corridor (not the cell rule).

    The same edges as :func:`objective_grid` prices by the corridor: known, between two
    cells that are not UNKNOWN.
    """
    if corr is None or not corr.known.any():
        return np.zeros((*cls.shape, 8), dtype=bool)
    unknown = cls == CellClass.UNKNOWN
    known = directed(corr.known, False)
    return known & ~unknown[..., None] & ~at_neighbours(unknown, True)
