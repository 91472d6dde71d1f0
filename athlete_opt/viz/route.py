"""Route figures: the cost grid (log colour scale, impassable cells black) and the route on it."""

from __future__ import annotations

from typing import Any

import numpy as np

from athlete_opt.route import RoutePlan, RoutePlanner
from athlete_opt.viz._common import axes

__all__ = ["plot_cost_grid", "plot_route", "plot_route_history"]


def _grid_image(
    ax: Any, cost: np.ndarray, origin: tuple[float, float], cell: float, colorbar: bool, label: str
) -> None:
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    finite = np.isfinite(cost)
    pos = cost[finite & (cost > 0)]
    lo = float(pos.min()) if pos.size else 1.0
    hi = float(pos.max()) if pos.size else 1.0
    if hi <= lo:
        hi = lo * 1.01
    base = plt.get_cmap("viridis")
    cmap = base.with_extremes(bad="black", under=base(0.0))
    img = np.ma.masked_invalid(np.where(finite, np.maximum(cost, lo), np.nan))
    rows, cols = cost.shape
    extent = (
        origin[0] - 0.5 * cell,
        origin[0] + (cols - 0.5) * cell,
        origin[1] - 0.5 * cell,
        origin[1] + (rows - 0.5) * cell,
    )
    im = ax.imshow(
        img,
        origin="lower",
        extent=extent,
        cmap=cmap,
        norm=LogNorm(vmin=lo, vmax=hi),
        interpolation="nearest",
    )
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label=label, shrink=0.8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")


_UNITS = {"time": "s/m", "distance": "m/m", "energy": "kJ/m"}


def plot_cost_grid(
    planner: RoutePlanner, objective: str = "time", ax: Any = None, colorbar: bool = True
) -> Any:
    """Draw a planner's cost grid for ``objective`` (log scale; impassable cells black).

    Returns:
        The matplotlib Axes.
    """
    ax = axes(ax)
    cost = planner.cost_grid_for(objective)
    _grid_image(
        ax,
        cost,
        planner.origin,
        planner.cell_size,
        colorbar,
        f"{objective} cost [{_UNITS[objective]}]",
    )
    ax.set_title(f"route cost grid ({objective}), {planner.cell_size:g} m cells")
    return ax


def plot_route(
    plan: RoutePlan,
    planner: RoutePlanner | None = None,
    ax: Any = None,
    colorbar: bool = True,
    show_cells: bool = False,
) -> Any:
    """Draw a route over the cost grid it was planned on.

    The polyline ``plan.xy`` (white), the start (green circle), the goal (red star) and the
    waypoints (orange squares) are drawn over the plan's cost grid; with ``show_cells`` the
    route's cell centres are marked too. ``planner`` is only used for the colour-bar label when
    given.

    Returns:
        The matplotlib Axes.
    """
    ax = axes(ax)
    cost = plan.cost_grid
    if cost.size:
        _grid_image(
            ax,
            cost,
            plan.origin,
            plan.cell_size,
            colorbar,
            f"{plan.objective} cost [{_UNITS.get(plan.objective, '-')}]",
        )
    if len(plan.xy):
        ax.plot(plan.xy[:, 0], plan.xy[:, 1], "-", color="white", lw=2.0, label="route")
        if show_cells:
            ax.plot(plan.xy[:, 0], plan.xy[:, 1], ".", color="white", ms=3)
    ax.plot(*plan.start_xy, "o", color="limegreen", mec="k", ms=9, label="start")
    ax.plot(*plan.goal_xy, "*", color="red", mec="k", ms=13, label="goal")
    if len(plan.waypoints):
        ax.plot(
            plan.waypoints[:, 0],
            plan.waypoints[:, 1],
            "s",
            color="orange",
            mec="k",
            ms=8,
            label="waypoints",
        )
        for i, w in enumerate(plan.waypoints):
            ax.annotate(str(i), w, xytext=(4, 4), textcoords="offset points", color="orange")
    cost_txt = f"cost {plan.cost:.4g}" if np.isfinite(plan.cost) else plan.status.value
    ax.set_title(f"route ({plan.objective}): {cost_txt}, {plan.nodes_expanded} nodes")
    ax.legend(loc="best", fontsize=8)
    del planner
    return ax


def _cell_outline(mask: np.ndarray, origin: tuple[float, float], cell: float) -> np.ndarray:
    """Segments ``(k, 2, 2)`` [m] along the cell edges between ``mask`` and not-``mask``.

    Cell ``(row, col)`` is the square of side ``cell`` centred at ``origin + (col, row) * cell``;
    the map's border counts as outside.
    """
    m = np.pad(np.asarray(mask, dtype=bool), 1)
    x0, y0 = origin[0] - 0.5 * cell, origin[1] - 0.5 * cell
    segs = []
    # vertical edges: between columns c-1 and c (padded indices), rows r
    r, c = np.nonzero(m[1:-1, 1:] != m[1:-1, :-1])
    x = x0 + c * cell
    segs.append(
        np.stack([np.stack([x, y0 + r * cell], -1), np.stack([x, y0 + (r + 1) * cell], -1)], 1)
    )
    # horizontal edges: between rows r-1 and r, columns c
    r, c = np.nonzero(m[1:, 1:-1] != m[:-1, 1:-1])
    y = y0 + r * cell
    segs.append(
        np.stack([np.stack([x0 + c * cell, y], -1), np.stack([x0 + (c + 1) * cell, y], -1)], 1)
    )
    return np.concatenate(segs).reshape(-1, 2, 2)


def plot_route_history(
    planner: RoutePlanner,
    routes: Any,
    executed: Any = None,
    ax: Any = None,
    colorbar: bool = True,
) -> Any:
    """Draw the routes of a run over its camera-refined route map.

    ``planner`` is the refined planner (``Executive.route_map``): its time cost grid, with the
    cells the cameras replaced tinted and outlined in cyan (cell edges, not a contour). ``routes``
    are ``(n, 2)`` polylines [m] in the order they were planned: the first (the satellite's)
    dashed white, the last a wide green band, the ones between thin white. ``executed`` is the
    ``(m, 2)`` chassis path [m], a thin red line drawn on top of the green band so both show.

    Returns:
        The matplotlib Axes (the title counts the camera cells and the routes).
    """
    from matplotlib.collections import LineCollection

    ax = axes(ax, figsize=(10, 5))
    plot_cost_grid(planner, ax=ax, colorbar=colorbar)
    mask = np.asarray(planner.observed_mask, dtype=bool)
    cs = planner.cell_size
    n_obs = int(mask.sum())
    if n_obs:
        rows, cols = mask.shape
        ox, oy = planner.origin
        tint = np.zeros((rows, cols, 4))
        tint[mask] = (0.0, 1.0, 1.0, 0.35)
        ax.imshow(
            tint,
            origin="lower",
            extent=(ox - 0.5 * cs, ox + (cols - 0.5) * cs, oy - 0.5 * cs, oy + (rows - 0.5) * cs),
            interpolation="nearest",
            zorder=2,
        )
        outline = LineCollection(
            _cell_outline(mask, planner.origin, cs), colors="cyan", linewidths=1.2, zorder=3
        )
        outline.set_label("camera cells")
        ax.add_collection(outline)
    routes = [np.asarray(r, dtype=float).reshape(-1, 2) for r in routes]
    for k, xy in enumerate(routes):
        if k == len(routes) - 1:
            style: dict[str, Any] = {"color": "lime", "lw": 5.0, "alpha": 0.8, "zorder": 4}
            style["label"] = "last route" if len(routes) > 1 else "route"
            style["solid_capstyle"] = "round"
        elif k == 0:
            style = {"color": "white", "lw": 1.5, "ls": "--", "label": "first route", "zorder": 4}
        else:
            style = {"color": "white", "lw": 0.6, "alpha": 0.7, "zorder": 4}
        ax.plot(xy[:, 0], xy[:, 1], **style)
    if executed is not None and len(executed):
        e = np.asarray(executed, dtype=float).reshape(-1, 2)
        ax.plot(e[:, 0], e[:, 1], "-", color="red", lw=1.2, label="chassis (executed)", zorder=5)
    cells = f"{n_obs} cell{'s' if n_obs != 1 else ''} from the cameras (cyan)"
    ax.set_title(f"route map: {cells}, {len(routes)} route{'s' if len(routes) != 1 else ''}")
    ax.legend(loc="upper left", fontsize=7)
    return ax
