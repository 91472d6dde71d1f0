"""Terrain memory behind the base camp's ridge: phantom-wall heights and the memory's cost.

For each seed of ``scenarios.base_camp`` the simulated robot (its cameras and legs) observes
the 0.9 m ridge from its approach side, 10 m down to 3 m from it in 1 m steps, on a line
``offset`` metres beside the gap's centre line (default -2.5, 0 and 2.5 m). Two memories fuse
the same observations: the old fill (nearest known height, ``camera_height=None``, the
reference measured in the same run) and the line-of-sight fill (the default). Per case:

- the phantom wall: over the filled cells within 3 m behind the rocks that flank the gap (up
  to 9 m from its centre), the height above the truth (mean, 90th percentile, share above
  0.3 m), and along the gap's corridor (5.5 m robot width) the largest height above the truth;
- the cost: CPU (``time.process_time``) and wall time of ``add`` (all observations) and of
  ``local`` on the last observation's window (201 x 201 cells, the executive's map), and the
  ratios new / old measured side by side.

``python benchmarks/bench_terrain_memory.py [SEED ...]`` (default 5 0) prints one JSON line.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

import athlete_opt as ao
from athlete_opt import scenarios
from athlete_opt.executive import TerrainMemory


def _timed(fn, repeat: int = 1):
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(repeat):
        out = fn()
    return out, (time.process_time() - c0) / repeat, (time.perf_counter() - w0) / repeat


def case(robot: ao.AthleteModel, seed: int, offset: float) -> dict:
    """One approach to the ridge of ``base_camp(seed)``, ``offset`` m beside the gap."""
    sc = scenarios.base_camp(seed=seed)
    rx, gy = sc.info["ridge_x"], sc.info["ridge_gap_y"]
    sim = ao.sim.Simulator(robot, sc.terrain, seed=0)
    seen = []
    for x in np.arange(rx - 10.0, rx - 2.9, 1.0):
        sim.reset(robot.nominal_stance(ao.Pose2(float(x), gy + offset, 0.0), sc.terrain))
        seen.append((sim.observe_terrain(), np.asarray(sim.measure().base.translation)))
    last = seen[-1][0]
    xx, yy = np.meshgrid(last.x, last.y)
    tz = np.asarray(sc.terrain.height_at(np.column_stack([xx.ravel(), yy.ravel()])))
    tz = tz.reshape(xx.shape)
    dy = np.abs(yy - gy)
    behind = (xx > rx + 0.65) & (xx < rx + 3.6) & (dy > 3.5) & (dy <= 9.0)
    corridor = (xx > rx - 1.0) & (xx < rx + 3.6) & (dy <= 2.75)
    row: dict = {"seed": seed, "offset": offset}
    for name, height in (("old", None), ("new", 0.35)):
        mem = TerrainMemory(camera_height=height)
        _, add_cpu, add_wall = _timed(lambda m=mem: [m.add(o, v) for o, v in seen])
        local, cpu, wall = _timed(lambda m=mem: m.local(last), repeat=3)
        lz = np.asarray(local.elevation)
        near = behind & mem.filled(local)
        ex = lz[near] - tz[near]
        row[name] = {
            "phantom_cells": int(near.sum()),
            "phantom_mean_m": round(float(ex.mean()), 3),
            "phantom_p90_m": round(float(np.percentile(ex, 90)), 3),
            "phantom_share_above_0.3m": round(float(np.mean(ex > 0.3)), 3),
            "corridor_max_excess_m": round(float((lz[corridor] - tz[corridor]).max()), 3),
            "add_cpu_ms_per_obs": round(1e3 * add_cpu / len(seen), 2),
            "add_wall_ms_per_obs": round(1e3 * add_wall / len(seen), 2),
            "local_cpu_ms": round(1e3 * cpu, 2),
            "local_wall_ms": round(1e3 * wall, 2),
        }
    for key in ("add_cpu_ms_per_obs", "local_cpu_ms"):
        row[f"ratio_{key}"] = round(row["new"][key] / max(row["old"][key], 1e-9), 2)
    return row


def main(argv: list[str]) -> None:
    seeds = [int(a) for a in argv] or [5, 0]
    robot = ao.AthleteModel.load()
    rows = [case(robot, s, off) for s in seeds for off in (-2.5, 0.0, 2.5)]
    print(json.dumps({"bench": "terrain_memory", "cases": rows}))


if __name__ == "__main__":
    main(sys.argv[1:])
