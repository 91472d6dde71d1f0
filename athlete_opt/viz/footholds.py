"""Figures of the stability and foothold layer: paper Fig. 8 (R, S, D, X), shifts, forces.

- :func:`plot_foothold`: one foot's regions -- reachable R, stable S, desirable D, acceptable X
  -- and the chosen points (the paper's Xs), from a
  :class:`~athlete_opt.footholds.FootholdResult`.
- :func:`plot_shift`: a :class:`~athlete_opt.footholds.ShiftResult` from above.
- :func:`plot_contact_forces`: a :class:`~athlete_opt.stability.ForceResult`: forces on the
  feet and torque utilisation per joint.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from athlete_opt.footholds.foothold import FootholdResult
from athlete_opt.footholds.reach import clip_polygon
from athlete_opt.footholds.shift import ShiftResult
from athlete_opt.geometry import convex_hull, halfspaces
from athlete_opt.stability.forces import ForceResult
from athlete_opt.stance import Stance
from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import LEG_COLORS, axes, plt

__all__ = ["plot_contact_forces", "plot_foothold", "plot_shift", "plot_utilization"]


def _closed(p: np.ndarray) -> np.ndarray:
    return np.vstack([p, p[:1]]) if len(p) else p


def _box(xmin: float, xmax: float, ymin: float, ymax: float) -> np.ndarray:
    return np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])


def _background(ax: Any, terrain: Terrain | None, view: tuple[float, float, float, float]) -> None:
    """Light grey elevation image of the terrain inside ``view`` (unknown cells hatched)."""
    if terrain is None:
        return
    x, y = terrain.x, terrain.y
    cols = np.flatnonzero((x >= view[0] - 0.5) & (x <= view[1] + 0.5))
    rows = np.flatnonzero((y >= view[2] - 0.5) & (y <= view[3] + 0.5))
    if cols.size < 2 or rows.size < 2:
        return
    z = terrain.elevation[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    h = 0.5 * terrain.resolution
    extent = (x[cols[0]] - h, x[cols[-1]] + h, y[rows[0]] - h, y[rows[-1]] + h)
    im = ax.imshow(
        z,
        origin="lower",
        extent=extent,
        cmap="Greys",
        alpha=0.35,
        zorder=0,
        interpolation="nearest",
    )
    if not np.isfinite(z).all():
        ax.contourf(
            np.linspace(extent[0], extent[1], z.shape[1]),
            np.linspace(extent[2], extent[3], z.shape[0]),
            (~np.isfinite(z)).astype(float),
            levels=[0.5, 1.5],
            colors="none",
            hatches=["xx"],
            zorder=0,
        )
    cb = ax.figure.colorbar(im, ax=ax, fraction=0.035, pad=0.02)
    cb.set_label("terrain z [m]")


def _feet(ax: Any, stance: Stance, swing_leg: int | None = None) -> None:
    for i in range(6):
        contact = stance.contacts[i] and i != swing_leg
        ax.plot(
            *stance.feet[i, :2],
            "o",
            ms=8,
            color=LEG_COLORS[i],
            mfc=LEG_COLORS[i] if contact else "white",
            zorder=6,
        )
        ax.annotate(
            str(i), stance.feet[i, :2], textcoords="offset points", xytext=(5, 5), fontsize=8
        )


def plot_foothold(
    result: FootholdResult,
    ax: Any = None,
    terrain: Terrain | None = None,
    view: tuple[float, float, float, float] | None = None,
    show_rejected: bool = True,
) -> Any:
    """Paper Fig. 8 for one foot: R, S, D, X and the chosen points, from above.

    Draws the acceptable regions near the leg (X, green), the reach polygon(s) (R, blue
    outline, one per distinct region height), the desirable half-plane (D, the part behind the
    progress line greyed), the unstable part of the plane (outside S, red hatching; nothing if
    every point is stable), each region's feasible part ``X ∩ R ∩ D ∩ S`` (dark green), the
    QP optima that failed verification (small grey crosses) and the candidates (numbered Xs, most
    progress first), with the other feet, their polygon and the CoM.

    Args:
        result: a :class:`~athlete_opt.footholds.FootholdResult`.
        ax: Axes to draw in (default: a new figure).
        terrain: drawn underneath (grey hill shade) if given.
        view: ``(xmin, xmax, ymin, ymax)`` [m] (default: around the reach polygons).
        show_rejected: draw the optima that failed verification.

    Returns:
        The Axes.
    """
    ax = axes(ax, figsize=(7, 6))
    st = result.stance
    reach_all = [a.reach_polygon for a in result.attempts if a.reach_polygon.shape[0] >= 3]
    pts = [st.feet[:, :2], result.origin[None]]
    pts += reach_all or ([result.reach_polygon] if result.reach_polygon.shape[0] else [])
    allp = np.vstack(pts)
    if view is None:
        lo, hi = allp.min(axis=0) - 0.4, allp.max(axis=0) + 0.4
        view = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    _background(ax, terrain, view)
    box = _box(*view)
    # X: acceptable regions, and their feasible parts
    for k, reg in enumerate(result.regions):
        p = _closed(reg.polygon)
        ax.fill(
            p[:, 0],
            p[:, 1],
            color="tab:green",
            alpha=0.18,
            lw=0,
            label="X: acceptable regions" if k == 0 else None,
        )
        ax.plot(p[:, 0], p[:, 1], color="tab:green", lw=0.4, alpha=0.6)
    first = True
    for a in result.attempts:
        if a.feasible_polygon.shape[0] >= 3 and a.stage not in ("reach", "progress", "stable"):
            p = _closed(a.feasible_polygon)
            ax.fill(
                p[:, 0],
                p[:, 1],
                color="darkgreen",
                alpha=0.45,
                lw=0,
                label="X ∩ R ∩ D ∩ S" if first else None,
            )
            first = False
    # R: reach polygons at each distinct height
    seen: list[np.ndarray] = []
    for a in result.attempts:
        r = a.reach_polygon
        if r.shape[0] < 3 or any(s.shape == r.shape and np.allclose(s, r) for s in seen):
            continue
        seen.append(r)
    if not seen and result.reach_polygon.shape[0] >= 3:
        seen.append(result.reach_polygon)
    for n, r in enumerate(seen):
        p = _closed(r)
        ax.plot(
            p[:, 0],
            p[:, 1],
            "--",
            color="tab:blue",
            lw=1.4,
            label="R: reachable" if n == 0 else None,
        )
    # D: desirable half-plane (progress >= 0 from the current foot)
    d = result.direction
    a_d, b_d = -d[None, :], np.array([-(d @ result.origin)])
    behind = clip_polygon(box, -a_d, -b_d)
    if behind.shape[0] >= 3:
        p = _closed(behind)
        ax.fill(p[:, 0], p[:, 1], color="0.5", alpha=0.15, lw=0, label="not D (no progress)")
    ax.annotate(
        "",
        xy=result.origin + 0.6 * d,
        xytext=result.origin,
        arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5},
    )
    ax.annotate("D", result.origin + 0.65 * d, fontsize=10)
    # S: the unstable side of each S row
    stable = result.stable
    if stable is not None and stable.active:
        if stable.feasible:
            for n, (ar, br) in enumerate(zip(stable.A, stable.b, strict=True)):
                bad = clip_polygon(box, -ar[None, :], np.array([-br]))
                if bad.shape[0] >= 3:
                    p = _closed(bad)
                    ax.fill(
                        p[:, 0],
                        p[:, 1],
                        facecolor="none",
                        edgecolor="tab:red",
                        hatch="//",
                        alpha=0.35,
                        lw=0,
                        label="not S (unstable)" if n == 0 else None,
                    )
        else:
            ax.fill(
                *_closed(box).T,
                facecolor="none",
                edgecolor="tab:red",
                hatch="//",
                alpha=0.3,
                lw=0,
                label="not S: no stable foothold",
            )
    # the other feet, their polygon, the CoM
    others = [j for j in st.contact_legs if j != result.leg]
    if len(others) >= 3:
        hull = _closed(convex_hull(st.feet[others, :2]))
        ax.plot(hull[:, 0], hull[:, 1], "k-", lw=0.8, label="other feet's polygon")
    _feet(ax, st, swing_leg=result.leg)
    ax.plot(*st.com[:2], "k*", ms=11, label="CoM")
    # the chosen points
    if show_rejected:
        rej = [a for a in result.attempts if a.stage in ("ik", "terrain", "margin", "torque")]
        for n, a in enumerate(rej):
            ax.plot(
                *a.position[:2],
                "x",
                color="0.4",
                ms=7,
                label="rejected optimum" if n == 0 else None,
            )
    for n, c in enumerate(result.candidates):
        ax.plot(
            *c.position[:2],
            "X",
            ms=14 if n == 0 else 11,
            color="tab:red",
            mec="k",
            zorder=8,
            label="candidates (Xs)" if n == 0 else None,
        )
        ax.annotate(
            f"{n + 1}",
            c.position[:2],
            textcoords="offset points",
            xytext=(7, -12),
            fontsize=9,
            color="tab:red",
            weight="bold",
        )
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"foothold of leg {result.leg}: {result.status.name}, {len(result.candidates)} candidate(s)"
    )
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    return ax


def plot_shift(
    result: ShiftResult,
    ax: Any = None,
    terrain: Terrain | None = None,
    margin: float | None = None,
) -> Any:
    """Draw a chassis shift from above.

    Feet, the other feet's polygon (and its margin), the CoM before and after, the chassis
    outline before and after, the shift arrow, the reach polygons of the shifted hips (from the
    last linearization).

    Args:
        result: a :class:`~athlete_opt.footholds.ShiftResult`.
        ax: Axes (default: a new figure).
        terrain: drawn underneath if given.
        margin: margin [m] to draw inside the polygon (default: the result's margin target,
            taken from the last linearization).

    Returns:
        The Axes.
    """
    ax = axes(ax, figsize=(7, 6))
    lin = result.linearization
    after = result.stance
    feet = after.feet[:, :2]
    lo, hi = feet.min(axis=0) - 0.8, feet.max(axis=0) + 0.8
    view = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    _background(ax, terrain, view)
    poly = result.support_polygon
    if poly.shape[0] >= 3:
        ax.fill(*_closed(poly).T, color="tab:green", alpha=0.15, label="other feet's polygon")
        m = margin if margin is not None else (lin.margin if lin is not None else None)
        if m:
            a, b = halfspaces(poly)
            inner = clip_polygon(poly, a, b - m)
            if inner.shape[0] >= 3:
                ax.plot(*_closed(inner).T, "g--", lw=1, label=f"margin {m:.2f} m")
    if lin is not None:
        for n, (i, r) in enumerate(sorted(lin.reach.items())):
            rr = r + (result.shift[:2] if result.success else 0.0)
            ax.plot(
                *_closed(rr).T,
                ":",
                color=LEG_COLORS[i],
                lw=1,
                label="reach (shifted hips)" if n == 0 else None,
            )
    robot = after.robot
    d = result.shift
    c0 = after.chassis.translation - d
    hips0 = np.array([robot.hip_position(i, _translated(after, -d)) for i in range(6)])
    hips1 = np.array([robot.hip_position(i, after.chassis) for i in range(6)])
    ax.plot(*_closed(hips0[:, :2]).T, "-", color="0.5", lw=1.5, label="chassis before")
    if result.success:
        ax.plot(*_closed(hips1[:, :2]).T, "-", color="k", lw=1.5, label="chassis after")
        ax.annotate(
            "",
            xy=after.chassis.translation[:2],
            xytext=c0[:2],
            arrowprops={"arrowstyle": "->", "lw": 2, "color": "tab:blue"},
        )
    _feet(ax, after, swing_leg=result.lift_leg)
    if lin is not None:
        com0 = lin.com - lin.com_jacobian @ lin.about
        ax.plot(*com0[:2], "*", color="0.5", ms=10, label="CoM before (leg lifted)")
    if result.swing_stance is not None:
        ax.plot(*result.swing_stance.com[:2], "k*", ms=12, label="CoM after (leg lifted)")
    ax.set_xlim(*view[:2])
    ax.set_ylim(*view[2:])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"shift for leg {result.lift_leg}: {result.status.name}, "
        f"d = {np.round(result.shift, 2).tolist()} m, margin {result.margin:.2f} m"
    )
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)
    return ax


def _translated(stance: Stance, d: np.ndarray) -> Any:
    import pinocchio as pin

    return pin.SE3(stance.chassis.rotation, stance.chassis.translation + d)


def plot_utilization(result: ForceResult, ax: Any = None) -> Any:
    """Bar chart of the torque utilisation ``|tau| / limit`` per joint.

    The 36 leg joints and the 6 wheel brakes, coloured by leg, with the limit at 1.

    Returns:
        The Axes.
    """
    ax = axes(ax, figsize=(8, 3))
    u = np.nan_to_num(result.utilization[6:], nan=0.0)
    n = u.shape[0]
    per_leg = n // 6
    colors = [LEG_COLORS[k // per_leg] for k in range(n)]
    ax.bar(np.arange(n), u, color=colors)
    ax.axhline(1.0, color="tab:red", lw=1, ls="--", label="effort limit")
    ax.set_xticks([per_leg * k + per_leg / 2 - 0.5 for k in range(6)])
    ax.set_xticklabels([f"leg {k}" for k in range(6)])
    ax.set_ylabel("|tau| / limit")
    ax.set_ylim(0, max(1.1, float(u.max()) * 1.1 if n else 1.1))
    ax.set_title(
        f"torque utilisation: {result.status.name}, max {result.max_utilization:.2f} "
        f"({result.worst_joint})"
    )
    ax.legend(fontsize=7)
    return ax


def plot_contact_forces(result: ForceResult, stance: Stance, fig: Any = None) -> Any:
    """Draw the contact forces of a stance and the torque utilisation they need.

    Left: a top view with the horizontal force components as arrows and the normal force per
    foot as a label. Right: :func:`plot_utilization`.

    Args:
        result: a :class:`~athlete_opt.stability.ForceResult` of ``stance``.
        stance: the stance it was computed for.
        fig: Figure to draw in (default: a new one).

    Returns:
        The Figure (two Axes).
    """
    fig = fig if fig is not None else plt.figure(figsize=(11, 4.5))
    ax1 = fig.add_subplot(1, 2, 1)
    ax2 = fig.add_subplot(1, 2, 2)
    feet = stance.feet
    sp = feet[stance.contacts, :2]
    if sp.shape[0] >= 3:
        ax1.fill(
            *_closed(convex_hull(sp)).T, color="tab:green", alpha=0.15, label="support polygon"
        )
    _feet(ax1, stance)
    f = result.forces
    scale = 1.0 / max(float(np.abs(f[:, 2]).max()), 1.0)  # 1 m per largest normal force
    for i in range(6):
        if not result.contacts[i]:
            continue
        ax1.annotate(
            "",
            xy=feet[i, :2] + 3.0 * scale * f[i, :2],
            xytext=feet[i, :2],
            arrowprops={"arrowstyle": "->", "color": LEG_COLORS[i], "lw": 1.5},
        )
        ax1.annotate(
            f"{f[i, 2]:.0f} N",
            feet[i, :2],
            textcoords="offset points",
            xytext=(-20, -14),
            fontsize=8,
        )
    ax1.plot(*stance.com[:2], "k*", ms=11, label="CoM")
    ax1.set_aspect("equal")
    ax1.set_xlabel("x [m]")
    ax1.set_ylabel("y [m]")
    ax1.set_title("contact forces (arrows: horizontal part x3, labels: vertical)")
    ax1.legend(loc="upper left", fontsize=7)
    plot_utilization(result, ax=ax2)
    fig.tight_layout()
    return fig
