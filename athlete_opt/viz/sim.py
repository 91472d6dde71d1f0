"""Simulation figures: telemetry plots and a side-view animation of executed commands."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from athlete_opt.errors import InvalidInput
from athlete_opt.robot import AthleteModel
from athlete_opt.sim.state import ExecutionResult, Telemetry
from athlete_opt.terrain import Terrain
from athlete_opt.viz._common import LEG_COLORS, plt

__all__ = ["animate_side", "plot_telemetry"]

_G = 9.81


@dataclass(frozen=True)
class _Mark:
    """One executed command on the time axis: its interval [s], text and outcome."""

    t0: float
    t1: float
    what: str
    status: str

    @property
    def short(self) -> str:
        """A label of at most 44 characters: the command's kind and its first figures."""
        return self.what if len(self.what) <= 44 else self.what[:43] + "…"


def _telemetry(data: Any) -> tuple[Telemetry, list[_Mark]]:
    """A single log (and the command boundaries) from a result, a log or a list of either."""
    if isinstance(data, Telemetry):
        return data, []
    if isinstance(data, ExecutionResult):
        data = [data]
    if (
        isinstance(data, Sequence)
        and data
        and all(isinstance(d, (ExecutionResult, Telemetry)) for d in data)
    ):
        logs, marks = [], []
        for d in data:
            if isinstance(d, ExecutionResult):
                logs.append(d.telemetry)
                what = d.command.describe() if d.command is not None else "HOLD"
                t = d.telemetry.t
                marks.append(_Mark(float(t[0]), float(t[-1]), what, d.status.value))
            else:
                logs.append(d)
        return Telemetry.concat(logs), marks
    raise InvalidInput(
        "pass an ExecutionResult, a Telemetry, or a non-empty list of them, got "
        f"{type(data).__name__}"
    )


def plot_telemetry(data: Any, robot: AthleteModel | None = None, fig: Any = None) -> Any:
    """Telemetry against time: chassis height, joint torques vs limits, contact forces.

    Three panels: chassis height (and tilt), joint torques relative to their limits (the worst
    joint of each leg; 1.0 = saturated), and wheel normal forces (the dashed line is an equal
    share of the weight, when ``robot`` is given).

    Args:
        data: an ``ExecutionResult``, a ``Telemetry``, or a list of them (a command sequence;
            command starts are marked).
        robot: for the weight line (optional).
        fig: a matplotlib Figure to draw into (default: a new one).

    Returns:
        The Figure.

    Raises:
        InvalidInput: ``data`` is not a result or log.
    """
    tel, marks = _telemetry(data)
    key = _command_key(marks)
    if fig is None:
        fig = plt.figure(figsize=(9, 8 + 0.14 * len(key)))
    ax = fig.subplots(3, 1, sharex=True)
    t = tel.t
    ax[0].plot(t, tel.base_xyz[:, 2], "k-", label="chassis z")
    ax[0].set_ylabel("chassis height [m]")
    tw = ax[0].twinx()
    tilt = np.degrees(np.hypot(tel.base_rpy[:, 0], tel.base_rpy[:, 1]))
    tw.plot(t, tilt, "-", color="tab:gray", lw=1, label="tilt")
    tw.set_ylabel("tilt [deg]", color="tab:gray")
    ratio = tel.torque_ratio
    nj = ratio.shape[1] // 6
    for i in range(6):
        cols = ratio[:, i * nj : i * nj + 6]  # the six leg joints (not the wheel)
        ax[1].plot(t, cols.max(axis=1), color=LEG_COLORS[i], label=f"leg {i}")
    ax[1].axhline(1.0, color="r", ls="--", lw=1, label="limit")
    ax[1].set_ylabel("|tau| / limit [-]")
    ax[1].set_ylim(0.0, 1.1)
    ax[1].legend(ncol=4, fontsize=7, loc="upper left")
    fn = tel.contact_forces[:, :, 2]
    for i in range(6):
        ax[2].plot(t, fn[:, i], color=LEG_COLORS[i], label=f"wheel {i}")
    if robot is not None:
        ax[2].axhline(robot.mass * _G / 6.0, color="k", ls="--", lw=1, label="m g / 6")
    ax[2].set_ylabel("normal force [N]")
    ax[2].set_xlabel("time [s]")
    ax[2].legend(ncol=4, fontsize=7, loc="upper left")
    _mark_commands(ax, marks)
    bottom = 0.0
    if key:
        h = fig.get_figheight()
        bottom = (0.25 + 0.14 * len(key)) / h
        fig.text(0.01, bottom - 0.1 / h, "\n".join(key), fontsize=7, family="monospace", va="top")
    fig.tight_layout(rect=(0.0, bottom, 1.0, 0.98))
    return fig


def _mark_commands(ax: Any, marks: list[_Mark]) -> None:
    """Command boundaries on every panel and their numbers above the top one.

    Each command's number is written horizontally at the start of its interval (skipped when
    it would overlap the previous label); commands whose outcome is not OK are numbered in red.
    """
    if not marks:
        return
    top = ax[0]
    span = max(marks[-1].t1 - marks[0].t0, 1e-9)
    min_gap = 0.025 * span  # about the width of a 2-digit label at the figure's width
    last_label = -np.inf
    for k, m in enumerate(marks):
        for a in ax:
            a.axvline(m.t0, color="0.75", lw=0.7, zorder=0)
        if m.t0 - last_label < min_gap:
            continue
        last_label = m.t0
        top.annotate(
            str(k + 1),
            (m.t0, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, 2),
            textcoords="offset points",
            fontsize=8,
            ha="left",
            va="bottom",
            color="0.2" if m.status == "ok" else "tab:red",
            annotation_clip=False,
        )


def _command_key(marks: list[_Mark], ncol: int = 2) -> list[str]:
    """Rows of the key to the numbered commands (``k: text [status]``), at most 12 entries."""
    if not marks:
        return []
    shown = marks if len(marks) <= 12 else marks[:11]
    cells = [
        f"{k + 1:>2}: {m.short}" + ("" if m.status == "ok" else f" [{m.status}]")
        for k, m in enumerate(shown)
    ]
    if len(marks) > len(shown):
        cells.append(f"… and {len(marks) - len(shown)} more")
    rows = [
        "   ".join(f"{c:<50}" for c in cells[i : i + ncol]).rstrip()
        for i in range(0, len(cells), ncol)
    ]
    rows[0] = "commands  " + rows[0]
    return [rows[0], *("          " + r for r in rows[1:])]


def _frames(
    t: np.ndarray, marks: list[_Mark], dt: float
) -> tuple[list[tuple[int, bool]], dict[int, int]]:
    """Sample indices every ``dt`` [s] plus each command's last sample (its outcome frame).

    Returns the frames ``(index, False)`` in time order and ``{last sample index: command}``.
    """
    idx = set(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, dt)).tolist())
    ends: dict[int, int] = {}
    for c, m in enumerate(marks):
        k = int(np.searchsorted(t, m.t1 + 1e-9, side="right")) - 1
        if 0 <= k < len(t):
            ends[k] = c
            idx.add(k)
    return [(k, False) for k in sorted(i for i in idx if i < len(t))], ends


def _leg_points(robot: AthleteModel, data: pin.Data, q: np.ndarray) -> list[np.ndarray]:
    pin.forwardKinematics(robot.model, data, q)
    out = []
    for i in range(6):
        ids = [
            robot.joint_id(f"leg{i}_{j}")
            for j in ("hip_yaw", "hip_pitch", "knee_pitch", "ankle_pitch", "wheel")
        ]
        out.append(np.array([data.oMi[k].translation for k in ids]))
    return out


def animate_side(
    data: Any,
    robot: AthleteModel,
    terrain: Terrain | None = None,
    path: str | Path | None = None,
    fps: float = 10.0,
    speed: float = 4.0,
    axis: str = "x",
    outcome: str | None = None,
) -> Any:
    """Side-view animation of executed commands (``matplotlib.animation.FuncAnimation``).

    Legs, wheels, chassis and the terrain profile under the chassis, frame by frame, with a
    legend of the legs' colours. The title names the command being executed (``[k/n] text``);
    on the last frame of a command whose outcome was not OK, the outcome is added (``->
    slipped``). With ``outcome``, the animation ends on a held frame that says it (e.g.
    ``"goal reached"``), so a run that recovered from a slip does not end on the slip.

    Args:
        data: an ``ExecutionResult``, a ``Telemetry``, or a list of them (a command sequence).
        robot: the robot (for forward kinematics).
        terrain: the ground profile to draw (along the chassis's line), optional.
        path: write a GIF there (``PillowWriter``) if given.
        fps: frames per second of the animation.
        speed: simulated seconds per second of animation.
        axis: ``"x"`` (view from the side, x horizontal) or ``"y"`` (from the front).
        outcome: what the whole run achieved, shown on the final frames (optional).

    Returns:
        The animation (its figure is ``anim._fig``).

    Raises:
        InvalidInput: bad ``data``, ``axis``, ``fps`` or ``speed``.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter

    if axis not in ("x", "y"):
        raise InvalidInput(f"axis must be 'x' or 'y', got {axis!r}")
    if not fps > 0 or not speed > 0:
        raise InvalidInput("fps and speed must be > 0")
    tel, marks = _telemetry(data)
    h = 0 if axis == "x" else 1
    frames, ends = _frames(tel.t, marks, speed / fps)
    hold = [(len(tel) - 1, True)] * (int(np.ceil(1.5 * fps)) if outcome else 0)
    kin = robot.model.createData()
    r_w = robot.leg.wheel_radius
    lo = float(tel.base_xyz[:, h].min()) - 4.0
    hi = float(tel.base_xyz[:, h].max()) + 4.0
    fig, ax = plt.subplots(figsize=(8, 4.2))
    ax.set_aspect("equal")
    ax.set_xlim(lo, hi)
    ax.set_ylim(-0.6, 2.6)
    ax.set_xlabel(f"{axis} [m]")
    ax.set_ylabel("z [m]")
    (ground,) = ax.plot([], [], "-", color="saddlebrown", lw=1.5)
    (chassis,) = ax.plot([], [], "-", color="0.25", lw=6, solid_capstyle="butt")
    legs = [
        ax.plot([], [], "-o", color=LEG_COLORS[i], lw=2, ms=3, label=f"leg {i}")[0]
        for i in range(6)
    ]
    wheels = [plt.Circle((0, 0), r_w, fill=False, color=LEG_COLORS[i], lw=1.5) for i in range(6)]
    for w in wheels:
        ax.add_patch(w)
    # the legs' key along the bottom of the figure, clear of the robot
    fig.legend(handles=legs, loc="lower center", ncol=6, fontsize=7, frameon=False)
    title = ax.set_title("", fontsize=9)
    starts = np.array([m.t0 for m in marks])

    def draw(frame: tuple[int, bool]) -> list[Any]:
        k, final = frame
        q = tel.q[k]
        pts = _leg_points(robot, kin, q)
        hips = np.array([p[0] for p in pts])
        chassis.set_data([hips[:, h].min(), hips[:, h].max()], [q[2], q[2]])
        for i, p in enumerate(pts):
            legs[i].set_data(p[:, h], p[:, 2])
            wheels[i].center = (p[-1, h], p[-1, 2])
        if terrain is not None:
            s = np.linspace(lo, hi, 200)
            xy = np.column_stack([s, np.full_like(s, q[1 - h])])
            if h == 1:
                xy = np.column_stack([np.full_like(s, q[0]), s])
            ground.set_data(s, terrain.height_at(xy, outside="nan"))
        else:
            ground.set_data([lo, hi], [0.0, 0.0])
        label = ""
        if final:
            label = str(outcome)
        elif marks:
            c = ends.get(k, int(np.searchsorted(starts, tel.t[k] + 1e-9, side="right")) - 1)
            m = marks[max(c, 0)]
            label = f"[{max(c, 0) + 1}/{len(marks)}] {m.what}"
            if len(label) > 58:
                label = label[:57] + "…"
            if k in ends and m.status != "ok":
                label += f" -> {m.status}"
        title.set_text(f"t = {tel.t[k]:.1f} s  {label}")
        return [ground, chassis, *legs, *wheels, title]

    anim = FuncAnimation(fig, draw, frames=frames + hold, interval=1000.0 / fps, blit=False)
    if path is not None:
        anim.save(str(path), writer=PillowWriter(fps=fps))
    return anim
