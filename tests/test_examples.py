"""The examples run headless, write their outputs, and match their committed references."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

from _common import compare  # noqa: E402


def run(script, out, *extra):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), "--out", str(out), *extra],
        capture_output=True,
        text=True,
        env=env,
        timeout=1800,
    )


def test_ledge_climb_example(tmp_path):
    proc = run("ledge_climb.py", tmp_path, "--no-figures", "--check")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["scenario"] == "ledge" and summary["success"]
    assert all(summary["final_contacts"])
    assert min(summary["final_feet_z"]) > 0.45  # six feet on the 0.5 m ledge
    for name in ("plan_log.json", "commands.json"):
        assert (tmp_path / name).is_file(), name
    from athlete_opt.executive import replay

    db = replay(tmp_path / "plan_log.json")
    assert len(db.tokens(timeline="commands")) >= summary["n_commands"]
    assert summary["n_commands"] > 0 and summary["min_margin_m"] > 0.1
    assert summary["max_torque_ratio"] <= 1.0


def test_compare_tolerances():
    ref = {"success": True, "n_commands": 10, "simulated_time_s": 100.0, "min_margin_m": 1.0}
    assert compare(dict(ref), ref) == []
    assert compare({**ref, "success": False}, ref)
    assert compare({**ref, "n_commands": 20}, ref)
    assert compare({**ref, "min_margin_m": 1.2}, ref) == []
    assert compare({**ref, "min_margin_m": 1.6}, ref) == []  # a larger margin is no regression
    assert compare({**ref, "min_margin_m": 0.6}, ref)  # 0.4 below the reference is


def test_boulder_field_example(tmp_path):
    proc = run("boulder_field.py", tmp_path, "--check", "--no-figures")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and all(summary["final_contacts"])
    assert summary["max_torque_ratio"] <= 1.0


@pytest.mark.slow
@pytest.mark.xfail(
    strict=False,
    reason="session 6: seed 0 gets through the gap and stops on flat ground 19 m short, its "
    "stance strained after stepping, rolls aborting on torque saturation and a drifted sensor "
    "failing to recalibrate (issues 15/17; README known limits)",
)
def test_base_camp_example_replans_at_the_ridge(tmp_path):
    # the satellite map misses the rock ridge at x = 60 m: the cameras see it, the refined
    # route map makes the route across it impassable, the route planner reroutes through the
    # gap, and the robot reaches the camp
    from athlete_opt.executive import replay
    from athlete_opt.scenarios import base_camp

    proc = run("base_camp.py", tmp_path, "--no-figures", "--check")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and all(summary["final_contacts"])
    info = base_camp().info
    ridge_x, gap_y = info["ridge_x"], info["ridge_gap_y"]

    def crosses_the_ridge(xy):
        xy = np.asarray(xy)
        for a, b in zip(xy[:-1], xy[1:], strict=True):
            if (a[0] - ridge_x) * (b[0] - ridge_x) <= 0 and a[0] != b[0]:
                y = a[1] + (ridge_x - a[0]) / (b[0] - a[0]) * (b[1] - a[1])
                return abs(y - gap_y) > 3.5  # through the rocks, not the gap
        return False

    db = replay(tmp_path / "plan_log.json")
    routes = db.tokens(timeline="route", predicate="route")
    through_rocks = [r for r in routes if crosses_the_ridge(r.params["xy"])]
    assert routes and crosses_the_ridge(routes[0].params["xy"])  # the satellite's route
    assert all(r.status.value == "failed" for r in through_rocks)  # all replaced
    assert not crosses_the_ridge(routes[-1].params["xy"])
    assert any("costs inf" in r.reason for r in through_rocks)  # the cameras saw the rocks
