"""A campaign's results: the rows on disk (``results.jsonl``) and :class:`CampaignResult`.

``DIR/results.jsonl`` holds one JSON object per line, appended (and flushed to disk) as each
run ends, so that an interrupted campaign loses at most the runs in flight. A line cut short by
the interruption is ignored when the file is read back. ``DIR/spec.json`` is the checked spec
the rows belong to and ``DIR/summary.json`` the summary of the last invocation.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from athlete_opt.campaign.spec import CampaignSpec
from athlete_opt.campaign.summary import summarize
from athlete_opt.errors import InvalidInput

__all__ = ["CampaignResult", "append_row", "latest_rows", "load_campaign", "read_rows"]

RESULTS = "results.jsonl"
SPEC = "spec.json"
SUMMARY = "summary.json"
FIGURE = "summary.png"


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``results.jsonl`` (none if it does not exist; torn lines skipped)."""
    p = Path(path)
    if not p.is_file():
        return []
    rows = []
    for line in p.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # the last line of an interrupted write
        if isinstance(row, dict) and "run_id" in row:
            rows.append(row)
    return rows


def append_row(path: str | Path, row: dict[str, Any]) -> None:
    """Append one row to a ``results.jsonl`` and flush it to disk."""
    p = Path(path)
    # a torn last line (interrupted write) must not swallow the next row
    torn = p.is_file() and p.stat().st_size > 0 and not p.read_bytes().endswith(b"\n")
    with p.open("a") as fh:
        fh.write(("\n" if torn else "") + json.dumps(row, sort_keys=False) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


@dataclass
class CampaignResult:
    """The rows of a campaign and what they say.

    Attributes:
        spec: the campaign.
        rows: one row per run of the spec that has finished (earlier invocations' included),
            in the spec's order (see :data:`athlete_opt.campaign.run.ROW_FIELDS`).
        out: the output folder (None when run without one).
        wall_time: wall time of this invocation [s].
        ran: number of runs executed by this invocation.
        skipped: runs skipped because ``out`` already held their rows (resumed).
        run_wall_time: sum of the wall times of the runs this invocation executed [s].
    """

    spec: CampaignSpec
    rows: list[dict[str, Any]]
    out: Path | None = None
    wall_time: float = 0.0
    ran: int = 0
    skipped: int = 0
    run_wall_time: float = 0.0
    figures: list[str] = field(default_factory=list)

    @property
    def success_rate(self) -> float | None:
        """Fraction of the runs that reached their goal (None without rows)."""
        if not self.rows:
            return None
        return sum(r["success"] for r in self.rows) / len(self.rows)

    @property
    def complete(self) -> bool:
        """True when every run of the spec has a row."""
        return len(self.rows) == len(self.spec.runs())

    def summary(self) -> dict[str, Any]:
        """The summary (:func:`~athlete_opt.campaign.summary.summarize`) plus this invocation."""
        out = summarize(self.rows, name=self.spec.name)
        out["invocation"] = {
            "wall_time_s": round(self.wall_time, 2),
            "ran": self.ran,
            "skipped": self.skipped,
            "run_wall_time_s": round(self.run_wall_time, 2),
            "planned_runs": len(self.spec.runs()),
        }
        return out


def load_campaign(out: str | Path) -> CampaignResult:
    """Read back a campaign folder (``spec.json`` + ``results.jsonl``).

    Raises:
        InvalidInput: ``out`` holds no campaign.
    """
    d = Path(out)
    if not (d / SPEC).is_file():
        raise InvalidInput(f"{str(d)!r} holds no campaign (no {SPEC}): run a campaign there first")
    spec = CampaignSpec.from_dict(json.loads((d / SPEC).read_text()), base=d)
    runs = spec.runs()
    wanted = {r.run_id: i for i, r in enumerate(runs)}
    keys = {r.run_id: r.scenario.key for r in runs}
    rows = [
        {**r, "scenario": keys[r["run_id"]]} for r in latest_rows(read_rows(d / RESULTS), wanted)
    ]
    return CampaignResult(spec=spec, rows=rows, out=d)


def latest_rows(rows: list[dict[str, Any]], wanted: dict[str, int]) -> list[dict[str, Any]]:
    """One row per wanted run id (the last written), in the spec's order."""
    by_id = {r["run_id"]: r for r in rows if r["run_id"] in wanted}
    return sorted(by_id.values(), key=lambda r: wanted[r["run_id"]])
