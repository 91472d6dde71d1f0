"""Matplotlib figures of every layer. Each function returns the ``Axes`` (or ``Figure``) it drew.

Imported lazily by ``athlete_opt`` (``ao.viz``) so that matplotlib is not loaded at import time.
"""

from __future__ import annotations

from athlete_opt.viz.stance import plot_stance, plot_stance_side, plot_stance_top
from athlete_opt.viz.terrain import plot_terrain

__all__ = sorted(["plot_stance", "plot_stance_side", "plot_stance_top", "plot_terrain"])
