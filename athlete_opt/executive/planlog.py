"""The plan log's format: strict JSON Lines with a hash chain (see :mod:`.plandb`).

Line 1 is the header ``{"format": "athlete-opt plan log", "version": 2, "hash": h0}``; every
other line is one event with its ``hash``. Lines are canonical JSON (sorted keys, no spaces,
ASCII); NaN and infinities are written ``{"$float": "nan" | "inf" | "-inf"}``;
``h_k = sha256(h_{k-1} + line_k)`` over the line without its hash (``h_{-1} = ""``). This module
writes and reads lines; the rules the events obey are the plan database's.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from athlete_opt.errors import InvalidInput

__all__ = [
    "FORMAT",
    "PlanLogError",
    "PlanLogExists",
    "RESERVED",
    "SYNC_POLICIES",
    "TornLogWarning",
    "VERSION",
    "canonical",
    "chain",
    "decode",
    "encode",
    "header_hash",
    "legacy_events",
    "parse",
    "read_lines",
    "to_line",
]

FORMAT = "athlete-opt plan log"
VERSION = 2
#: How each appended line reaches the disk (see :mod:`athlete_opt.executive.plandb`).
SYNC_POLICIES = ("flush", "fsync", "none")


class PlanLogError(InvalidInput):
    """A plan log that is not valid: unreadable, malformed, or an event the API forbids.

    Attributes:
        path: the log file (None for a list of events).
        line: 1-based line of the offending event (for a list of events: its 1-based index),
            or None when the file as a whole is at fault.
    """

    def __init__(self, message: str, path: str | Path | None = None, line: int | None = None):
        self.path = None if path is None else Path(path)
        self.line = line
        where = str(self.path) if self.path is not None else "plan log"
        if line is not None:
            where += f" line {line}" if self.path is not None else f" event {line}"
        super().__init__(f"{where}: {message}")


class PlanLogExists(InvalidInput, FileExistsError):
    """The log file exists and ``resume`` was not asked for (the file is left untouched)."""


class TornLogWarning(UserWarning):
    """The last line of a plan log was cut short (a crash mid-write) and was dropped."""


def encode(obj: Any) -> Any:
    """``obj`` as strict-JSON-native data: non-finite floats become ``{"$float": ...}``.

    numpy scalars and arrays become Python numbers and lists; tuples become lists.

    Raises:
        InvalidInput: anything JSON cannot hold, a non-string key, the reserved key
            ``"$float"``, or nesting deeper than Python's recursion limit.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isfinite(v):
            return v
        return {"$float": "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")}
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            if not isinstance(k, str):
                raise InvalidInput(f"plan log keys must be strings, got {k!r}")
            if k == "$float":
                raise InvalidInput('"$float" is reserved in the plan log (non-finite numbers)')
            out[k] = encode(v)
        return out
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [encode(v) for v in (obj.tolist() if isinstance(obj, np.ndarray) else obj)]
    raise InvalidInput(f"not JSON-serializable for the plan log: {type(obj).__name__} {obj!r}")


_NONFINITE = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


def decode(obj: Any) -> Any:
    """Inverse of :func:`encode` on parsed JSON.

    Raises:
        ValueError: a ``{"$float": ...}`` that is not one of nan, inf, -inf.
    """
    if isinstance(obj, dict):
        if "$float" in obj:
            if len(obj) != 1 or obj["$float"] not in _NONFINITE:
                raise ValueError(f"bad non-finite number {obj!r}")
            return _NONFINITE[obj["$float"]]
        return {k: decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    return obj


def canonical(obj: Any) -> str:
    """``obj`` as canonical JSON: sorted keys, no spaces, ASCII, no NaN."""
    return json.dumps(
        obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False
    )


RESERVED = '"$float"'


def _numpy_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} {obj!r} is not JSON-serializable")


def to_line(ev: dict[str, Any]) -> str:
    """``ev`` as one canonical strict-JSON line (the fast path when all numbers are finite).

    Raises:
        InvalidInput: not JSON-serializable, or nested too deeply.
    """
    try:
        try:
            text = json.dumps(
                ev,
                sort_keys=True,
                separators=(",", ":"),
                ensure_ascii=True,
                allow_nan=False,
                default=_numpy_default,
            )
            if RESERVED not in text:
                return text
        except ValueError:  # a non-finite number: the explicit encoding below
            pass
        return canonical(encode(ev))
    except TypeError as exc:
        raise InvalidInput(f"token params must be JSON-serializable: {exc}") from None
    except RecursionError:
        raise InvalidInput("token params are nested too deeply for the plan log") from None


def chain(prev: str, line: str) -> str:
    """The hash of ``line`` after the hash ``prev``: ``sha256(prev + line)`` in hex."""
    return hashlib.sha256((prev + line).encode("ascii")).hexdigest()


def _strict_float(text: str) -> float:
    raise ValueError(f"non-finite number {text} (strict JSON writes {{'$float': ...}})")


def parse(line: str) -> Any:
    """One strict-JSON line (``NaN`` / ``Infinity`` refused)."""
    return json.loads(line, parse_constant=_strict_float)


def read_lines(path: Path) -> tuple[list[str], int]:
    """The complete lines of ``path`` and the byte length they span.

    A last line without its newline (a write cut short) is dropped with a
    :class:`TornLogWarning` if it does not parse as a complete event.

    Raises:
        PlanLogError: unreadable, not ASCII text, or empty.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise PlanLogError(f"cannot read: {exc}", path) from exc
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as exc:
        raise PlanLogError(f"not a plan log (not ASCII text at byte {exc.start})", path) from None
    lines = text.split("\n")
    tail = lines.pop()  # '' when the file ends with a newline
    good = len(data) - len(tail)  # bytes of the complete lines
    if tail:
        try:
            ok = isinstance(parse(tail), dict) and '"hash":"' in tail
        except (ValueError, RecursionError):
            ok = False
        if ok:  # complete but for the newline: keep it
            lines.append(tail)
            good = len(data)
        else:
            warnings.warn(
                f"{path}: the last line (line {len(lines) + 1}, {len(tail)} bytes) was cut short "
                "(a crash mid-write) and is ignored",
                TornLogWarning,
                stacklevel=3,
            )
    if not lines:
        raise PlanLogError("empty: not a plan log", path)
    return lines, good


def header_hash(line: str, path: Path) -> str:
    """The hash of a version-2 header line (the start of the chain).

    Raises:
        PlanLogError: not the header, another version, or an edited header.
    """
    try:
        head = parse(line)
    except (ValueError, RecursionError):
        head = None
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise PlanLogError(
            f"not an athlete-opt plan log (line 1 is not the {FORMAT!r} header)", path, 1
        )
    if head.get("version") != VERSION:
        raise PlanLogError(
            f"plan log version {head.get('version')!r}; this athlete-opt reads version {VERSION}",
            path,
            1,
        )
    h = head.pop("hash", None)
    if h != chain("", canonical(head)):
        raise PlanLogError("header hash does not match: the header was edited", path, 1)
    return h


def legacy_events(path: Path) -> list[Any] | None:
    """The events of a version-1 log (one JSON document), or None if it is not one."""
    try:
        doc = json.loads(path.read_text(encoding="ascii"), parse_constant=lambda c: float(c))
    except (OSError, ValueError, RecursionError):
        return None
    if isinstance(doc, dict) and doc.get("format") == FORMAT and doc.get("version") == 1:
        events = doc.get("events")
        if not isinstance(events, list):
            raise PlanLogError("version-1 log without an events list", path)
        return events
    return None
