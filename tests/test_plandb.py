"""Plan database: timelines, status life cycle, atomic log, replay."""

from __future__ import annotations

import json
import multiprocessing as mp
import threading

import pytest

from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.executive.plandb import PlanDatabase, TokenStatus, replay


def test_post_status_and_replay(tmp_path):
    log = tmp_path / "plan.json"
    db = PlanDatabase(log)
    r = db.post("route", "goto", {"goal": [10.0, 0.0]}, owner="operator")
    c = db.post("chassis", "at", {"pose": [2.0, 0.0, 0.0]}, owner="route", parent=r.id)
    db.set_status(c.id, TokenStatus.PLANNED, "chassis plan found")
    db.set_status(c.id, "failed", "move planner stuck")
    db.update_params(r.id, {"goal": [12.0, 1.0]}, "operator edit")
    assert db.get(c.id).status is TokenStatus.FAILED
    assert [t.id for t in db.children(r.id)] == [c.id]
    assert (
        db.tokens(timeline="chassis", status=TokenStatus.FAILED)[0].reason == "move planner stuck"
    )
    # the log on disk replays to the same database
    again = replay(log)
    assert again.snapshot() == db.snapshot()
    doc = json.loads(log.read_text())
    assert len(doc["events"]) == 5


def test_final_status_is_final():
    db = PlanDatabase()
    t = db.post("frame", "at", {})
    db.set_status(t.id, TokenStatus.ACHIEVED)
    with pytest.raises(InvalidInput, match="already achieved"):
        db.set_status(t.id, TokenStatus.FAILED)


def test_bad_input():
    db = PlanDatabase()
    with pytest.raises(UnknownName, match="valid timelines"):
        db.post("nope", "at")
    with pytest.raises(InvalidInput):
        db.post("frame", "at", {"x": object()})
    with pytest.raises(InvalidInput):
        db.post("frame", "at", parent=99)
    with pytest.raises(InvalidInput):
        db.get(5)
    with pytest.raises(InvalidInput):
        replay(__file__)


def test_serialized_access_from_threads():
    db = PlanDatabase()

    def work(k):
        for j in range(50):
            t = db.post("telemetry", "state", {"k": k, "j": j})
            db.set_status(t.id, TokenStatus.ACHIEVED)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(db) == 200
    assert sorted(t.id for t in db.tokens()) == list(range(1, 201))
    assert replay(db.events).snapshot() == db.snapshot()


def _writer(path):
    db = PlanDatabase(path)
    i = 0
    while True:  # killed by the parent
        db.post("telemetry", "state", {"i": i})
        i += 1


def test_killed_run_leaves_a_valid_log(tmp_path):
    log = tmp_path / "plan.json"
    p = mp.get_context("fork").Process(target=_writer, args=(log,))
    p.start()
    import time

    deadline = time.time() + 10
    while time.time() < deadline:
        if log.exists() and len(json.loads(log.read_text())["events"]) > 20:
            break
        time.sleep(0.05)
    p.kill()
    p.join()
    db = replay(log)  # must parse: the log is replaced atomically
    assert len(db) > 20
    assert [t.params["i"] for t in db.tokens()] == list(range(len(db)))
