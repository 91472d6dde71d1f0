"""The plan database: timelines of tokens shared by the planners (after EUROPA and T-REX).

A *timeline* (``route``, ``chassis``, ``frame``, ``leg0`` … ``leg5``, ``commands``,
``telemetry``) holds *tokens*: a predicate with parameters over an interval, and a status that
moves through ``posted -> planned -> dispatched -> achieved`` or ends ``failed`` /
``disallowed``. Every change is serialized by one lock and appended to an event log that is
written atomically (temporary file + ``os.replace``) after the change, so a crashed run loses
nothing and :func:`replay` rebuilds the same database from the log.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

from athlete_opt.errors import InvalidInput, UnknownName

__all__ = ["TIMELINES", "PlanDatabase", "Token", "TokenStatus", "replay"]

#: The timelines of the ATHLETE plan database and the reactor that owns each.
TIMELINES: dict[str, str] = {
    "route": "route",
    "chassis": "chassis",
    "frame": "move",
    **{f"leg{i}": "move" for i in range(6)},
    "commands": "cspace",
    "telemetry": "cspace",
}


class TokenStatus(StrEnum):
    """Life cycle of a token."""

    POSTED = "posted"  # a goal posted by the planner above
    PLANNED = "planned"  # the owner has a plan that achieves it
    DISPATCHED = "dispatched"  # sent to the level below / to the robot
    ACHIEVED = "achieved"
    FAILED = "failed"  # the level below could not achieve it
    DISALLOWED = "disallowed"  # removed from the plan and not to be planned again


_FINAL = {TokenStatus.ACHIEVED, TokenStatus.FAILED, TokenStatus.DISALLOWED}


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


class PlanDatabase:
    """Timelines of tokens with serialized access and an atomic JSON event log.

    Args:
        log_path: where the log is written after every change (None: in memory only).
        clock: mission clock [s] (defaults to wall time since creation); the executive passes
            the simulator's clock so that a log is reproducible.
    """

    def __init__(self, log_path: str | Path | None = None, clock: Any = None) -> None:
        self._lock = threading.RLock()
        self._tokens: dict[int, Token] = {}
        self._events: list[dict[str, Any]] = []
        self._next = 1
        self.log_path = Path(log_path) if log_path is not None else None
        t0 = time.monotonic()
        self._clock = clock or (lambda: time.monotonic() - t0)
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._flush()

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
        status: TokenStatus = TokenStatus.POSTED,
    ) -> Token:
        """Add a token; returns it.

        Raises:
            UnknownName: an unknown timeline.
            InvalidInput: params not JSON-serializable, or an unknown parent.
        """
        if timeline not in TIMELINES:
            raise UnknownName("timeline", timeline, list(TIMELINES))
        params = dict(params or {})
        try:
            json.dumps(params)
        except TypeError as exc:
            raise InvalidInput(f"token params must be JSON-serializable: {exc}") from exc
        with self._lock:
            if parent is not None and parent not in self._tokens:
                raise InvalidInput(f"unknown parent token {parent}")
            ev = {
                "op": "post",
                "t": self._clock(),
                "id": self._next,
                "timeline": timeline,
                "predicate": predicate,
                "params": params,
                "owner": owner,
                "parent": parent,
                "start": start,
                "end": end,
                "status": TokenStatus(status).value,
            }
            tok = self._apply(ev)
            self._record(ev)
            return tok

    def set_status(self, token_id: int, status: TokenStatus | str, reason: str = "") -> Token:
        """Change a token's status (final statuses cannot change again).

        Raises:
            InvalidInput: unknown token, or a change out of a final status.
        """
        status = TokenStatus(status)
        with self._lock:
            tok = self.get(token_id)
            if tok.status in _FINAL and tok.status is not status:
                raise InvalidInput(
                    f"token {token_id} is already {tok.status.value}; post a new token instead"
                )
            ev = {
                "op": "status",
                "t": self._clock(),
                "id": token_id,
                "status": status.value,
                "reason": reason,
            }
            self._apply(ev)
            self._record(ev)
            return tok

    def update_params(self, token_id: int, params: dict[str, Any], reason: str = "") -> Token:
        """Merge ``params`` into a token's parameters (e.g. an operator's edit)."""
        json.dumps(params)
        with self._lock:
            self.get(token_id)
            ev = {
                "op": "params",
                "t": self._clock(),
                "id": token_id,
                "params": params,
                "reason": reason,
            }
            tok = self._apply(ev)
            self._record(ev)
            return tok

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
        """The event log (a copy)."""
        with self._lock:
            return [dict(e) for e in self._events]

    def snapshot(self) -> dict[str, Any]:
        """JSON-safe state of every token (for comparisons and reports)."""
        with self._lock:
            return {str(k): v.to_dict() for k, v in sorted(self._tokens.items())}

    def __len__(self) -> int:
        return len(self._tokens)

    # ------------------------------------------------------------------ internals
    def _apply(self, ev: dict[str, Any]) -> Token:
        op = ev["op"]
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
            tok.reason = ev["reason"]
            tok.history.append((ev["t"], ev["status"], ev["reason"]))
        elif op == "params":
            tok.params.update(ev["params"])
            tok.history.append((ev["t"], "edited", ev.get("reason", "")))
        else:
            raise InvalidInput(f"unknown event op {op!r} in the plan log")
        return tok

    def _record(self, ev: dict[str, Any]) -> None:
        self._events.append(ev)
        self._flush()

    def _flush(self) -> None:
        if self.log_path is None:
            return
        tmp = self.log_path.with_name(self.log_path.name + ".tmp")
        doc = {"format": "athlete-opt plan log", "version": 1, "events": self._events}
        with open(tmp, "w") as f:
            json.dump(doc, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.log_path)


def replay(log: str | Path | list[dict[str, Any]]) -> PlanDatabase:
    """Rebuild a database from a log file (or its list of events).

    Raises:
        InvalidInput: the file is not a plan log.
    """
    if isinstance(log, (str, Path)):
        try:
            doc = json.loads(Path(log).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise InvalidInput(f"cannot read plan log {log}: {exc}") from exc
        if not isinstance(doc, dict) or "events" not in doc:
            raise InvalidInput(f"{log} is not an athlete-opt plan log")
        events = doc["events"]
    else:
        events = list(log)
    db = PlanDatabase()
    with db._lock:
        for ev in events:
            db._apply(ev)
            db._events.append(dict(ev))
    return db
