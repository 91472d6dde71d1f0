"""Chassis plan figures: the six foot tracks over the terrain, hexagons and elevation events."""

from __future__ import annotations

from typing import Any

import numpy as np

from athlete_opt.chassis import ChassisPlan, HorizonGoal, PoseGoal
from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import LEG_COLORS, axes

__all__ = ["plot_chassis_plan"]


def plot_chassis_plan(
    plan: ChassisPlan,
    ax: Any = None,
    terrain: Terrain | None = None,
    hexagons: int = 6,
    colorbar: bool = True,
    zoom: bool = True,
) -> Any:
    """Draw a chassis plan from above.

    Layers: the terrain (``terrain`` or the plan's own), the chassis centre path (black), the
    six foot tracks in the leg colours, the foot hexagon at ``hexagons`` poses evenly spread
    along the plan (the start's legs numbered), the elevation events as thick segments with a
    cross at their start, and the goal (pose tolerance disk or horizon arc).

    Args:
        plan: the plan (or a :meth:`~athlete_opt.chassis.ChassisPlanner.evaluate` result).
        ax: Axes to draw into (default a new figure).
        terrain: background terrain (default ``plan.terrain``).
        hexagons: number of hexagons drawn (>= 2 draws the start and the end).
        colorbar: draw the elevation colour bar.
        zoom: limit the view to the plan's extent plus the foot radius.

    Returns:
        The matplotlib Axes.
    """
    import matplotlib.pyplot as plt

    from athlete_opt.viz.terrain import plot_terrain

    ax = axes(ax, figsize=(8, 6))
    t = plan.terrain if terrain is None else terrain
    if t is not None:
        plot_terrain(t, ax=ax, contours=None, colorbar=colorbar)
    tracks = plan.foot_tracks
    centre = plan.center_track
    if len(centre):
        ax.plot(centre[:, 0], centre[:, 1], "-", color="k", lw=1.5, label="chassis centre")
    for leg in range(tracks.shape[0]):
        ax.plot(
            tracks[leg, :, 0],
            tracks[leg, :, 1],
            "-",
            color=LEG_COLORS[leg],
            lw=1.0,
            alpha=0.9,
            label=f"leg {leg}",
        )
    poses = plan.poses
    if poses and hexagons > 0:
        picks = np.unique(np.linspace(0, len(poses) - 1, max(1, hexagons)).round().astype(int))
        r = plan.foot_radius
        for k in picks:
            p = poses[k]
            ang = p.yaw + np.arange(7) * np.pi / 3.0
            ax.plot(p.x + r * np.cos(ang), p.y + r * np.sin(ang), "-", color="white", lw=0.8)
            ax.plot(p.x + r * np.cos(ang[:6]), p.y + r * np.sin(ang[:6]), "o", color="white", ms=3)
        p0 = poses[0]
        for leg in range(6):
            a = p0.yaw + leg * np.pi / 3.0
            ax.annotate(
                str(leg),
                (p0.x + 1.15 * r * np.cos(a), p0.y + 1.15 * r * np.sin(a)),
                color=LEG_COLORS[leg],
                ha="center",
                va="center",
                fontsize=9,
                fontweight="bold",
            )
    for leg_events in plan.events:
        for e in leg_events:
            c = LEG_COLORS[e.leg]
            ax.plot(*zip(e.xy_start, e.xy_end, strict=True), "-", color=c, lw=4, alpha=0.8)
            ax.plot(*e.xy_start, "x", color=c, mec="k", ms=9, mew=2)
    goal = plan.goal
    if isinstance(goal, HorizonGoal):
        arc = goal.arc(60)
        ax.plot(arc[:, 0], arc[:, 1], "--", color="red", lw=2, label="horizon goal")
    elif isinstance(goal, PoseGoal):
        ax.add_patch(
            plt.Circle(goal.pose.xy, goal.tolerance, fill=False, color="red", lw=2, label="goal")
        )
    if zoom and len(centre):
        pts = np.concatenate([centre, tracks[:, :, :2].reshape(-1, 2)])
        ax.set_xlim(pts[:, 0].min() - 0.5, pts[:, 0].max() + 0.5)
        ax.set_ylim(pts[:, 1].min() - 0.5, pts[:, 1].max() + 0.5)
    legs = ", ".join(map(str, plan.legs_with_events)) or "none"
    ax.set_title(
        f"chassis plan ({plan.status.value}): {len(plan.primitives)} moves, "
        f"{plan.n_events} elevation events (legs {legs})"
    )
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    return ax
