"""Move-plan figures: a storyboard (one panel per command) and an animation of the stances."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import plt
from athlete_opt.viz.stance import plot_stance_side, plot_stance_top


def plot_move_plan(plan: Any, terrain: Terrain | None = None, max_panels: int = 12) -> Any:
    """Storyboard of a :class:`~athlete_opt.moves.MovePlan`.

    Row 1: top views (support polygon, CoM, feet; hollow = lifted) of the start and of the
    stance after each command, titled with the command; row 2: the matching side views.

    Returns:
        The Figure.
    """
    stances = [plan.start, *plan.stances][: max_panels + 1]
    titles = ["start", *[c.describe() for c in plan.commands]][: len(stances)]
    n = len(stances)
    fig, axes = plt.subplots(2, n, figsize=(3.6 * n, 7.0), squeeze=False)
    for k, (st, title) in enumerate(zip(stances, titles, strict=True)):
        plot_stance_top(st, terrain, ax=axes[0, k])
        plot_stance_side(st, terrain, ax=axes[1, k])
        axes[0, k].set_title("\n".join(_wrap(title, 34)), fontsize=7)
        for ax in axes[:, k]:
            leg = ax.get_legend()
            if leg is not None and k > 0:
                leg.remove()
    fig.suptitle(
        f"move plan: {plan.status.value}, {len(plan.commands)} commands, "
        f"{plan.solve_time:.2f} s, min margin {plan.min_margin():.2f} m"
    )
    fig.tight_layout()
    return fig


def animate_move_plan(
    plan: Any, terrain: Terrain | None, path: str | Path, fps: float = 2.0
) -> Path:
    """Write a GIF (PillowWriter) of the stance sequence: start, then after each command."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    stances = [plan.start, *plan.stances]
    titles = ["start", *[c.describe() for c in plan.commands]]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))

    def draw(k: int) -> list:
        a.clear()
        b.clear()
        plot_stance_top(stances[k], terrain, ax=a)
        plot_stance_side(stances[k], terrain, ax=b)
        a.set_title("\n".join(_wrap(f"{k}: {titles[k]}", 60)), fontsize=8)
        return []

    anim = FuncAnimation(fig, draw, frames=len(stances), blit=False)
    out = Path(path)
    anim.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out


def _wrap(text: str, width: int) -> list[str]:
    words, lines, cur = text.split(), [], ""
    for w in words:
        if len(cur) + len(w) + 1 > width and cur:
            lines.append(cur)
            cur = w
        else:
            cur = f"{cur} {w}".strip()
    if cur:
        lines.append(cur)
    return lines[: max(1, math.ceil(len(text) / width) + 1)]
