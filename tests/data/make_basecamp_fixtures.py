"""Capture one move-planner call of a base camp closed loop as a fixture.

``python tests/data/make_basecamp_fixtures.py SEED CALL`` runs ``scenarios.base_camp(seed=
SEED)`` closed loop through the executive (AutoApprove operator, no C-space refinement, as
``benchmarks/bench_basecamp.py`` does; minutes of wall time) and writes move-plan call number
``CALL`` (0-based) as ``basecamp_seedSEED_stuck.json`` (the stance's arrays, the chassis
path, the excluded commands and, in ``exclude_from``, the chassis pose (x, y, yaw) each was
planned to start from) and ``basecamp_seedSEED_stuck_terrain.npz`` (the terrain the call was
given, compressed). ``tests/test_basecamp_stuck.py`` replays seed 3's call 43, captured on
main 33b9b76, where every failed command was handed to the planner run-wide (on later code
the call sees only the failures near it, and the closed loop differs from there on).
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from make_recentre_fixtures import _Captured, _record  # noqa: E402


def capture(seed: int, call: int) -> Path:
    """Run the closed loop of ``seed`` until move-plan call ``call``; the JSON's path."""
    import athlete_opt as ao
    from athlete_opt import scenarios
    from athlete_opt.executive import AutoApprove, Executive
    from athlete_opt.executive.reactors import move as mv

    original = mv.plan_moves
    n = [0]
    out: list[dict] = []

    def recording(ctx, goal, stance, poses):
        mplan = original(ctx, goal, stance, poses)
        if n[0] == call:
            rec = _record(stance, poses, goal.terrain, ctx.failed, ctx.settings.margin, mplan)
            rec["data"]["exclude_from"] = [
                None if p is None else list(p) for p in getattr(ctx, "failed_from", [])
            ]
            out.append(rec)
            raise _Captured
        n[0] += 1
        return mplan

    mv.plan_moves = recording
    robot = ao.robot.AthleteModel.load()
    scene = scenarios.base_camp(seed=seed)
    sim = ao.sim.Simulator(robot, scene.terrain, seed=seed)
    sim.reset(robot.nominal_stance(scene.start, scene.terrain))
    ex = Executive(robot, sim, operator=AutoApprove(), log_path=None, plan_trajectories=False)
    try:
        ex.run(scene.goal_xy, satellite=scene.satellite)
    except _Captured:
        pass
    finally:
        mv.plan_moves = original
    if not out:
        raise SystemExit(f"seed {seed}: the run made fewer than {call + 1} move plans")
    rec = out[0]
    rec["data"].update(seed=seed, call=call)
    path = HERE / f"basecamp_seed{seed}_stuck.json"
    buf = io.BytesIO()
    rec["terrain"].save(buf)
    buf.seek(0)
    with np.load(buf) as fields:
        np.savez_compressed(HERE / f"basecamp_seed{seed}_stuck_terrain.npz", **dict(fields))
    path.write_text(json.dumps(rec["data"], indent=1) + "\n")
    return path


if __name__ == "__main__":
    print(capture(int(sys.argv[1]), int(sys.argv[2])))
