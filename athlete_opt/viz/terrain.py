"""Terrain figures: shaded relief with contours, unknown cells hatched."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import LightSource

from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import axes


def plot_terrain(
    terrain: Terrain,
    ax: Any = None,
    contours: int | None = 12,
    colorbar: bool = True,
    cmap: str = "terrain",
) -> Any:
    """Draw ``terrain`` from above: hill-shaded elevation [m] with contour lines.

    Unknown (NaN) cells are drawn grey. Axes are world x, y [m] with equal scale.

    Returns:
        The matplotlib Axes.
    """
    ax = axes(ax)
    z = np.asarray(terrain.elevation, dtype=float)
    xmin, xmax, ymin, ymax = terrain.bounds
    h = terrain.resolution / 2
    extent = (xmin - h, xmax + h, ymin - h, ymax + h)
    known = np.isfinite(z)
    zf = np.where(known, z, np.nanmin(z) if known.any() else 0.0)
    lo, hi = float(zf.min()), float(zf.max())
    if hi - lo < 1e-9:
        hi = lo + 1.0
    ls = LightSource(azdeg=315, altdeg=45)
    import matplotlib.pyplot as plt

    # the colour scale starts below the lowest point so that low ground is not drawn black
    vmin = lo - 0.35 * (hi - lo)
    rgb = ls.shade(
        zf,
        cmap=plt.get_cmap(cmap),
        vert_exag=1.0,
        dx=terrain.resolution,
        dy=terrain.resolution,
        blend_mode="soft",
        vmin=vmin,
        vmax=hi,
    )
    rgb[~known] = (0.6, 0.6, 0.6, 1.0)
    ax.imshow(rgb, origin="lower", extent=extent, interpolation="nearest")
    if colorbar:
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(vmin, hi))
        ax.figure.colorbar(sm, ax=ax, label="elevation [m]", shrink=0.8)
    if contours and hi - lo > 1e-6 and known.any():
        ax.contour(
            terrain.x,
            terrain.y,
            np.where(known, z, np.nan),
            levels=contours,
            colors="k",
            linewidths=0.4,
            alpha=0.5,
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title(terrain.name or "terrain")
    return ax
