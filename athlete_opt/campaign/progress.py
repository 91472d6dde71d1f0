"""A progress bar across the runs of a campaign (stderr; one line per run when not a terminal)."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["ProgressBar"]


class ProgressBar:
    """Runs finished out of the total, successes, failures, elapsed time and an estimate.

    Args:
        total: runs this invocation executes.
        skipped: runs already finished (resumed), shown but not counted in the estimate.
        stream: where to write (default ``sys.stderr``); ``None`` writes nothing.
        width: characters of the bar.
    """

    def __init__(
        self, total: int, skipped: int = 0, stream: TextIO | None = sys.stderr, width: int = 24
    ) -> None:
        self.total = total
        self.skipped = skipped
        self.stream = stream
        self.width = width
        self.done = 0
        self.ok = 0
        self.t0 = time.perf_counter()
        self._tty = bool(stream is not None and getattr(stream, "isatty", lambda: False)())
        if stream is not None and skipped:
            print(f"campaign: {skipped} finished runs kept, {total} to run", file=stream)

    def line(self, last: str = "") -> str:
        """The current progress line."""
        elapsed = time.perf_counter() - self.t0
        filled = int(round(self.width * self.done / self.total)) if self.total else self.width
        eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
        eta_s = f"{eta:.0f} s" if self.done else "?"
        bar = "#" * filled + "." * (self.width - filled)
        failed = self.done - self.ok
        text = (
            f"[{bar}] {self.done}/{self.total} runs, {self.ok} ok, {failed} failed, "
            f"{elapsed:.0f} s elapsed, ~{eta_s} left"
        )
        return f"{text}  {last}" if last else text

    def update(self, row: dict[str, Any]) -> None:
        """Count one finished run (its row) and redraw."""
        self.done += 1
        self.ok += bool(row.get("success"))
        if self.stream is None:
            return
        what = "ok" if row.get("success") else row.get("status", "failed")
        last = f"{row.get('scenario')} seed {row.get('seed')}: {what} ({row.get('wall_time_s')} s)"
        if self._tty:
            end = "\n" if self.done == self.total else ""
            print("\r" + self.line(last)[:200].ljust(120), end=end, file=self.stream, flush=True)
        else:
            print(self.line(last), file=self.stream, flush=True)
