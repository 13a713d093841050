"""A 4-run sweep of short Talos walks and what ``heeltoe run`` gives for each of its runs.

The reference summaries come from the command line (``heeltoe sweep --write-scenarios``, then
``heeltoe run`` of each written scenario in this process, with no model cache), so the sweep
tests compare each executor's rows with the path a user takes by hand.
"""

from __future__ import annotations

import json
import tempfile
from functools import cache
from pathlib import Path
from typing import Any

from sim.cli import main as cli_main

#: Four short walks (2.9-3.1 s simulated): two SSPs x two step lengths.
FOUR = """\
description = "four short walks"
base = "talos_short"
[set]
"walk.initial_dsp" = 0.5
"walk.final_dsp" = 0.4
[grid]
"walk.ssp" = [0.6, 0.7]
"walk.step_lengths" = [[0.15, 0.0], [0.2, 0.0]]
"""
#: Row fields that differ between runs of the same walk: times, and the scenario's path.
UNEQUAL = ("wall_s", "setup_s", "real_time_factor", "scenario")


def write_sweep(directory: Path, text: str = FOUR, name: str = "four.toml") -> Path:
    p = Path(directory) / name
    p.write_text(text)
    return p


def _flat(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@cache
def reference_summaries() -> tuple[dict[str, Any], ...]:
    """``heeltoe run`` summaries of the runs of :data:`FOUR`, in run order."""
    d = Path(tempfile.mkdtemp(prefix="heeltoe-sweep-ref-"))
    sweep = write_sweep(d)
    assert cli_main(["sweep", str(sweep), "--write-scenarios", str(d / "runs")]) == 0
    out = []
    for i, f in enumerate(sorted((d / "runs").glob("run*.toml"))):
        js = d / f"summary{i}.json"
        assert cli_main(["run", str(f), "--no-progress", "--summary", str(js)]) == 0
        out.append(json.loads(js.read_text()))
    return tuple(out)


def assert_rows_are_the_runs(rows: list[dict[str, Any]]) -> None:
    """``rows`` (parsed CSV rows) hold exactly the runs of :data:`FOUR`, once each, with the
    values of ``heeltoe run`` in every summary field."""
    ref = reference_summaries()
    assert [r["run"] for r in rows] == list(range(len(ref)))
    ssp = [0.6, 0.6, 0.7, 0.7]
    steps = [[0.15, 0.0], [0.2, 0.0]] * 2
    for r, s, a, b in zip(rows, ref, ssp, steps, strict=True):
        assert r["walk.ssp"] == a and r["walk.step_lengths"] == b
        assert r["status"] == "completed" and r["reason"] is None
        flat = _flat(s)
        assert set(flat) <= set(r)
        for k, v in flat.items():
            if k in UNEQUAL:
                continue
            got = r[k]
            if v == "":  # an empty string and a missing value are both an empty cell
                v = None
            assert got == v, (r["run"], k, got, v)
        assert r["scenario"] == f"four.toml#{r['run']}"
        assert r["wall_s"] > r["setup_s"] > 0
        assert isinstance(r["commit"], str) and r["commit"]
