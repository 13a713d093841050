"""Progress on stderr: a bar redrawn in place on a terminal, plain lines elsewhere."""

from __future__ import annotations

import io

from sim.progress import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_plain_lines_every_interval_when_not_a_terminal():
    out = io.StringIO()
    p = Progress(out, interval_s=3600.0)
    p.stage("planning")
    p.start(1000)
    for k in range(1, 1001):
        p.update(k, k * 1e-3)  # the first update prints, the rest fall within the interval
    p.finish(1000, 1.0)
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert len(lines) == 3 and "planning" in lines[0]
    assert "simulated  0.001 s" in lines[1] and "0.1%" in lines[1]
    assert "simulated  1.000 s" in lines[2] and "100.0%" in lines[2]


def test_bar_redrawn_in_place_on_a_terminal():
    out = Terminal()
    p = Progress(out)
    p.start(4)
    for k in range(1, 5):
        p.update(k, k * 1e-3)
    p.finish(4, 4e-3)
    text = out.getvalue()
    assert text.count("\r") == 5 and text.endswith("\n") and text.count("\n") == 1
    assert "[" + "#" * 40 + "] 100.0%" in text
