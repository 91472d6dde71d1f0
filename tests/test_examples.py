"""The examples run headless, write their outputs, and match their committed references."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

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


def test_boulder_field_example(tmp_path):
    proc = run("boulder_field.py", tmp_path, "--check", "--no-figures")
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and all(summary["final_contacts"])
    assert summary["max_torque_ratio"] <= 1.0


@pytest.mark.slow
def test_base_camp_example_replans_at_the_ridge(tmp_path):
    # the satellite map misses the rock ridge at x = 60 m: the cameras see it, the chassis
    # planner fails in front of it, the route planner reroutes, and the robot gets past it
    proc = run("base_camp.py", tmp_path, "--no-figures")
    assert proc.returncode in (0, 1), proc.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["replan_causes"].get("route:goal_failed", 0) >= 1
    assert summary["final_base_xyz"][0] > 63.0
    assert all(summary["final_contacts"])
