"""The outputs of a closed-loop run: its telemetry file and its figures.

``athlete-opt demo`` writes these into its output folder; :func:`load_run` reads a run folder
back (``athlete-opt view`` shows it).

``telemetry.npz`` holds, one row per sample of the executed commands in time order: ``t``
``(n,)`` [s], ``q`` ``(n, nq)`` (Pinocchio configuration, free-flyer first), ``base_xyz``
``(n, 3)`` [m], ``feet`` ``(n, 6, 3)`` [m], ``contacts`` ``(n, 6)``, ``com`` ``(n, 3)`` [m]
(world frame) and ``command`` ``(n,)`` (index of the executed command the sample belongs to);
per command: ``describe`` (its text), ``status`` (its execution status) and ``t_start``,
``t_end`` [s].
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from athlete_opt.errors import InvalidInput

__all__ = ["RunData", "load_run", "run_footholds", "save_run_telemetry", "write_run_figures"]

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


@dataclass
class RunData:
    """What a closed-loop run left on disk (see :func:`load_run`).

    Attributes:
        path: the run folder.
        terrain: the true terrain (``terrain.npz``), or None.
        telemetry: the arrays of ``telemetry.npz`` (``t``, ``q``, ``feet``, ``contacts``,
            ``com``, ``command``), or None.
        commands: the executed commands' descriptions, in order.
        status: each executed command's outcome (``"ok"``, ``"slipped"``, ...).
        t_start, t_end: each command's interval [s] in the telemetry.
        rationale: why each command was chosen (the move planner's line; "" if unknown).
        routes: the planned routes, ``(n, 2)`` polylines [m], in planning order.
        chassis_goals: the chassis poses ``(x, y, yaw)`` the move planner was sent to.
        summary: ``summary.json`` (empty if absent).
    """

    path: Path
    terrain: Any = None
    telemetry: dict[str, np.ndarray] | None = None
    commands: list[str] = field(default_factory=list)
    status: list[str] = field(default_factory=list)
    t_start: list[float] = field(default_factory=list)
    t_end: list[float] = field(default_factory=list)
    rationale: list[str] = field(default_factory=list)
    routes: list[np.ndarray] = field(default_factory=list)
    chassis_goals: list[tuple[float, float, float]] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        """One line: what the run folder holds."""
        parts = [f"{self.path}: {len(self.commands)} commands", f"{len(self.routes)} routes"]
        if self.telemetry is not None:
            t = self.telemetry["t"]
            parts.append(f"{len(t)} telemetry samples over {t[-1] - t[0]:.1f} s" if len(t) else "")
        if self.terrain is None:
            parts.append("no terrain.npz")
        return ", ".join(p for p in parts if p)


def _rationale_from_log(events: list[dict[str, Any]]) -> tuple[list[str], list[str]]:
    """Executed command texts and their move-planner rationale, from plan-log events.

    The move planner posts its commands (``describe``, ``why``) on the frame and leg timelines,
    then the operator's review goes on the commands timeline, then each executed command; the
    k-th executed command after a review is the k-th posted move of that plan.
    """
    executed: list[str] = []
    why: list[str] = []
    pending: list[str] = []
    batch: list[str] = []
    k = 0
    for ev in events:
        if ev.get("op") != "post":
            continue
        tl, params = ev.get("timeline", ""), ev.get("params") or {}
        if tl == "frame" or tl.startswith("leg"):
            if "why" in params:
                pending.append(str(params["why"]))
        elif tl == "commands" and ev.get("predicate") == "review":
            batch, pending, k = pending, [], 0
        elif tl == "commands" and "describe" in params:
            executed.append(str(params["describe"]))
            why.append(batch[k] if k < len(batch) else "")
            k += 1
    return executed, why


def load_run(path: str | Path) -> RunData:
    """Read a run folder written by ``athlete-opt demo`` (or the path of its plan log).

    Reads ``plan_log.json`` (routes, chassis goals, commands and their rationale) and, when
    present beside it, ``terrain.npz``, ``telemetry.npz`` and ``summary.json``.

    Raises:
        InvalidInput: no such folder or file, or a file is damaged (the message says which).
    """
    from athlete_opt.terrain import Terrain

    p = Path(path)
    if not p.exists():
        raise InvalidInput(
            f"{path}: no such folder or file; give a folder 'athlete-opt demo' wrote"
        )
    folder = p if p.is_dir() else p.parent
    log = p if p.is_file() else folder / "plan_log.json"
    run = RunData(path=folder)
    if not log.is_file():
        raise InvalidInput(f"{folder} has no plan_log.json; give a folder 'athlete-opt demo' wrote")
    from athlete_opt.executive.plandb import replay

    try:
        # the plan log (JSON Lines with a hash chain, or a version-1 document), every event
        # checked by the database's own rules; its PlanLogError is a ValueError, caught below
        events = replay(log).events
        run.commands, run.rationale = _rationale_from_log(events)
        for ev in events:
            if ev.get("op") != "post":
                continue
            params = ev.get("params") or {}
            if ev.get("timeline") == "route" and ev.get("predicate") == "route":
                run.routes.append(np.asarray(params["xy"], dtype=float).reshape(-1, 2))
            elif ev.get("timeline") == "frame" and ev.get("predicate") == "at":
                run.chassis_goals.append(tuple(float(v) for v in params["pose"]))
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InvalidInput(f"{log} is damaged or not a plan log: {exc}") from None
    run.status = ["?"] * len(run.commands)
    try:
        if (folder / "terrain.npz").is_file():
            run.terrain = Terrain.load(folder / "terrain.npz")
        if (folder / "telemetry.npz").is_file():
            with np.load(folder / "telemetry.npz", allow_pickle=False) as data:
                tel = {k: data[k] for k in data.files}
            if len(tel.get("t", ())):
                run.telemetry = tel
            run.commands = [str(s) for s in tel["describe"]]
            run.status = [str(s) for s in tel["status"]]
            run.t_start = [float(v) for v in tel["t_start"]]
            run.t_end = [float(v) for v in tel["t_end"]]
            run.rationale = (run.rationale + [""] * len(run.commands))[: len(run.commands)]
        if (folder / "summary.json").is_file():
            run.summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError) as exc:
        raise InvalidInput(f"{folder}: a run file is damaged: {exc}") from None
    return run


def run_footholds(tel: dict[str, np.ndarray], moved: float = 0.05) -> tuple[np.ndarray, list[int]]:
    """Footholds of an execution: where a lifted foot came down during a command.

    A foothold is the position at the end of command ``c`` of a foot that was out of contact
    at some sample of ``c``, is in contact at its end, and lies more than ``moved`` [m] from
    where it was at the start of ``c``.

    Returns:
        ``(n, 3)`` positions [m] (world frame) and the leg of each.
    """
    feet, legs = [], []
    cmd = np.asarray(tel["command"])
    for c in np.unique(cmd):
        k = np.nonzero(cmd == c)[0]
        k0, k1 = int(k[0]), int(k[-1])
        on = np.asarray(tel["contacts"][k0 : k1 + 1], dtype=bool)
        for leg in range(6):
            shift = np.linalg.norm(tel["feet"][k1, leg] - tel["feet"][k0, leg])
            if not on[:, leg].all() and on[-1, leg] and shift > moved:
                feet.append(np.asarray(tel["feet"][k1, leg], dtype=float))
                legs.append(leg)
    return (np.array(feet) if feet else np.zeros((0, 3))), legs
