"""One closed-loop run of a campaign, as a row: what a Ray worker executes.

:func:`execute_run` builds the scenario, the robot, the simulator and the executive (public
API only), drives the robot to the goal and returns a JSON-safe row. It never raises for a run
that goes wrong: a typed error of athlete-opt (a bad option value, a goal off the map) becomes
the row's ``error``, and so does any other exception (with its traceback), so that one broken
run never stops a campaign of hundreds.
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from typing import Any

import numpy as np

from athlete_opt.campaign.spec import TERRAIN, RunSpec, scenario_builders
from athlete_opt.errors import AthleteOptError

__all__ = ["ROW_FIELDS", "error_row", "execute_run"]

#: the keys of every row of ``results.jsonl`` (in this order)
ROW_FIELDS = (
    "run_id",
    "scenario",
    "name",
    "params",
    "seed",
    "success",
    "status",
    "message",
    "error",
    "commands",
    "n_commands",
    "distance_m",
    "simulated_time_s",
    "wall_time_s",
    "planning_time_s",
    "replans",
    "min_margin_m",
    "max_torque_ratio",
    "distance_to_goal_m",
    "started_at",
    "ended_at",
    "host",
    "pid",
)


def _base_row(run: RunSpec) -> dict[str, Any]:
    return {
        "run_id": run.run_id,
        "scenario": run.scenario.key,
        "name": run.scenario.name,
        "params": run.scenario.params,
        "seed": run.seed,
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


def error_row(
    run: RunSpec, status: str, error: str, wall_time: float = 0.0, started_at: float | None = None
) -> dict[str, Any]:
    """The row of a run that produced no result (``success: false`` with its error)."""
    now = time.time()
    row = _base_row(run)
    row.update(
        {
            "success": False,
            "status": status,
            "message": error,
            "error": error,
            "commands": {},
            "n_commands": 0,
            "distance_m": None,
            "simulated_time_s": None,
            "wall_time_s": round(wall_time, 3),
            "planning_time_s": {},
            "replans": {},
            "min_margin_m": None,
            "max_torque_ratio": None,
            "distance_to_goal_m": None,
            "started_at": round(now - wall_time if started_at is None else started_at, 3),
            "ended_at": round(now, 3),
        }
    )
    return {k: row[k] for k in ROW_FIELDS}


def _build(run: RunSpec, terrain: Any = None, satellite: Any = None) -> Any:
    """The scenario of ``run`` (a :class:`~athlete_opt.scenarios.Scenario`).

    ``terrain`` / ``satellite``: the already loaded terrains of a ``terrain`` scenario (the
    driver ships them to the workers, so that the files need not exist on every node).
    """
    from athlete_opt.geometry import Pose2
    from athlete_opt.scenarios import Scenario
    from athlete_opt.terrain import Terrain

    spec = run.scenario
    if spec.name == TERRAIN:
        p = spec.params
        if terrain is None:
            terrain = Terrain.load(p["path"])
        if satellite is None and p.get("satellite"):
            satellite = Terrain.load(p["satellite"])
        return Scenario(
            name=spec.key,
            terrain=terrain,
            start=Pose2(*p["start"]),
            goal_xy=(float(p["goal"][0]), float(p["goal"][1])),
            satellite=satellite,
            description=f"terrain {p.get('path', '')}",
        )
    kwargs = dict(spec.params)
    if spec.takes_seed:
        kwargs["seed"] = run.seed
    return scenario_builders()[spec.name](**kwargs)


def _path_length(start_xy: np.ndarray, results: list[Any]) -> float:
    """Length [m] of the chassis path through the state after each command (world xy)."""
    pts = [start_xy] + [np.asarray(r.state.q[:2], dtype=float) for r in results]
    return float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:], strict=True)))


def _closed_loop(run: RunSpec, terrain: Any, satellite: Any, robot: Any) -> dict[str, Any]:
    import athlete_opt as ao
    from athlete_opt.executive import AutoApprove, Executive

    scene = _build(run, terrain, satellite)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=run.seed, **run.sim)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    start_xy = np.asarray(sim.state().q[:2], dtype=float)
    ex = Executive(robot, sim, operator=AutoApprove(), log_path=None, **run.executive)
    result = ex.run(scene.goal_xy, satellite=scene.satellite)
    final_xy = np.asarray(sim.state().q[:2], dtype=float)
    kinds: dict[str, int] = {}
    for c in result.commands:
        kinds[c.kind] = kinds.get(c.kind, 0) + 1
    causes: dict[str, int] = {}
    for r in result.replans:
        causes[f"{r.level}:{r.cause}"] = causes.get(f"{r.level}:{r.cause}", 0) + 1
    margin = result.min_margin
    return {
        "success": bool(result.success),
        "status": result.status.value,
        "message": result.message,
        "error": None,
        "commands": kinds,
        "n_commands": len(result.commands),
        "distance_m": round(_path_length(start_xy, result.results), 4),
        "simulated_time_s": round(float(result.simulated_time), 3),
        "planning_time_s": {k: round(float(v), 4) for k, v in result.planning_time.items()},
        "replans": causes,
        "min_margin_m": round(float(margin), 4) if math.isfinite(margin) else None,
        "max_torque_ratio": round(float(result.max_torque_ratio), 4),
        "distance_to_goal_m": round(float(np.linalg.norm(final_xy - scene.goal_xy)), 4),
    }


def execute_run(
    run: RunSpec, terrain: Any = None, satellite: Any = None, robot: Any = None
) -> dict[str, Any]:
    """Run ``run`` closed loop (AutoApprove operator) and return its row.

    Args:
        run: the run.
        terrain: for a ``terrain`` scenario, its terrain already loaded (else read from
            ``params.path``).
        satellite: likewise for ``params.satellite``.
        robot: the :class:`~athlete_opt.robot.AthleteModel` to use (a warm worker's, loaded
            once); None loads it.

    Returns:
        The row (keys :data:`ROW_FIELDS`; ``started_at`` / ``ended_at`` in UNIX seconds,
        ``wall_time_s`` of the run itself, without the worker's imports and robot load):
        ``success``, ``status`` and
        ``message`` from the executive, or ``success: false``, ``status: "error"`` and
        ``error`` (the typed error's message; for any other exception its type, message and
        traceback, status ``"crashed"``) when the run raised.
    """
    # the modules and the robot first: a fresh worker's set-up is not the run's wall time
    import athlete_opt.executive  # noqa: F401
    import athlete_opt.sim  # noqa: F401

    started, t0 = time.time(), time.perf_counter()
    try:
        if robot is None:
            from athlete_opt.robot import AthleteModel

            robot = AthleteModel.load()
            started, t0 = time.time(), time.perf_counter()
        measured = _closed_loop(run, terrain, satellite, robot)
    except AthleteOptError as exc:
        text = f"{type(exc).__name__}: {exc}"
        return error_row(run, "error", text, time.perf_counter() - t0, started)
    except Exception as exc:  # noqa: BLE001 - a bug in one run must not stop the campaign
        text = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=8)}"
        return error_row(run, "crashed", text, time.perf_counter() - t0, started)
    row = _base_row(run)
    row.update(measured)
    row["wall_time_s"] = round(time.perf_counter() - t0, 3)
    row["started_at"] = round(started, 3)
    row["ended_at"] = round(time.time(), 3)
    return {k: row[k] for k in ROW_FIELDS}
