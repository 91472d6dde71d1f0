"""Shared helpers of the figures (matplotlib imported here, never at package import)."""

from __future__ import annotations

from typing import Any

import matplotlib

if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

LEG_COLORS = ("tab:red", "tab:orange", "tab:olive", "tab:green", "tab:blue", "tab:purple")


def axes(ax: Any = None, projection: str | None = None, figsize: tuple[float, float] = (6, 5)):
    """Return ``ax`` or a new Axes on a new figure."""
    if ax is not None:
        return ax
    fig = plt.figure(figsize=figsize)
    return fig.add_subplot(111, projection=projection)
