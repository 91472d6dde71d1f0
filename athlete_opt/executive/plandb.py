"""The plan database: timelines of tokens shared by the planners (after EUROPA and T-REX).

A *timeline* (``route``, ``chassis``, ``frame``, ``leg0`` … ``leg5``, ``commands``,
``telemetry``) holds *tokens*: a predicate with parameters over an interval, and a status that
moves through ``posted -> planned -> dispatched -> achieved`` or ends ``failed`` /
``disallowed``. Every change is serialized by one lock and appended to the plan log.

The plan log (format version 2) is an audit trail in JSON Lines, one JSON object per line:

- line 1, the header: ``{"format": "athlete-opt plan log", "version": 2, "hash": h0}``;
- then one event per line: ``{"op": "post" | "status" | "params" | "resume", "t": ...,
  ..., "hash": h}``.

Each line is canonical JSON (sorted keys, no spaces, ASCII) and strict: NaN and infinities are
written as ``{"$float": "nan" | "inf" | "-inf"}``, never as the bare ``NaN`` / ``Infinity`` that
strict parsers reject. ``hash`` chains the lines: ``h_k = sha256(h_{k-1} + line_k)`` in hex,
where ``line_k`` is the line without its ``hash`` (``h_{-1}`` is the empty string), so changing,
inserting or deleting a line breaks the chain at that line (the chain is not keyed: it detects
a hand edit, not a forger who recomputes every later hash; dropping lines from the end is not
detectable either, by design, since that is what a crash looks like).

Appending costs O(1) per event: one ``write`` of the whole line to the open file, then a flush
to the operating system (``sync="flush"``, the default: a killed process loses nothing that
:meth:`PlanDatabase.post` returned; a power cut can lose the last events the OS had not written
yet). ``sync="fsync"`` also calls ``os.fsync`` after every line (power-cut safe, about a disk
round trip per event); ``sync="none"`` leaves the flushing to Python's buffer (fastest; a killed
process loses the buffered tail). :meth:`PlanDatabase.close` always flushes and fsyncs.

:func:`replay` rebuilds a database from a log and checks every event against the rules the live
API enforces (known timeline, ids issued in order, an existing parent, no change out of a final
status, well-typed fields, the hash chain); a violation raises :class:`PlanLogError` naming the
line. A torn last line (a crash in the middle of a write) is dropped with a
:class:`TornLogWarning`. ``PlanDatabase(path)`` refuses an existing file
(:class:`PlanLogExists`, the file is left untouched); ``PlanDatabase(path, resume=True)`` loads
it, drops a torn last line from the file, appends a ``resume`` event and carries on.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from athlete_opt.errors import InvalidInput, UnknownName
from athlete_opt.executive.planlog import (
    FORMAT,
    RESERVED,
    SYNC_POLICIES,
    VERSION,
    PlanLogError,
    PlanLogExists,
    TornLogWarning,
    canonical,
    chain,
    decode,
    header_hash,
    legacy_events,
    parse,
    read_lines,
    to_line,
)

__all__ = [
    "FORMAT",
    "SYNC_POLICIES",
    "TIMELINES",
    "VERSION",
    "PlanDatabase",
    "PlanLogError",
    "PlanLogExists",
    "Token",
    "TokenStatus",
    "TornLogWarning",
    "replay",
]

#: The timelines of the ATHLETE plan database and the reactor that owns each.
TIMELINES: dict[str, str] = {
    "route": "route",
    "chassis": "chassis",
    "frame": "move",
    **{f"leg{i}": "move" for i in range(6)},
    "commands": "cspace",
    "telemetry": "cspace",
}

_MAX_ID = 2**53  # ids beyond this are not exact in every JSON reader
_OPS = ("post", "status", "params", "resume")
_POST_KEYS = ("timeline", "predicate", "params", "owner", "parent", "start", "end", "status")


class TokenStatus(StrEnum):
    """Life cycle of a token."""

    POSTED = "posted"  # a goal posted by the planner above
    PLANNED = "planned"  # the owner has a plan that achieves it
    DISPATCHED = "dispatched"  # sent to the level below / to the robot
    ACHIEVED = "achieved"
    FAILED = "failed"  # the level below could not achieve it
    DISALLOWED = "disallowed"  # removed from the plan and not to be planned again


_FINAL = {TokenStatus.ACHIEVED, TokenStatus.FAILED, TokenStatus.DISALLOWED}
_STATUS_NAMES = [s.value for s in TokenStatus]


@dataclass
class Token:
    """A predicate on a timeline over ``[start, end]``.

    Attributes:
        id: unique, increasing.
        timeline: the timeline's name.
        predicate: e.g. ``"at"``, ``"goto"``, ``"step"``, ``"state"``.
        params: JSON-safe parameters.
        status: :class:`TokenStatus`.
        owner: the reactor that posted it.
        parent: id of the token this one refines (a goal from the level above), or None.
        start, end: planned interval [s] (mission time), None if not scheduled.
        reason: why the status last changed.
        history: (time, status, reason) of every change.
    """

    id: int
    timeline: str
    predicate: str
    params: dict[str, Any]
    status: TokenStatus
    owner: str
    parent: int | None = None
    start: float | None = None
    end: float | None = None
    reason: str = ""
    history: list[tuple[float, str, str]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict."""
        d = asdict(self)
        d["status"] = self.status.value
        d["history"] = [list(h) for h in self.history]
        return d

    @property
    def final(self) -> bool:
        """True when the status can no longer change (achieved, failed, disallowed)."""
        return self.status in _FINAL


# ---------------------------------------------------------------------- event rules
def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_id(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 0 < v < _MAX_ID


def _status_of(value: Any) -> TokenStatus:
    try:
        return TokenStatus(value)
    except ValueError:
        raise UnknownName("token status", value, _STATUS_NAMES) from None


def _check_transition(tok: Token, status: TokenStatus) -> None:
    """The live API's rule: a final status never changes (setting it again is a no-op)."""
    if tok.status in _FINAL and tok.status is not status:
        raise InvalidInput(
            f"token {tok.id} is already {tok.status.value}; post a new token instead"
        )


def _require(cond: bool, message: str) -> None:
    if not cond:
        raise InvalidInput(message)


def _check_event(ev: Any, tokens: dict[int, Token], next_id: int) -> None:
    """Raise :class:`InvalidInput` if ``ev`` is not an event the live API could have made."""
    _require(isinstance(ev, dict), f"an event must be a JSON object, got {type(ev).__name__}")
    op = ev.get("op")
    _require(op in _OPS, f"unknown event op {op!r}; valid ops: {', '.join(_OPS)}")
    _require(_is_number(ev.get("t")), f"event time t must be a number, got {ev.get('t')!r}")
    if op == "resume":
        return
    _require(
        _is_id(ev.get("id")), f"token id must be an integer in [1, 2**53), got {ev.get('id')!r}"
    )
    tid = ev["id"]
    if op == "post":
        missing = [k for k in _POST_KEYS if k not in ev]
        _require(not missing, f"a post event needs {', '.join(missing)}")
        _require(tid not in tokens, f"token {tid} is posted twice")
        _require(tid == next_id, f"token id {tid} out of order: the next id is {next_id}")
        if ev.get("timeline") not in TIMELINES:
            raise UnknownName("timeline", ev.get("timeline"), list(TIMELINES))
        for key in ("predicate", "owner"):
            _require(isinstance(ev.get(key), str), f"{key} must be a string, got {ev.get(key)!r}")
        _require(isinstance(ev.get("params"), dict), "params must be a JSON object")
        parent = ev.get("parent")
        _require(
            parent is None or (_is_id(parent) and parent in tokens),
            f"unknown parent token {parent!r}",
        )
        for key in ("start", "end"):
            v = ev.get(key)
            _require(v is None or _is_number(v), f"{key} must be a number or null, got {v!r}")
        _status_of(ev.get("status"))
        return
    _require(tid in tokens, f"no token with id {tid}")
    _require(isinstance(ev.get("reason", ""), str), "reason must be a string")
    if op == "status":
        _check_transition(tokens[tid], _status_of(ev.get("status")))
    else:  # params
        _require(isinstance(ev.get("params"), dict), "params must be a JSON object")


# ---------------------------------------------------------------------- the database
class PlanDatabase:
    """Timelines of tokens with serialized access and an append-only JSON Lines log.

    Args:
        log_path: the log file (None: in memory only). A new file is created; an existing one
            is refused unless ``resume``.
        clock: mission clock [s] (defaults to wall time since creation); the executive passes
            the simulator's clock so that a log is reproducible.
        resume: load an existing log (validated as :func:`replay` does), record a ``resume``
            event and append to it. A path that does not exist yet starts a new log.
        sync: ``"flush"`` (default), ``"fsync"`` or ``"none"``: see the module docstring.

    Raises:
        PlanLogExists: ``log_path`` exists and ``resume`` is False (the file is not touched).
        PlanLogError: ``resume`` on a file that is not a valid version-2 plan log.
        InvalidInput: ``log_path`` is a directory or cannot be created; an unknown ``sync``.
    """

    def __init__(
        self,
        log_path: str | Path | None = None,
        clock: Callable[[], float] | None = None,
        resume: bool = False,
        sync: str = "flush",
    ) -> None:
        if sync not in SYNC_POLICIES:
            raise UnknownName("sync policy", sync, list(SYNC_POLICIES))
        self._lock = threading.RLock()
        self._tokens: dict[int, Token] = {}
        self._events: list[dict[str, Any]] = []
        self._next = 1
        self._hash = ""
        self._file: Any = None
        self.sync = sync
        self.resumed = False
        self.log_path = Path(log_path) if log_path is not None else None
        t0 = time.monotonic()
        self._clock = clock or (lambda: time.monotonic() - t0)
        if self.log_path is not None:
            self._open(bool(resume))

    def _open(self, resume: bool) -> None:
        path = self.log_path
        assert path is not None
        if path.is_dir():
            raise InvalidInput(f"log_path {path} is a directory; give a file name inside it")
        if path.exists() and not resume:
            raise PlanLogExists(
                f"plan log {path} exists; pass resume=True to continue it, or choose a new path "
                "(the file was left untouched)"
            )
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InvalidInput(f"cannot create the folder of log_path {path}: {exc}") from exc
        if path.exists():
            lines, good_bytes = read_lines(path)
            self._hash = _load_into(self, lines, path)
            with open(path, "r+b") as f:
                if good_bytes < f.seek(0, os.SEEK_END):  # a torn last line: cut it off
                    f.truncate(good_bytes)
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":  # a complete last line without its newline
                    f.write(b"\n")
            self._file = open(path, "a", encoding="ascii")  # noqa: SIM115 - lives with the db
            self.resumed = True
            self._append({"op": "resume", "t": self._time(), "events": len(self._events)})
            return
        try:
            self._file = open(path, "x", encoding="ascii")  # noqa: SIM115 - lives with the db
        except OSError as exc:
            raise InvalidInput(f"cannot create plan log {path}: {exc}") from exc
        header = {"format": FORMAT, "version": VERSION}
        text = canonical(header)
        self._hash = chain("", text)
        self._write(canonical({**header, "hash": self._hash}))

    # ------------------------------------------------------------------ changes
    def post(
        self,
        timeline: str,
        predicate: str,
        params: dict[str, Any] | None = None,
        owner: str = "",
        parent: int | None = None,
        start: float | None = None,
        end: float | None = None,
        status: TokenStatus | str = TokenStatus.POSTED,
    ) -> Token:
        """Add a token; returns it.

        The stored parameters are what the log holds (tuples become lists, numpy numbers
        Python numbers), so a replayed database equals the live one.

        Raises:
            UnknownName: an unknown timeline or status.
            InvalidInput: params not JSON-serializable (or nested too deep), an unknown parent,
                non-numeric start / end.
        """
        if timeline not in TIMELINES:
            raise UnknownName("timeline", timeline, list(TIMELINES))
        status = _status_of(status)
        if params is not None and not isinstance(params, dict):
            raise InvalidInput(f"token params must be a dict, got {type(params).__name__}")
        for key, v in (("start", start), ("end", end)):
            if v is not None and not _is_number(v):
                raise InvalidInput(f"{key} must be a number [s] or None, got {v!r}")
        with self._lock:
            if parent is not None and parent not in self._tokens:
                raise InvalidInput(f"unknown parent token {parent}")
            ev = {
                "op": "post",
                "t": self._time(),
                "id": self._next,
                "timeline": timeline,
                "predicate": str(predicate),
                "params": dict(params or {}),
                "owner": str(owner),
                "parent": parent,
                "start": None if start is None else float(start),
                "end": None if end is None else float(end),
                "status": status.value,
            }
            return self._commit(ev)

    def set_status(self, token_id: int, status: TokenStatus | str, reason: str = "") -> Token:
        """Change a token's status (final statuses cannot change again).

        Raises:
            InvalidInput: unknown token, or a change out of a final status.
            UnknownName: an unknown status.
        """
        status = _status_of(status)
        with self._lock:
            _check_transition(self.get(token_id), status)
            ev = {
                "op": "status",
                "t": self._time(),
                "id": token_id,
                "status": status.value,
                "reason": str(reason),
            }
            return self._commit(ev)

    def update_params(self, token_id: int, params: dict[str, Any], reason: str = "") -> Token:
        """Merge ``params`` into a token's parameters (e.g. an operator's edit).

        Raises:
            InvalidInput: unknown token, params not a JSON-serializable dict.
        """
        if not isinstance(params, dict):
            raise InvalidInput(f"token params must be a dict, got {type(params).__name__}")
        with self._lock:
            self.get(token_id)
            ev = {
                "op": "params",
                "t": self._time(),
                "id": token_id,
                "params": dict(params),
                "reason": str(reason),
            }
            return self._commit(ev)

    def close(self) -> None:
        """Flush and fsync the log and close it (further changes raise InvalidInput)."""
        with self._lock:
            if self._file is not None and not self._file.closed:
                self._file.flush()
                os.fsync(self._file.fileno())
                self._file.close()

    def sync_now(self) -> None:
        """Flush and fsync the log (e.g. at the end of a run), keeping it open."""
        with self._lock:
            if self._file is not None and not self._file.closed:
                self._file.flush()
                os.fsync(self._file.fileno())

    def __del__(self) -> None:
        f = getattr(self, "_file", None)
        if f is not None and not f.closed:
            f.close()  # flushed already (unless sync="none", where close flushes)

    def __enter__(self) -> PlanDatabase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ queries
    def get(self, token_id: int) -> Token:
        """The token with that id.

        Raises:
            InvalidInput: no such token.
        """
        with self._lock:
            if token_id not in self._tokens:
                raise InvalidInput(f"no token with id {token_id}")
            return self._tokens[token_id]

    def tokens(
        self,
        timeline: str | None = None,
        status: TokenStatus | Iterable[TokenStatus] | None = None,
        predicate: str | None = None,
        parent: int | None = None,
    ) -> list[Token]:
        """Tokens in id order, filtered."""
        if status is not None and not isinstance(status, (set, list, tuple, frozenset)):
            status = {TokenStatus(status)}
        with self._lock:
            out = []
            for tok in self._tokens.values():
                if timeline is not None and tok.timeline != timeline:
                    continue
                if status is not None and tok.status not in status:
                    continue
                if predicate is not None and tok.predicate != predicate:
                    continue
                if parent is not None and tok.parent != parent:
                    continue
                out.append(tok)
            return out

    def children(self, token_id: int) -> list[Token]:
        """Tokens that refine ``token_id``."""
        return self.tokens(parent=token_id)

    @property
    def events(self) -> list[dict[str, Any]]:
        """The event log (a copy; without the hash chain)."""
        with self._lock:
            return [dict(e) for e in self._events]

    @property
    def head_hash(self) -> str:
        """The hash of the last line written ('' for a database without a log)."""
        return self._hash

    def snapshot(self) -> dict[str, Any]:
        """JSON-safe state of every token (for comparisons and reports)."""
        with self._lock:
            return {str(k): v.to_dict() for k, v in sorted(self._tokens.items())}

    def __len__(self) -> int:
        return len(self._tokens)

    # ------------------------------------------------------------------ internals
    def _time(self) -> float:
        return float(self._clock())

    def _commit(self, ev: dict[str, Any]) -> Token:
        """Normalize ``ev`` through the log's JSON, append it, then apply it."""
        text = to_line(ev)
        parsed = json.loads(text)
        ev = decode(parsed) if RESERVED in text else parsed
        if self.log_path is not None:
            self._append_text(text)
        self._events.append(ev)
        return self._apply(ev)

    def _append(self, ev: dict[str, Any]) -> None:
        text = to_line(ev)
        self._append_text(text)
        self._events.append(decode(json.loads(text)))

    def _append_text(self, text: str) -> None:
        if self._file is None or self._file.closed:
            raise InvalidInput(f"the plan log {self.log_path} is closed")
        self._hash = chain(self._hash, text)
        self._write(text[:-1] + f',"hash":"{self._hash}"}}')

    def _write(self, line: str) -> None:
        self._file.write(line + "\n")
        if self.sync != "none":
            self._file.flush()
        if self.sync == "fsync":
            os.fsync(self._file.fileno())

    def _apply(self, ev: dict[str, Any]) -> Token | None:
        """Apply a checked event to the tokens."""
        op = ev["op"]
        if op == "resume":
            return None
        if op == "post":
            tok = Token(
                id=ev["id"],
                timeline=ev["timeline"],
                predicate=ev["predicate"],
                params=dict(ev["params"]),
                status=TokenStatus(ev["status"]),
                owner=ev["owner"],
                parent=ev["parent"],
                start=ev["start"],
                end=ev["end"],
                history=[(ev["t"], ev["status"], "posted")],
            )
            self._tokens[tok.id] = tok
            self._next = max(self._next, tok.id + 1)
            return tok
        tok = self._tokens[ev["id"]]
        if op == "status":
            tok.status = TokenStatus(ev["status"])
            tok.reason = ev.get("reason", "")
            tok.history.append((ev["t"], ev["status"], tok.reason))
        else:  # params
            tok.params.update(ev["params"])
            tok.history.append((ev["t"], "edited", ev.get("reason", "")))
        return tok


# ---------------------------------------------------------------------- reading logs
def _load_into(db: PlanDatabase, lines: list[str], path: Path) -> str:
    """Check the lines of a version-2 log and apply their events to ``db``; the last hash.

    Raises:
        PlanLogError: naming the first bad line.
    """
    prev = header_hash(lines[0], path)
    for n, line in enumerate(lines[1:], start=2):
        try:
            obj = parse(line)
        except RecursionError:
            raise PlanLogError("nested too deeply", path, n) from None
        except ValueError as exc:  # JSONDecodeError, a 5000-digit number, NaN
            raise PlanLogError(f"not valid strict JSON: {exc}", path, n) from None
        if not isinstance(obj, dict) or not isinstance(obj.get("hash"), str):
            raise PlanLogError("not an event line (a JSON object with a hash)", path, n)
        h = obj.pop("hash")
        if h != chain(prev, canonical(obj)):
            raise PlanLogError(
                "hash chain broken: this line (or one before it) was edited, inserted or "
                "deleted after it was written",
                path,
                n,
            )
        prev = h
        _checked_apply(db, obj, path, n)
    return prev


def _checked_apply(db: PlanDatabase, obj: Any, path: Path | None, n: int) -> dict[str, Any]:
    """Check one event against the live rules and apply it to ``db``; the decoded event."""
    try:
        ev = decode(obj)
        _check_event(ev, db._tokens, db._next)
    except InvalidInput as exc:
        raise PlanLogError(str(exc), path, n) from None
    except (ValueError, TypeError, RecursionError) as exc:
        raise PlanLogError(f"malformed event: {exc}", path, n) from None
    db._apply(ev)
    db._events.append(ev)
    return ev


def replay(log: str | Path | list[dict[str, Any]]) -> PlanDatabase:
    """Rebuild a database from a log file (or its list of events), checking every event.

    A version-2 file (JSON Lines) is checked line by line, hash chain included; a version-1
    file (one JSON document, no hash chain, written by athlete-opt before 0.2) is read with the
    same event rules. A list of events (e.g. ``db.events``) has no chain to check.

    Raises:
        PlanLogError: the file is not a plan log, or names the first line (event) that breaks
            a rule the live API enforces.

    Warns:
        TornLogWarning: the last line was cut short by a crash and was ignored.
    """
    db = PlanDatabase()
    if isinstance(log, (str, Path)):
        path = Path(log)
        if path.is_dir():
            raise PlanLogError("is a directory, not a plan log", path)
        legacy = legacy_events(path) if path.is_file() else None
        if legacy is None:
            lines, _ = read_lines(path)
            db._hash = _load_into(db, lines, path)
            return db
        for n, ev in enumerate(legacy, start=1):
            _checked_apply(db, ev, path, n)
        return db
    if not isinstance(log, (list, tuple)):
        raise PlanLogError(f"replay takes a path or a list of events, got {type(log).__name__}")
    for n, ev in enumerate(log, start=1):
        _checked_apply(db, ev, None, n)
    return db
