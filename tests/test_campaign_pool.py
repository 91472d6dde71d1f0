"""Warm workers (athlete_opt.campaign.pool): one robot per process, every run handed back.

In process: a worker loads the real robot once and serves runs with it; ``first_line`` is an
exception's type and first line. On a local Ray (slow: Ray's start-up): a pool of warm workers
returns one row per run, from at most one process per CPU, with the robot loaded once per
process; a worker whose constructor raises is retried once, then its runs' rows name the
constructor's exception.
"""

from __future__ import annotations

import os

import pytest

from athlete_opt.campaign import CampaignSpec
from athlete_opt.campaign.pool import (
    DIED,
    WarmWorker,
    creation_error,
    first_line,
    pool_size,
    stream_warm,
)
from athlete_opt.robot import AthleteModel

SPEC = {"scenarios": [{"name": "boulder_field", "params": {"length": 2.0}}], "seeds": [0, 1, 2]}


def test_first_line_is_the_type_and_the_first_line_of_the_message():
    assert first_line(ValueError("bad value\nmore detail\n")) == "ValueError: bad value"
    assert first_line(KeyError()) == "KeyError"
    assert first_line(RuntimeError("  \n ")) == "RuntimeError"
    assert first_line(OSError("  padded  ")) == "OSError: padded"


def test_a_warm_worker_loads_the_robot_once_and_serves_runs_with_it():
    seen = []

    def record(run, terrain, satellite, robot):
        seen.append((run, terrain, satellite, robot))
        return {"run_id": run.run_id, "nv": robot.model.nv}

    w = WarmWorker(record)
    assert isinstance(w.robot, AthleteModel) and w.robot.model.nv == 48
    assert w.setup_time > 0.0 and w.runs == 0
    runs = CampaignSpec.from_dict(SPEC).runs()
    rows = [w.run(runs[0]), w.run(runs[1], "terrain", "satellite")]
    assert rows == [{"run_id": runs[0].run_id, "nv": 48}, {"run_id": runs[1].run_id, "nv": 48}]
    assert [s[1:3] for s in seen] == [(None, None), ("terrain", "satellite")]
    assert seen[0][3] is seen[1][3] is w.robot  # the same robot object for every run
    assert w.info() == {"pid": os.getpid(), "setup_time_s": w.setup_time, "runs": 2}


@pytest.mark.slow
def test_a_warm_pool_returns_every_run_from_at_most_one_process_per_cpu():
    ray = pytest.importorskip("ray")
    from athlete_opt.campaign import RayStartFailed, start_ray

    try:
        started = start_ray(num_cpus=2, attempts=3)
    except RayStartFailed as exc:
        pytest.skip(f"Ray could not start on this (overloaded?) machine: {exc}")

    def row_of_worker(run, terrain, satellite, robot):  # a closure: Ray ships it by value
        return {"run_id": run.run_id, "pid": os.getpid(), "robot": id(robot)}

    try:
        assert pool_size(ray, 100) == int(ray.cluster_resources()["CPU"])
        assert pool_size(ray, 1) == 1
        runs = CampaignSpec.from_dict({**SPEC, "seeds": list(range(5))}).runs()
        rows: list[dict] = []
        stream_warm(ray, runs, rows.append, {}, fn=row_of_worker, size=2)
        assert all("status" not in r for r in rows), rows[0]  # no error rows: every run ran
        assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in runs)
        pids = {r["pid"] for r in rows}
        assert 1 <= len(pids) <= 2 and os.getpid() not in pids
        # one robot per process, loaded once: every run of a process saw the same one
        assert len({(r["pid"], r["robot"]) for r in rows}) == len(pids)
    finally:
        if started:
            ray.shutdown()


def test_an_error_that_is_not_a_failed_constructor_names_none():
    assert creation_error(RuntimeError("  File x\nValueError: y")) is None


@pytest.mark.slow
def test_a_worker_whose_constructor_raises_is_recorded_with_that_exception():
    """The constructor fails in every worker process (as a missing robot file would): each run
    is tried on a new worker, tried once more, then gets a ``worker_died`` row whose error is the
    constructor's own exception (type and first line), not only Ray's "the actor died"."""
    ray = pytest.importorskip("ray")
    from athlete_opt.campaign import RayStartFailed, start_ray

    try:
        started = start_ray(num_cpus=2, attempts=3)
    except RayStartFailed as exc:
        pytest.skip(f"Ray could not start on this (overloaded?) machine: {exc}")

    class NoRobot(WarmWorker):  # defined here: Ray ships the class by value
        def __init__(self, fn=None):
            raise FileNotFoundError("robot description /nowhere/athlete.urdf\nsecond line")

    try:
        runs = CampaignSpec.from_dict({**SPEC, "seeds": [0, 1]}).runs()
        rows: list[dict] = []
        stream_warm(ray, runs, rows.append, {}, size=1, worker=NoRobot)
        assert sorted(r["run_id"] for r in rows) == sorted(r.run_id for r in runs)
        for row in rows:
            assert row["status"] == "worker_died" and row["success"] is False
            assert row["error"] == (
                f"{DIED}: its constructor raised FileNotFoundError: robot description "
                "/nowhere/athlete.urdf"
            )
    finally:
        if started:
            ray.shutdown()
