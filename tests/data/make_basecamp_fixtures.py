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

from make_recentre_fixtures import _record, run_until  # noqa: E402


def capture(seed: int, call: int) -> Path:
    """Run the closed loop of ``seed`` until move-plan call ``call``; the JSON's path."""

    def pick(ctx, goal, stance, poses, mplan, k):
        if k != call:
            return None
        rec = _record(stance, poses, goal.terrain, ctx.failed, ctx.settings.margin, mplan)
        rec["data"]["exclude_from"] = [
            None if p is None else list(p) for p in getattr(ctx, "failed_from", [])
        ]
        return rec

    rec = run_until(seed, pick)
    if rec is None:
        raise SystemExit(f"seed {seed}: the run made fewer than {call + 1} move plans")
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
