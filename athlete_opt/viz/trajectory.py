"""Figures of the C-space layer: joint plots, clearance along a swing, side view of a step."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from athlete_opt.robot import LEG_JOINTS
from athlete_opt.terrain import Terrain
from athlete_opt.trajectory.result import JointTrajectory, StepTrajectory
from athlete_opt.viz._common import LEG_COLORS, axes, plt

__all__ = ["plot_joint_trajectory", "plot_step", "plot_step_clearance", "plot_step_side"]

_JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def plot_joint_trajectory(
    tr: JointTrajectory, leg: int | None = None, ax: Any = None, limits: bool = True
) -> Any:
    """Joint angles [rad] of one leg against time [s] (markers at the samples).

    Args:
        tr: a step, shift or roll trajectory (status OK).
        leg: the leg (default: the step's swing leg, or the first moved leg).
        limits: draw each joint's position limits dashed (when inside the plotted range).
    """
    ax = axes(ax, figsize=(7, 4))
    robot = tr.robot
    i = leg if leg is not None else (tr.leg if isinstance(tr, StepTrajectory) else tr.legs[0])
    q = tr.q[:, robot.q_indices(i)]
    lo, hi = robot.leg_limits(i)
    span = (q.min() - 0.3, q.max() + 0.3)
    for j, name in enumerate(LEG_JOINTS):
        c = _JOINT_COLORS[j]
        ax.plot(tr.t, q[:, j], "-", marker=".", ms=3, color=c, label=name)
        if limits:
            for lim in (lo[j], hi[j]):
                if span[0] <= lim <= span[1]:
                    ax.axhline(lim, color=c, ls="--", lw=0.7)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"leg {i} joint angle [rad]")
    ax.set_title(tr.label or f"leg {i}")
    ax.legend(fontsize=7, ncol=3, loc="best")
    return ax


def plot_step_clearance(tr: StepTrajectory, ax: Any = None, margin: float | None = 0.05) -> Any:
    """Clearance [m] of the swing leg to the terrain along the swing (the dense check).

    The swing leg's torque ratio is drawn on a second axis.

    Args:
        tr: a successful :class:`StepTrajectory`.
        margin: draw this clearance margin [m] (None: not drawn).
    """
    ax = axes(ax, figsize=(7, 3.5))
    c = np.asarray(tr.clearance, float)
    ok = np.isfinite(c)
    ax.plot(tr.dense_t[ok], c[ok], "-", color="tab:blue", label="clearance")
    if margin is not None:
        ax.axhline(margin, color="tab:blue", ls="--", lw=0.8, label=f"margin {margin:.2f} m")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("clearance to terrain [m]")
    ax2 = ax.twinx()
    ax2.plot(tr.dense_t, tr.torque_ratio, "-", color="tab:red", lw=1, label="torque ratio")
    ax2.axhline(1.0, color="tab:red", ls=":", lw=0.8)
    ax2.set_ylabel("max |tau| / tau_max [-]", color="tab:red")
    ax2.set_ylim(0.0, max(1.1, float(np.max(tr.torque_ratio, initial=0.0)) * 1.1))
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    ax.set_title(f"step leg {tr.leg}: min clearance {tr.min_clearance:.3f} m")
    return ax


def _leg_points(tr: StepTrajectory, q: np.ndarray) -> np.ndarray:
    robot = tr.robot
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    ids = [
        robot.joint_id(f"leg{tr.leg}_{j}")
        for j in ("hip_yaw", "hip_pitch", "knee_pitch", "ankle_pitch", "wheel")
    ]
    pts = [data.oMi[k].translation.copy() for k in ids]
    pts.append(robot.foot_position(q, tr.leg))
    return np.array(pts)


def plot_step_side(
    tr: StepTrajectory, terrain: Terrain | None = None, ax: Any = None, frames: int = 7
) -> Any:
    """Side view of the swinging leg over the terrain.

    In the vertical plane through the lift-off and touch-down points (horizontal axis: the
    distance along that line [m]).

    Args:
        tr: a successful :class:`StepTrajectory`.
        terrain: drawn as the section along the plane (if given).
        frames: leg snapshots drawn along the swing.
    """
    ax = axes(ax, figsize=(8, 4.5))
    p0, p1 = tr.foot[0], tr.foot[-1]
    d = p1[:2] - p0[:2]
    if np.linalg.norm(d) < 1e-6:  # a step in place: use the leg's radial direction
        hip = _leg_points(tr, tr.q[0])[0]
        d = p0[:2] - hip[:2]
    d = d / max(np.linalg.norm(d), 1e-9)

    def along(p: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(p)[:, :2] - p0[:2]) @ d

    pts0 = _leg_points(tr, tr.q[0])
    lo = min(along(pts0).min(), along(tr.foot).min()) - 0.6
    hi = max(along(pts0).max(), along(tr.foot).max()) + 0.6
    if terrain is not None:
        s = np.linspace(lo, hi, 400)
        xy = p0[None, :2] + s[:, None] * d[None]
        z = terrain.height_at(xy, outside="nan")
        floor = np.nanmin(z) - 0.3 if np.isfinite(z).any() else -0.3
        ax.fill_between(s, floor, z, color="tan", alpha=0.6, label="terrain (section)")
    color = LEG_COLORS[tr.leg]
    r = tr.robot.leg.wheel_radius
    picks = np.linspace(0, len(tr.t) - 1, max(2, frames)).round().astype(int)
    for n, k in enumerate(picks):
        pts = _leg_points(tr, tr.q[k])
        alpha = 0.25 + 0.75 * n / max(1, len(picks) - 1)
        ax.plot(along(pts), pts[:, 2], "-o", color=color, alpha=alpha, lw=2, ms=3)
        ax.add_patch(
            plt.Circle((along(pts[4])[0], pts[4, 2]), r, fill=False, color=color, alpha=alpha)
        )
    ax.plot(along(tr.foot), tr.foot[:, 2], "k--", lw=1, label="foot path")
    ax.plot(along(tr.target)[0], tr.target[2], "r*", ms=12, label="target")
    ax.set_xlim(lo, hi)
    ax.set_aspect("equal")
    ax.set_xlabel("distance along the step [m]")
    ax.set_ylabel("z [m]")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"step leg {tr.leg}: {tr.duration:.2f} s")
    return ax


def plot_step(tr: StepTrajectory, terrain: Terrain | None = None) -> Any:
    """Side view, joint angles and clearance of a step in one Figure."""
    fig = plt.figure(figsize=(12, 8))
    a = fig.add_subplot(2, 1, 1)
    b = fig.add_subplot(2, 2, 3)
    c = fig.add_subplot(2, 2, 4)
    plot_step_side(tr, terrain, ax=a)
    plot_joint_trajectory(tr, ax=b)
    plot_step_clearance(tr, ax=c)
    fig.tight_layout()
    return fig
