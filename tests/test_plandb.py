"""Plan database: timelines, status life cycle, the JSON Lines audit log, replay, resume."""

from __future__ import annotations

import hashlib
import json
import math
import multiprocessing as mp
import os
import signal
import threading
import time
import warnings

import pytest

from athlete_opt.errors import AthleteOptError, InvalidInput, UnknownName
from athlete_opt.executive.plandb import (
    PlanDatabase,
    PlanLogError,
    PlanLogExists,
    TokenStatus,
    TornLogWarning,
    replay,
)


def strict(line):
    """Parse one line as strict JSON (NaN / Infinity refused), independently of plandb."""

    def refuse(c):
        raise ValueError(c)

    return json.loads(line, parse_constant=refuse)


def canonical(obj):
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def write_chain(path, header, events):
    """Write a log by the documented format: canonical lines, h_k = sha256(h_{k-1} + line)."""
    prev, out = "", []
    for obj in [header, *events]:
        text = canonical(obj)
        prev = hashlib.sha256((prev + text).encode()).hexdigest()
        out.append(canonical({**obj, "hash": prev}))
    path.write_text("\n".join(out) + "\n")


HEADER = {"format": "athlete-opt plan log", "version": 2}


def post(i, parent=None, timeline="frame", status="posted", **kw):
    ev = {
        "op": "post",
        "t": float(i),
        "id": i,
        "timeline": timeline,
        "predicate": "at",
        "params": {},
        "owner": "chassis",
        "parent": parent,
        "start": None,
        "end": None,
        "status": status,
    }
    ev.update(kw)
    return ev


def status(i, s, t=9.0):
    return {"op": "status", "t": t, "id": i, "status": s, "reason": "test"}


def test_post_status_and_replay(tmp_path):
    log = tmp_path / "plan.jsonl"
    db = PlanDatabase(log)
    r = db.post("route", "goto", {"goal": (10.0, 0.0), "cost": math.inf}, owner="operator")
    c = db.post("chassis", "at", {"pose": [2.0, 0.0, 0.0]}, owner="route", parent=r.id)
    db.set_status(c.id, TokenStatus.PLANNED, "chassis plan found")
    db.set_status(c.id, "failed", "move planner stuck")
    db.update_params(r.id, {"goal": [12.0, float("nan")]}, "operator edit")
    assert db.get(c.id).status is TokenStatus.FAILED
    assert [t.id for t in db.children(r.id)] == [c.id]
    assert (
        db.tokens(timeline="chassis", status=TokenStatus.FAILED)[0].reason == "move planner stuck"
    )
    # the log on disk replays to the same database (the tuple is stored as the log's list)
    assert db.get(r.id).params["cost"] == math.inf
    again = replay(log)
    assert again.snapshot().keys() == db.snapshot().keys()
    assert again.get(c.id).to_dict() == db.get(c.id).to_dict()
    assert math.isnan(again.get(r.id).params["goal"][1])
    # JSON Lines: a header and one line per event, every line strict JSON, non-finite explicit
    lines = log.read_text().splitlines()
    assert len(lines) == 1 + 5
    docs = [strict(ln) for ln in lines]
    assert docs[0]["format"] == "athlete-opt plan log" and docs[0]["version"] == 2
    assert [d["op"] for d in docs[1:]] == ["post", "post", "status", "status", "params"]
    assert docs[1]["params"]["cost"] == {"$float": "inf"}
    assert docs[5]["params"]["goal"][1] == {"$float": "nan"}


def test_each_append_adds_one_line_and_never_rewrites(tmp_path):
    # O(1) per event: the bytes already written stay as they are, one line is added
    log = tmp_path / "plan.jsonl"
    db = PlanDatabase(log)
    before = log.read_bytes()
    for k in range(30):
        db.post("telemetry", "state", {"k": k})
        now = log.read_bytes()
        assert now.startswith(before) and now.count(b"\n") == before.count(b"\n") + 1
        before = now


def test_the_hash_chain_detects_a_hand_edit(tmp_path):
    log = tmp_path / "plan.jsonl"
    db = PlanDatabase(log)
    t = db.post("frame", "at", {"x": 1.0})
    db.set_status(t.id, "planned", "ok")
    db.post("frame", "at", {"x": 2.0})
    lines = log.read_text().splitlines()
    lines[2] = lines[2].replace('"planned"', '"achieved"')  # a plausible edit
    log.write_text("\n".join(lines) + "\n")
    with pytest.raises(PlanLogError, match="hash chain") as info:
        replay(log)
    assert info.value.line == 3
    # deleting a line breaks the chain at the next one
    db2 = PlanDatabase(tmp_path / "b.jsonl")
    for k in range(3):
        db2.post("frame", "at", {"k": k})
    raw = (tmp_path / "b.jsonl").read_text().splitlines()
    (tmp_path / "b.jsonl").write_text("\n".join([raw[0], raw[1], raw[3]]) + "\n")
    with pytest.raises(PlanLogError) as info:
        replay(tmp_path / "b.jsonl")
    assert info.value.line == 3


def test_an_independently_written_log_replays(tmp_path):
    # the format as documented, written without plandb, is accepted
    log = tmp_path / "plan.jsonl"
    write_chain(log, HEADER, [post(1), post(2, parent=1), status(2, "achieved")])
    db = replay(log)
    assert len(db) == 2 and db.get(2).status is TokenStatus.ACHIEVED and db.get(2).parent == 1


BAD = {
    # name: (events after the header, 1-based line of the fault)
    "events is not a list": None,
    "missing op": ([post(1), {"t": 1.0, "id": 1}], 3),
    "status of an unknown id": ([post(1), status(7, "achieved")], 3),
    "status exploded": ([post(1), status(1, "exploded")], 3),
    "params not a dict": ([post(1, params=[1, 2])], 2),
    "update with non-dict params": ([post(1), {"op": "params", "t": 1.0, "id": 1, "params": 5}], 3),
    "achieved set back to posted": ([post(1), status(1, "achieved"), status(1, "posted")], 4),
    "duplicate id": ([post(1), post(1)], 3),
    "id out of order": ([post(1), post(5)], 3),
    "parent that does not exist": ([post(1, parent=42)], 2),
    "unknown timeline": ([post(1, timeline="kitchen")], 2),
    "boolean id": ([post(True)], 2),
    "time is a string": ([post(1, t="noon")], 2),
    "missing fields": ([{"op": "post", "t": 0.0, "id": 1}], 2),
    "bad non-finite code": ([post(1, params={"x": {"$float": "big"}})], 2),
}


@pytest.mark.parametrize("name", list(BAD))
def test_replay_rejects_what_the_api_forbids(tmp_path, name):
    log = tmp_path / "plan.jsonl"
    if BAD[name] is None:  # a version-1 document with events = 5
        log.write_text(json.dumps({"format": "athlete-opt plan log", "version": 1, "events": 5}))
        with pytest.raises(PlanLogError, match="events"):
            replay(log)
        return
    events, line = BAD[name]
    write_chain(log, HEADER, events)  # a valid chain: only the rules can catch it
    with pytest.raises(PlanLogError) as info:
        replay(log)
    assert info.value.line == line, str(info.value)
    assert f"line {line}" in str(info.value)
    # the same events as a list are refused with the event's index
    with pytest.raises(PlanLogError) as info:
        replay(events)
    assert info.value.line == line - 1


def test_replay_rejects_malformed_files(tmp_path):
    log = tmp_path / "plan.jsonl"
    head = canonical({**HEADER, "hash": hashlib.sha256(canonical(HEADER).encode()).hexdigest()})
    cases = {
        "deep nesting": head + "\n" + "[" * 100_000 + "]" * 100_000 + "\n",
        "5000-digit id": head + "\n" + '{"id":' + "9" * 5000 + ',"hash":"x"}\n',
        "bare NaN": head + '\n{"op":"post","t":NaN,"hash":"x"}\n',
        "a list line": head + "\n[1, 2]\n",
    }
    for name, text in cases.items():
        log.write_text(text)
        with pytest.raises(PlanLogError) as info:
            replay(log)
        assert info.value.line == 2, name
    for text, match in (
        ("", "empty"),
        ('{"format":"athlete-opt plan log","version":7,"hash":"x"}\n', "version 7"),
        ("hello\n", "not an athlete-opt plan log"),
    ):
        log.write_text(text)
        with pytest.raises(PlanLogError, match=match):
            replay(log)
    log.write_bytes(b"\xff\xfe")
    with pytest.raises(PlanLogError):
        replay(log)
    with pytest.raises(PlanLogError):
        replay(tmp_path)
    with pytest.raises(PlanLogError):
        replay(__file__)
    with pytest.raises(PlanLogError):
        replay(5)  # type: ignore[arg-type]
    assert issubclass(PlanLogError, AthleteOptError)


def test_a_torn_last_line_is_dropped_with_a_warning(tmp_path):
    log = tmp_path / "plan.jsonl"
    db = PlanDatabase(log)
    for k in range(5):
        db.post("telemetry", "state", {"k": k})
    db.close()
    data = log.read_bytes()
    log.write_bytes(data[:-20])  # the last write cut short
    with pytest.warns(TornLogWarning, match="line 6"):
        again = replay(log)
    assert [t.params["k"] for t in again.tokens()] == [0, 1, 2, 3]
    # resume cuts the torn line off and appends after the last complete one
    with pytest.warns(TornLogWarning):
        db = PlanDatabase(log, resume=True)
    db.post("telemetry", "state", {"k": 99})
    db.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        final = replay(log)
    assert [t.params["k"] for t in final.tokens()] == [0, 1, 2, 3, 99]
    assert [t.id for t in final.tokens()] == [1, 2, 3, 4, 5]


def test_an_existing_log_is_refused_untouched_and_resumed_on_request(tmp_path):
    log = tmp_path / "plan.jsonl"
    db = PlanDatabase(log)
    g = db.post("route", "goto", {"goal": [1.0, 2.0]}, owner="operator")
    db.set_status(g.id, "planned")
    db.close()
    before = log.read_bytes()
    with pytest.raises(PlanLogExists, match="resume=True"):
        PlanDatabase(log)
    assert log.read_bytes() == before
    assert issubclass(PlanLogExists, InvalidInput)
    db = PlanDatabase(log, resume=True)
    assert db.resumed and db.get(g.id).status is TokenStatus.PLANNED
    assert log.read_bytes().startswith(before)  # appended, not rewritten
    t = db.post("chassis", "at", {}, parent=g.id)
    assert t.id == 2  # ids go on where the log stopped
    with pytest.raises(InvalidInput, match="already achieved"):
        db.set_status(g.id, "achieved")
        db.set_status(g.id, "posted")
    db.close()
    again = replay(log)
    assert again.snapshot() == db.snapshot()
    assert [e["op"] for e in again.events].count("resume") == 1
    # resume on a path that does not exist starts a new log
    fresh = PlanDatabase(tmp_path / "new.jsonl", resume=True)
    assert not fresh.resumed and len(fresh) == 0
    # resume on a damaged log refuses it and leaves it as it was
    lines = log.read_text().splitlines()
    lines[1] = lines[1].replace("1.0", "3.0")
    log.write_text("\n".join(lines) + "\n")
    damaged = log.read_bytes()
    with pytest.raises(PlanLogError, match="line 2"):
        PlanDatabase(log, resume=True)
    assert log.read_bytes() == damaged


def test_final_status_is_final():
    db = PlanDatabase()
    t = db.post("frame", "at", {})
    db.set_status(t.id, TokenStatus.ACHIEVED)
    with pytest.raises(InvalidInput, match="already achieved"):
        db.set_status(t.id, TokenStatus.FAILED)
    db.set_status(t.id, TokenStatus.ACHIEVED)  # the same final status again: allowed


def test_bad_input(tmp_path):
    db = PlanDatabase()
    with pytest.raises(UnknownName, match="valid timelines"):
        db.post("nope", "at")
    with pytest.raises(InvalidInput):
        db.post("frame", "at", {"x": object()})
    with pytest.raises(InvalidInput):
        db.post("frame", "at", {"$float": "nan"})
    with pytest.raises(InvalidInput):
        db.post("frame", "at", parent=99)
    with pytest.raises(InvalidInput):
        db.post("frame", "at", [1, 2])  # type: ignore[arg-type]
    with pytest.raises(InvalidInput):
        db.post("frame", "at", start="soon")  # type: ignore[arg-type]
    deep: list = []
    for _ in range(100_000):
        deep = [deep]
    with pytest.raises(InvalidInput, match="nested"):
        db.post("frame", "at", {"x": deep})
    with pytest.raises(UnknownName):
        db.set_status(db.post("frame", "at").id, "exploded")
    with pytest.raises(InvalidInput):
        db.get(5000)
    with pytest.raises(UnknownName):
        PlanDatabase(sync="sometimes")
    assert len(db) == 1  # nothing half-posted
    # a directory as the log: a typed error, nothing written beside it
    with pytest.raises(InvalidInput, match="directory"):
        PlanDatabase(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_serialized_access_from_threads(tmp_path):
    db = PlanDatabase(tmp_path / "plan.jsonl")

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
    assert replay(tmp_path / "plan.jsonl").snapshot() == db.snapshot()


def _writer(path):
    db = PlanDatabase(path)
    i = 0
    while True:  # killed by the parent
        db.post("telemetry", "state", {"i": i, "pad": "x" * (i % 500)})
        i += 1


@pytest.mark.parametrize("sync", ["flush"])
def test_killed_run_leaves_a_valid_log(tmp_path, sync):
    log = tmp_path / "plan.jsonl"
    p = mp.get_context("fork").Process(target=_writer, args=(log,))
    p.start()
    deadline = time.time() + 20
    while time.time() < deadline:
        if log.exists() and log.read_bytes().count(b"\n") > 200:
            break
        time.sleep(0.02)
    os.kill(p.pid, signal.SIGKILL)
    p.join()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TornLogWarning)  # the kill may land mid-line
        db = replay(log)
    assert len(db) > 200
    assert [t.params["i"] for t in db.tokens()] == list(range(len(db)))


def test_legacy_version_1_logs_replay(tmp_path):
    log = tmp_path / "old.json"
    doc = {"format": "athlete-opt plan log", "version": 1, "events": [post(1), post(2, 1)]}
    log.write_text(json.dumps(doc))
    assert len(replay(log)) == 2
    doc["events"].append(status(1, "exploded"))
    log.write_text(json.dumps(doc))
    with pytest.raises(PlanLogError, match="event 3|line 3"):
        replay(log)
