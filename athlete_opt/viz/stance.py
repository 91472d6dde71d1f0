"""Stance figures: top view (hexagon, legs, support polygon, CoM) and side view."""

from __future__ import annotations

from typing import Any

import numpy as np

from athlete_opt.geometry import convex_hull
from athlete_opt.stance import Stance
from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import LEG_COLORS, axes, plt
from athlete_opt.viz.terrain import plot_terrain


def _legend_beside(ax: Any) -> None:
    """The legend right of the axes, outside the drawing, so it covers no leg and no label."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)


def _leg_points(stance: Stance) -> list[np.ndarray]:
    """World positions of each leg's joints: hip, hip pitch, knee, ankle, axle, foot."""
    robot = stance.robot
    robot.forward(stance.q)
    pts = []
    for i in range(6):
        ids = [
            robot.joint_id(f"leg{i}_{j}")
            for j in ("hip_yaw", "hip_pitch", "knee_pitch", "ankle_pitch", "wheel")
        ]
        p = [robot.data.oMi[k].translation.copy() for k in ids]
        p.append(stance.feet[i].copy())
        pts.append(np.array(p))
    return pts


def plot_stance_top(
    stance: Stance, terrain: Terrain | None = None, ax: Any = None, margin: float | None = None
) -> Any:
    """Top view: chassis hexagon, legs, feet (filled = in contact), support polygon, CoM.

    Args:
        terrain: drawn underneath if given (cropped around the robot).
        margin: if given, the support polygon shrunk by this distance [m] is drawn dashed.

    Returns:
        The Axes (its legend sits beside the drawing).
    """
    ax = axes(ax)
    if terrain is not None:
        c = stance.pose2
        try:
            sub = terrain.crop((c.x, c.y), 5.0)
        except Exception:  # noqa: BLE001 - drawing only: fall back to the whole map
            sub = terrain
        plot_terrain(sub, ax=ax, colorbar=False, contours=8)
    legs = _leg_points(stance)
    hips = np.array([lp[0] for lp in legs])
    ax.fill(hips[:, 0], hips[:, 1], color="0.3", alpha=0.35, label="chassis")
    for i, lp in enumerate(legs):
        ax.plot(lp[:, 0], lp[:, 1], "-", color=LEG_COLORS[i], lw=2)
        ax.plot(
            *stance.feet[i, :2],
            "o",
            ms=9,
            color=LEG_COLORS[i],
            mfc=LEG_COLORS[i] if stance.contacts[i] else "white",
        )
        ax.annotate(str(i), stance.feet[i, :2], textcoords="offset points", xytext=(6, 6))
    sp = stance.feet[stance.contacts, :2]
    if sp.shape[0] >= 3:
        hull = convex_hull(sp)
        closed = np.vstack([hull, hull[:1]])
        ax.plot(closed[:, 0], closed[:, 1], "k-", lw=1, label="support polygon")
        if margin:
            from athlete_opt.geometry import halfspaces

            a, b = halfspaces(hull)
            # vertices of the shrunk polygon: intersect consecutive shifted edges
            verts = []
            n = len(b)
            for k in range(n):
                m = np.array([a[k - 1], a[k]])
                try:
                    verts.append(np.linalg.solve(m, np.array([b[k - 1], b[k]]) - margin))
                except np.linalg.LinAlgError:
                    continue
            if len(verts) >= 3:
                v = np.vstack([verts, verts[:1]])
                ax.plot(v[:, 0], v[:, 1], "k--", lw=0.8, label=f"margin {margin:.2f} m")
    ax.plot(*stance.com[:2], "kx", ms=10, mew=2, label="CoM")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _legend_beside(ax)
    return ax


def plot_stance_side(
    stance: Stance, terrain: Terrain | None = None, ax: Any = None, axis: str = "x"
) -> Any:
    """Side view (world ``axis`` horizontal, z vertical) of the legs, wheels and terrain.

    Returns:
        The Axes (its legend sits beside the drawing).
    """
    ax = axes(ax)
    k = 0 if axis == "x" else 1
    legs = _leg_points(stance)
    r = stance.robot.leg.wheel_radius
    lo = min(lp[:, k].min() for lp in legs) - 1.0
    hi = max(lp[:, k].max() for lp in legs) + 1.0
    if terrain is not None:
        s = np.linspace(lo, hi, 400)
        c = stance.pose2
        pts = (
            np.column_stack([s, np.full_like(s, c.y)])
            if k == 0
            else np.column_stack([np.full_like(s, c.x), s])
        )
        z = terrain.height_at(pts, outside="nan")
        ax.fill_between(
            s,
            np.nanmin(z) - 0.3 if np.isfinite(z).any() else -0.3,
            z,
            color="tan",
            alpha=0.6,
            label="terrain (section)",
        )
    for i, lp in enumerate(legs):
        ax.plot(lp[:, k], lp[:, 2], "-o", color=LEG_COLORS[i], lw=2, ms=3)
        axle = lp[4]
        ax.add_patch(plt.Circle((axle[k], axle[2]), r, fill=False, color=LEG_COLORS[i]))
    hips = np.array([lp[0] for lp in legs])
    ax.plot(
        [hips[:, k].min(), hips[:, k].max()],
        [stance.height] * 2,
        color="0.3",
        lw=6,
        solid_capstyle="butt",
        label="chassis",
    )
    ax.plot(stance.com[k], stance.com[2], "kx", ms=10, mew=2, label="CoM")
    ax.set_aspect("equal")
    ax.set_xlabel(f"{axis} [m]")
    ax.set_ylabel("z [m]")
    _legend_beside(ax)
    return ax


def plot_stance(stance: Stance, terrain: Terrain | None = None, margin: float | None = None):
    """Top and side views side by side.

    Returns:
        The Figure (two Axes: top, side).
    """
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 5))
    plot_stance_top(stance, terrain, ax=a, margin=margin)
    plot_stance_side(stance, terrain, ax=b)
    a.set_title("top")
    b.set_title("side")
    fig.tight_layout()
    return fig
