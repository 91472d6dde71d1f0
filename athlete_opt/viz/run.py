"""The outputs of a closed-loop run: its telemetry file and its figures.

``athlete-opt demo`` writes these into its output folder; ``athlete-opt view`` (and
:func:`athlete_opt.viz.viewer.load_run`) reads the telemetry back.

``telemetry.npz`` holds, one row per sample of the executed commands in time order: ``t``
``(n,)`` [s], ``q`` ``(n, nq)`` (Pinocchio configuration, free-flyer first), ``base_xyz``
``(n, 3)`` [m], ``feet`` ``(n, 6, 3)`` [m], ``contacts`` ``(n, 6)``, ``com`` ``(n, 3)`` [m]
(world frame) and ``command`` ``(n,)`` (index of the executed command the sample belongs to);
per command: ``describe`` (its text), ``status`` (its execution status) and ``t_start``,
``t_end`` [s].
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from athlete_opt.errors import InvalidInput

__all__ = ["save_run_telemetry", "write_run_figures"]

_FIELDS = ("t", "q", "base_xyz", "feet", "contacts", "com")


def save_run_telemetry(path: str | Path, results: Sequence[Any], commands: Sequence[Any]) -> int:
    """Write the telemetry of executed commands to ``path`` (``.npz``, format above).

    Args:
        path: file to write.
        results: the ``ExecutionResult`` of each executed command, in order.
        commands: the executed commands (for their descriptions when a result has none).

    Returns:
        The number of samples written (0 writes an empty file: nothing was executed).
    """
    cols: dict[str, list[np.ndarray]] = {k: [] for k in _FIELDS}
    index: list[np.ndarray] = []
    describe, status, t0s, t1s = [], [], [], []
    last = -np.inf
    for k, res in enumerate(results):
        tel = res.telemetry
        c = res.command if res.command is not None else (commands[k] if k < len(commands) else None)
        describe.append(c.describe() if c is not None else "HOLD")
        status.append(res.status.value)
        t = np.asarray(tel.t, dtype=float)
        keep = t > last + 1e-12  # a command's first sample repeats the previous one's last
        t0s.append(float(t[0]) if len(t) else last)
        t1s.append(float(t[-1]) if len(t) else last)
        if keep.any():
            for name in _FIELDS:
                cols[name].append(np.asarray(getattr(tel, name))[keep])
            index.append(np.full(int(keep.sum()), k, dtype=int))
            last = float(t[keep][-1])
    arrays = {k: np.concatenate(v) for k, v in cols.items() if v}
    n = len(arrays["t"]) if arrays else 0
    np.savez(
        path,
        **arrays,
        command=np.concatenate(index) if index else np.zeros(0, dtype=int),
        describe=np.array(describe, dtype=str),
        status=np.array(status, dtype=str),
        t_start=np.array(t0s, dtype=float),
        t_end=np.array(t1s, dtype=float),
    )
    return n


def _executed_xy(result: Any, start_xy: Any) -> np.ndarray:
    """The chassis path from the start through every telemetry sample (``(m, 2)`` [m])."""
    parts = [np.asarray(start_xy, dtype=float).reshape(1, 2)]
    for r in result.results:
        if len(r.telemetry.t):
            parts.append(np.asarray(r.telemetry.base_xyz)[:, :2])
    return np.vstack(parts)


def _figure(name: str, out: Path, progress: Callable[[str], None], draw: Callable[[], Any]) -> str:
    import matplotlib.pyplot as plt

    progress(f"[figures] {name}")
    fig = draw()
    path = out / name
    if not name.endswith(".gif"):
        fig.savefig(path, dpi=90)
    plt.close(fig)
    return str(path)


def write_run_figures(
    scene: Any,
    result: Any,
    sim: Any,
    out: str | Path,
    route_map: Any = None,
    progress: Callable[[str], None] | None = None,
) -> list[str]:
    """Draw the figures of a closed-loop run into ``out``; returns the files written.

    ``route_map.png`` (when ``route_map``, the executive's camera-refined route planner, is
    given), ``traverse.png`` (terrain, executed chassis path from the start, goal),
    ``final_stance.png``, ``telemetry.png`` and ``execution.gif``. Each figure is announced
    through ``progress`` before it is drawn.

    Args:
        scene: the scenario (``terrain``, ``start``, ``goal_xy``).
        result: the ``ExecutiveResult`` (``results``, ``commands``, ``db``, ``success``).
        sim: the simulator after the run (``robot``, ``state()``).
        out: output folder.
        route_map: the refined route planner, or None.
        progress: called with one line per figure (default: silent).

    Raises:
        InvalidInput: ``out`` is not a folder.
    """
    import athlete_opt.viz as viz

    out = Path(out)
    if not out.is_dir():
        raise InvalidInput(f"{out} is not a folder")
    say = progress or (lambda _msg: None)
    terrain = scene.terrain
    executed = _executed_xy(result, (scene.start.x, scene.start.y))
    files = []
    if route_map is not None:
        routes = [t.params["xy"] for t in result.db.tokens(timeline="route", predicate="route")]
        files.append(
            _figure(
                "route_map.png",
                out,
                say,
                lambda: viz.plot_route_history(route_map, routes, executed).figure,
            )
        )

    def traverse() -> Any:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(9, 6))
        viz.plot_terrain(terrain, ax=ax, contours=10)
        ax.plot(executed[:, 0], executed[:, 1], "r-", lw=1.5, label="chassis (executed)")
        ax.plot(*executed[0], "o", color="limegreen", mec="k", ms=9, label="start")
        ax.plot(*scene.goal_xy, "k*", ms=14, label="goal")
        ax.legend(loc="upper right")
        return fig

    files.append(_figure("traverse.png", out, say, traverse))
    final = sim.state()
    st = sim.robot.stance_from_q(final.q, final.contacts)
    files.append(_figure("final_stance.png", out, say, lambda: viz.plot_stance(st, terrain)))
    if result.results:
        files.append(
            _figure(
                "telemetry.png",
                out,
                say,
                lambda: viz.plot_telemetry(result.results, robot=sim.robot),
            )
        )
        speed = max(4.0, result.simulated_time / 40.0)  # at most ~40 s of animation
        outcome = "goal reached" if result.success else f"stopped: {result.message}"

        def gif() -> Any:
            anim = viz.animate_side(
                result.results,
                sim.robot,
                terrain,
                out / "execution.gif",
                fps=5.0,
                speed=speed,
                outcome=outcome,
            )
            return anim._fig

        files.append(_figure("execution.gif", out, say, gif))
    return files
