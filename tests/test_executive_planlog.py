"""The plan log's line format (athlete_opt.executive.planlog), checked against its written rules.

The expected lines and hashes are built here with ``json`` and ``hashlib`` from the rules of the
module docstring (canonical JSON, ``{"$float": ...}`` for non-finite numbers, ``h_k =
sha256(h_{k-1} + line_k)``), not by the module's own functions.
"""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest

from athlete_opt.errors import InvalidInput
from athlete_opt.executive.planlog import (
    FORMAT,
    VERSION,
    PlanLogError,
    PlanLogExists,
    TornLogWarning,
    canonical,
    chain,
    decode,
    encode,
    header_hash,
    legacy_events,
    parse,
    read_lines,
    to_line,
)


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def test_non_finite_numbers_and_numpy_values_are_strict_json():
    ev = {
        "b": np.float64(math.nan),
        "a": [math.inf, -math.inf, 1.5],
        "n": np.arange(3),
        "t": (True, np.bool_(False), None, "x"),
        "i": np.int32(7),
    }
    got = encode(ev)
    assert got == {
        "b": {"$float": "nan"},
        "a": [{"$float": "inf"}, {"$float": "-inf"}, 1.5],
        "n": [0, 1, 2],
        "t": [True, False, None, "x"],
        "i": 7,
    }
    assert type(got["i"]) is int and type(got["t"][1]) is bool
    back = decode(json.loads(json.dumps(got)))
    assert math.isnan(back["b"]) and back["a"] == [math.inf, -math.inf, 1.5]


def test_canonical_lines_sort_keys_and_drop_spaces():
    ev = {"z": 1, "a": {"y": [1, 2], "b": "é"}}
    assert canonical(ev) == '{"a":{"b":"\\u00e9","y":[1,2]},"z":1}'
    assert to_line(ev) == canonical(ev)
    # a non-finite number takes the explicit encoding, the same line as encode + canonical
    nan_ev = {"v": math.nan, "w": np.array([1.0, math.inf])}
    assert to_line(nan_ev) == '{"v":{"$float":"nan"},"w":[1.0,{"$float":"inf"}]}'
    with pytest.raises(ValueError):
        canonical({"v": math.nan})  # canonical JSON has no NaN


def test_the_reserved_key_and_unstorable_values_are_refused():
    with pytest.raises(InvalidInput, match="reserved"):
        to_line({"x": {"$float": "nan"}})
    with pytest.raises(InvalidInput, match="strings"):
        encode({1: "a"})
    with pytest.raises(InvalidInput):
        to_line({"x": object()})
    deep: list = []
    for _ in range(5000):
        deep = [deep]
    with pytest.raises(InvalidInput, match="nested"):
        to_line({"x": deep})
    with pytest.raises(ValueError):
        decode({"$float": "NaN"})
    with pytest.raises(ValueError):
        decode({"$float": "nan", "extra": 1})
    with pytest.raises(ValueError):
        parse('{"v":NaN}')  # strict JSON: NaN literals are refused


def test_the_hash_chain_is_sha256_of_the_previous_hash_and_the_line():
    lines = ['{"a":1}', '{"b":2}', '{"c":[1,2]}']
    h = ""
    for line in lines:
        want = _sha(h + line)
        h = chain(h, line)
        assert h == want
    assert len(h) == 64 and int(h, 16) >= 0


def _header() -> str:
    head = {"format": FORMAT, "version": VERSION}
    text = json.dumps(head, sort_keys=True, separators=(",", ":"))
    head["hash"] = _sha(text)
    return json.dumps(head, sort_keys=True, separators=(",", ":"))


def test_a_header_written_by_the_rules_is_accepted_and_an_edited_one_refused(tmp_path):
    p = tmp_path / "plan.log"
    line = _header()
    assert header_hash(line, p) == json.loads(line)["hash"]
    edited = line.replace(f'"version":{VERSION}', f'"version":{VERSION},"x":1')
    with pytest.raises(PlanLogError, match="edited") as err:
        header_hash(edited, p)
    assert err.value.line == 1 and err.value.path == p
    assert str(err.value).startswith(f"{p} line 1: ")
    other = json.dumps({"format": FORMAT, "version": 99, "hash": ""})
    with pytest.raises(PlanLogError, match="version 99"):
        header_hash(other, p)
    with pytest.raises(PlanLogError, match="not an athlete-opt plan log"):
        header_hash('{"format":"something else"}', p)


def test_read_lines_keeps_complete_lines_and_drops_a_torn_tail(tmp_path):
    p = tmp_path / "plan.log"
    body = _header() + "\n" + '{"hash":"ab","k":1}' + "\n"
    p.write_text(body + '{"hash":"cd","k":', encoding="ascii")  # a crash mid-write
    with pytest.warns(TornLogWarning, match="cut short"):
        lines, good = read_lines(p)
    assert lines == body.split("\n")[:2]
    assert good == len(body.encode("ascii"))
    # a last event complete but for its newline is kept
    p.write_text(body + '{"hash":"cd","k":2}', encoding="ascii")
    lines, good = read_lines(p)
    assert lines[-1] == '{"hash":"cd","k":2}' and good == p.stat().st_size


def test_unreadable_logs_say_why(tmp_path):
    empty = tmp_path / "empty.log"
    empty.write_bytes(b"")
    with pytest.raises(PlanLogError, match="empty"):
        read_lines(empty)
    binary = tmp_path / "bin.log"
    binary.write_bytes(b'{"a":1}\n\xff\xfe\n')
    with pytest.raises(PlanLogError, match="not ASCII text at byte 8"):
        read_lines(binary)
    with pytest.raises(PlanLogError, match="cannot read"):
        read_lines(tmp_path / "missing.log")


def test_version_one_logs_are_read_as_their_event_list(tmp_path):
    p = tmp_path / "v1.json"
    events = [{"kind": "post", "x": 1.0}, {"kind": "close", "x": float("nan")}]
    p.write_text(json.dumps({"format": FORMAT, "version": 1, "events": events}), "ascii")
    got = legacy_events(p)
    assert got is not None and got[0] == events[0] and math.isnan(got[1]["x"])
    p.write_text(json.dumps({"format": FORMAT, "version": 1, "events": {}}), "ascii")
    with pytest.raises(PlanLogError, match="events list"):
        legacy_events(p)
    p.write_text(_header() + "\n", "ascii")  # a version-2 log is not a version-1 one
    assert legacy_events(p) is None


def test_the_errors_are_the_librarys():
    assert issubclass(PlanLogError, InvalidInput)
    assert issubclass(PlanLogExists, InvalidInput) and issubclass(PlanLogExists, FileExistsError)
    e = PlanLogError("bad event", None, 3)
    assert str(e) == "plan log event 3: bad event" and e.path is None


def test_every_module_level_name_is_defined_once():
    """A name the module assigns twice (e.g. a constant pasted twice with two docstrings) reads
    as two definitions that can drift apart: each module-level name is bound exactly once."""
    import ast
    from collections import Counter

    import athlete_opt.executive.planlog as planlog

    with open(planlog.__file__, encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    names: Counter[str] = Counter()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names[node.name] += 1
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, ast.Name) and t.id != "__all__":
                    names[t.id] += 1
    assert {n: c for n, c in names.items() if c > 1} == {}
    assert "SYNC_POLICIES" in names and planlog.SYNC_POLICIES == ("flush", "fsync", "none")
