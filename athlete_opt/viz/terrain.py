"""Terrain figures: shaded relief with contours, unknown cells hatched."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.colors import LightSource

from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import axes

#: the part of a colour map the elevations use: the low end of "terrain" is sea blue, drawn
#: nearly black under the hill shade, so low ground starts at its green
_CMAP_START = 0.26


def elevation_cmap(name: str = "terrain") -> Any:
    """The colour map of elevations: ``name`` without its lowest :data:`_CMAP_START` part.

    The lowest elevation of a map gets the colour at ``_CMAP_START`` of ``name``, the highest
    the colour at 1; the colour bar of :func:`plot_terrain` spans exactly the map's range.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    base = plt.get_cmap(name)
    return ListedColormap(base(np.linspace(_CMAP_START, 1.0, 256)), name=f"{name}_elevation")


def plot_terrain(
    terrain: Terrain,
    ax: Any = None,
    contours: int | None = 12,
    colorbar: bool = True,
    cmap: str = "terrain",
) -> Any:
    """Draw ``terrain`` from above: hill-shaded elevation [m] with contour lines.

    Unknown (NaN) cells are drawn grey. Axes are world x, y [m] with equal scale. The colours
    (:func:`elevation_cmap`) and the colour bar span the known elevations, lowest to highest.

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
    colors = elevation_cmap(cmap)
    rgb = ls.shade(
        zf,
        cmap=colors,
        vert_exag=1.0,
        dx=terrain.resolution,
        dy=terrain.resolution,
        blend_mode="soft",
        vmin=lo,
        vmax=hi,
    )
    rgb[~known] = (0.6, 0.6, 0.6, 1.0)
    ax.imshow(rgb, origin="lower", extent=extent, interpolation="nearest")
    if colorbar:
        import matplotlib.pyplot as plt

        sm = plt.cm.ScalarMappable(cmap=colors, norm=plt.Normalize(lo, hi))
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
