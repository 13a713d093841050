"""The progress line of ``heeltoe sweep`` on stderr: runs done and failed, time left.

On a terminal it is one line redrawn in place; otherwise (a file, CI) one line per finished
run, so logs stay readable.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


def clock(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss``."""
    s = int(round(max(seconds, 0.0)))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class SweepProgress:
    """Counts finished runs of a sweep of ``total`` (``done`` already finished before)."""

    def __init__(
        self, total: int, done: int = 0, stream: TextIO | None = None, width: int = 30
    ) -> None:
        self.total = max(total, 1)
        self.skipped = done
        self.done = done
        self.failed = 0
        self.width = width
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()

    def line(self) -> str:
        frac = self.done / self.total
        n = int(frac * self.width)
        elapsed = time.monotonic() - self.t0
        new = self.done - self.skipped
        left = "?"
        if new > 0:
            left = "~" + clock(elapsed / new * (self.total - self.done))
        return (
            f"[{'#' * n}{'.' * (self.width - n)}] {self.done}/{self.total} runs, "
            f"{self.failed} failed, {clock(elapsed)} elapsed, {left} left"
        )

    def update(self, failed: bool, note: str = "") -> None:
        """One more run finished (``failed``: error, timeout or crash)."""
        self.done += 1
        self.failed += int(failed)
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
        else:
            self.stream.write(self.line() + (f"  {note}" if note else "") + "\n")
        self.stream.flush()

    def start(self) -> None:
        if self.tty:
            self.stream.write(self.line())
            self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
