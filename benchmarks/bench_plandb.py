"""Plan-log appends at 2000 events: the JSON Lines log against rewriting the whole file.

Each event is a ``post`` of a telemetry token (the executive's most frequent event). Figures:
the time of one append at the start (events 1-100) and at the end (events 1901-2000) of a
2000-event log, for each sync policy of :class:`~athlete_opt.executive.plandb.PlanDatabase`
(``none``, ``flush`` the default, ``fsync``); ``replay`` of the 2000-event log; and, as the
reference measured in the same run, the version-1 log's way of appending (the whole event list
rewritten to a temporary file, fsynced and renamed over the log after every event), whose cost
per event grows with the log: it is timed (``REF_REPEATS`` appends each) on a log of 50 events
and on one of 1950 events (running all 2000 would take minutes).
The machine is shared: the figures move by +-30 % between runs; compare the ratios.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

from athlete_opt.executive.plandb import PlanDatabase, replay

N = 2000
REF_REPEATS = 20
WINDOW = 100


def params(i: int) -> dict:
    return {"t": 0.5 * i, "base": [0.01 * i, 0.0, 0.62], "contacts": [True] * 6, "status": "ok"}


def time_db(path: Path, sync: str) -> dict:
    db = PlanDatabase(path, clock=lambda: 0.0, sync=sync)
    times = []
    for i in range(N):
        t0 = time.perf_counter()
        db.post("telemetry", "state", params(i), owner="cspace", status="achieved")
        times.append(time.perf_counter() - t0)
    db.close()
    return {
        "first_us": 1e6 * sum(times[:WINDOW]) / WINDOW,
        "last_us": 1e6 * sum(times[-WINDOW:]) / WINDOW,
        "total_s": sum(times),
    }


def time_rewrite(path: Path, n: int) -> float:
    """Per-event time [us] of the version-1 append (the whole document rewritten atomically,
    with fsync) when the log holds ``n`` events: the mean of ``REF_REPEATS`` appends."""
    events = [{"op": "post", "t": 0.0, "id": i + 1, "params": params(i)} for i in range(n)]
    times = []
    for _ in range(REF_REPEATS):
        t0 = time.perf_counter()
        events.append(events[-1])
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w") as f:
            json.dump({"format": "athlete-opt plan log", "version": 1, "events": events}, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        times.append(time.perf_counter() - t0)
        events.pop()
    return 1e6 * sum(times) / len(times)


def main() -> int:
    out: dict = {"events": N}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        for sync in ("none", "flush", "fsync"):
            out[f"jsonl_{sync}"] = time_db(d / f"{sync}.jsonl", sync)
        t0 = time.perf_counter()
        db = replay(d / "flush.jsonl")
        out["replay_2000_s"] = time.perf_counter() - t0
        assert len(db) == N
        out["rewrite_v1_reference"] = {
            "first_us": time_rewrite(d / "v1.json", WINDOW // 2),
            "last_us": time_rewrite(d / "v1.json", N - WINDOW // 2),
        }
    ref = out["rewrite_v1_reference"]["last_us"]
    for sync in ("none", "flush", "fsync"):
        r = out[f"jsonl_{sync}"]
        r["growth_last_over_first"] = r["last_us"] / r["first_us"]
        r["speedup_vs_v1_at_2000"] = ref / r["last_us"]
    out = json.loads(json.dumps(out), parse_float=lambda s: round(float(s), 4))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
