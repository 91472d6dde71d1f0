"""Capture the stances where a base camp closed loop has a drifted sensor it cannot re-zero.

``python tests/data/make_unload_fixtures.py SEED [EVENT]`` runs ``scenarios.base_camp(seed=
SEED)`` closed loop through the executive (AutoApprove operator, no C-space refinement, as
``benchmarks/bench_basecamp.py`` does; minutes of wall time) and records each time the
executive finds a drifted force sensor (past ``recalibrate_drift``, from the joint torques)
that the stance cannot spare (:func:`athlete_opt.executive.reactors.cspace.cannot_spare` at
``SPARE_UTILIZATION``), and the refusal the rule stops the run at. Event number ``EVENT``
(default: the last one before the run ends) is written as ``unload_seedSEED.json`` (the
robot's joint angles and contacts, the simulator's sensor biases, the drifted legs and the
executive's verdict) and ``unload_seedSEED_terrain.npz`` (the camera terrain the executive had
then, compressed). ``tests/test_executive_unload.py`` replays them: the chassis shift that
unloads the due leg, checked by the force model and by a real simulator placed there. Every
event's summary is printed as one JSON line.
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _event(ctx, sim, kind: str, legs, why: str) -> dict:
    state = ctx.state()
    return {
        "kind": kind,
        "command": len(ctx.executed),
        "q": np.asarray(state.q, dtype=float).tolist(),
        "contacts": [bool(c) for c in state.contacts],
        "bias": np.asarray(sim.faults.bias, dtype=float).tolist(),
        "legs": [int(i) for i in legs],
        "why": why,
        "terrain": ctx.local,
    }


def run(seed: int, distance: float = 120.0) -> tuple[list[dict], object]:
    """The closed loop of ``seed`` with every unspared drift recorded; (events, result)."""
    import athlete_opt as ao
    from athlete_opt import scenarios
    from athlete_opt.executive import AutoApprove, Executive
    from athlete_opt.executive.reactors import cspace
    from athlete_opt.executive.signals import Stuck

    events: list[dict] = []
    maintain, recalibrate = cspace.maintain, cspace.recalibrate
    robot = ao.robot.AthleteModel.load()
    scene = scenarios.base_camp(seed=seed, distance=distance)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))

    def recording_maintain(ctx, ftok):
        due = [i for i, _ in cspace.drifted_legs(ctx)]
        why = {i: cspace.cannot_spare(ctx, (i,)) for i in due}
        stuck = [i for i in due if why[i]]
        if stuck:
            events.append(_event(ctx, sim, "unspared", stuck, why[stuck[0]]))
            print(json.dumps({k: v for k, v in events[-1].items() if k in _SHORT}), flush=True)
        return maintain(ctx, ftok)

    def recording_recalibrate(ctx, ftok, legs=()):
        before = len(events)
        try:
            return recalibrate(ctx, ftok, legs)
        except Stuck as exc:
            events.insert(before, _event(ctx, sim, "refused", legs, str(exc)))
            print(json.dumps({k: v for k, v in events[before].items() if k in _SHORT}), flush=True)
            raise

    cspace.maintain, cspace.recalibrate = recording_maintain, recording_recalibrate
    try:
        ex = Executive(robot, sim, operator=AutoApprove(), log_path=None, plan_trajectories=False)
        result = ex.run(scene.goal_xy, satellite=scene.satellite)
    finally:
        cspace.maintain, cspace.recalibrate = maintain, recalibrate
    return events, result


_SHORT = ("kind", "command", "legs", "why", "bias")


def write(seed: int, event: dict, where: Path = HERE, name: str = "") -> Path:
    """Write ``event`` as the fixture of ``seed`` (in ``where``); the JSON's path."""
    name = name or f"unload_seed{seed}"
    data = {k: v for k, v in event.items() if k != "terrain"}
    data["seed"] = seed
    buf = io.BytesIO()
    event["terrain"].save(buf)  # Terrain.save's fields, compressed (Terrain.load reads both)
    buf.seek(0)
    with np.load(buf) as fields:
        np.savez_compressed(where / f"{name}_terrain.npz", **dict(fields))
    out = where / f"{name}.json"
    out.write_text(json.dumps(data, indent=1) + "\n")
    return out


if __name__ == "__main__":
    seed = int(sys.argv[1])
    events, result = run(seed)
    print(result.summary() if hasattr(result, "summary") else result, flush=True)
    if not events:
        raise SystemExit(f"seed {seed}: no unspared drift")
    if len(sys.argv) > 3:  # keep every event in a scratch folder to choose from
        scratch = Path(sys.argv[3])
        scratch.mkdir(parents=True, exist_ok=True)
        for k, ev in enumerate(events):
            write(seed, ev, scratch, f"seed{seed}_event{k}")
    k = int(sys.argv[2]) if len(sys.argv) > 2 else -1
    print(write(seed, events[k]))
