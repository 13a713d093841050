"""Progress of a run on stderr: what it is doing while it prepares, then how far it is.

On a terminal the simulation shows a one-line bar redrawn in place; otherwise (a pipe, a log
file, CI) plain lines every ``interval_s`` seconds of wall time, so nothing fills a log
with carriage returns.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Stages and the simulation's progress, written to ``stream`` (default: stderr).

    Args:
        stream: where to write.
        interval_s: wall time between plain progress lines when ``stream`` is not a terminal.
        width: characters of the bar on a terminal.
    """

    def __init__(self, stream: TextIO | None = None, interval_s: float = 5.0, width: int = 40):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval_s = interval_s
        self.width = width
        self.t0 = time.perf_counter()
        self._total = 1
        self._sim_t0 = self.t0
        self._last_line = -float("inf")

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()

    def stage(self, text: str) -> None:
        """Announce the stage that starts now (one line, with the wall time so far)."""
        self._write(f"heeltoe: {time.perf_counter() - self.t0:5.1f} s  {text}\n")

    def start(self, total_ticks: int) -> None:
        """The simulation starts: ``total_ticks`` ticks to go."""
        self._total = max(int(total_ticks), 1)
        self._sim_t0 = time.perf_counter()
        self._last_line = -float("inf")

    def update(self, k: int, t_sim: float, force: bool = False) -> None:
        """Tick ``k`` done, simulated time ``t_sim`` (s)."""
        now = time.perf_counter()
        frac = min(k / self._total, 1.0)
        wall = now - self._sim_t0
        rtf = t_sim / wall if wall > 0 else 0.0
        if self.tty:
            n = int(frac * self.width)
            self._write(
                f"\r[{'#' * n}{'.' * (self.width - n)}] {100 * frac:5.1f}% "
                f"t = {t_sim:6.3f} s  x{rtf:4.2f} real time"
            )
        elif force or now - self._last_line >= self.interval_s:
            self._last_line = now
            self._write(
                f"heeltoe: {now - self.t0:5.1f} s  simulated {t_sim:6.3f} s "
                f"({100 * frac:5.1f}%, x{rtf:4.2f} real time)\n"
            )

    def finish(self, k: int, t_sim: float) -> None:
        """The simulation ended at tick ``k``."""
        self.update(k, t_sim, force=True)
        if self.tty:
            self._write("\n")
