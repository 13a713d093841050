"""The results table of a sweep: one CSV row per run, rewritten whole as runs finish.

Columns: ``run`` (the run's index), one column per override (dotted name), ``status``
(``completed``, ``fell``, ``error``, ``timeout``, ``crashed``), ``reason`` (the fall or the
error, one line), ``wall_s`` (the run's wall time), ``setup_s`` (of which before the 1 ms loop:
plan, dynamics filter, models), ``log`` (the MCAP file, with ``--logs``), ``commit`` (the git
commit of the code that ran it, ``+`` when it had uncommitted changes), then every field of
the run summary flattened by dotted name (``zmp_rms_mm.all``), in the summary's order.

Cells: strings as they are, everything else as JSON (numbers exactly, ``true``/``false``,
lists); empty for a missing value (``null``, or no summary). :func:`parse_cell` reads them back.

The file is written to a temporary file beside it and renamed over it after every finished run
(rows sorted by ``run``), so at any moment it holds whole rows only: a sweep that is killed
keeps every row it had, and ``--resume`` runs only the missing ones.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from planner.errors import HeeltoeError
from sim.sweep.spec import Sweep, show

#: Columns after the overrides, before the summary fields.
RUN_COLUMNS = ("status", "reason", "wall_s", "setup_s", "log", "commit")
#: Statuses of a row.
STATUSES = ("completed", "fell", "error", "timeout", "crashed", "interrupted")
#: Statuses that count as a failure of the run itself (not a result of the walk).
FAILED = ("error", "timeout", "crashed", "interrupted")


class TableError(HeeltoeError):
    """A results file that cannot be resumed (not written by this sweep) or written."""


def flatten(summary: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables to dotted keys: ``{"zmp_rms_mm": {"all": 1.0}}`` -> ``zmp_rms_mm.all``."""
    out: dict[str, Any] = {}
    for k, v in summary.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def cell(value: Any) -> str:
    """A CSV cell: "" for None, strings bare, the rest as compact JSON."""
    if value is None:
        return ""
    return show(value)


def parse_cell(text: str) -> Any:
    """The value of a cell written by :func:`cell` (None for "", else JSON, else the string)."""
    if text == "":
        return None
    try:
        return json.loads(text)
    except ValueError:
        return text


class ResultTable:
    """The CSV of one sweep (``path``); rows by run index.

    Args:
        path: the CSV file.
        sweep: the sweep whose rows it holds.
        resume: keep the rows of an existing file (each checked against ``sweep``); without it
            an existing file is an error unless ``overwrite``.
        overwrite: replace an existing file.

    Raises:
        TableError: the file exists and neither ``resume`` nor ``overwrite`` is given, or it
            holds rows that are not this sweep's.
    """

    def __init__(
        self, path: str | Path, sweep: Sweep, resume: bool = False, overwrite: bool = False
    ) -> None:
        self.path = Path(path)
        self.sweep = sweep
        self.fixed = ("run", *sweep.names, *RUN_COLUMNS)
        self.extra: list[str] = []  # summary columns, in the order first seen
        self.rows: dict[int, dict[str, str]] = {}
        if self.path.exists():
            if resume:
                self._load()
            elif not overwrite:
                raise TableError(
                    f"{self.path}: exists; --resume continues it, --overwrite starts over"
                )

    @property
    def columns(self) -> tuple[str, ...]:
        return (*self.fixed, *self.extra)

    def done(self) -> set[int]:
        """Indices of the runs that have a row."""
        return set(self.rows)

    def add(self, index: int, result: Mapping[str, Any]) -> dict[str, str]:
        """Store the row of run ``index`` (``result``: the :data:`RUN_COLUMNS` and ``summary``)
        and rewrite the file; returns the row's cells."""
        run = self.sweep.runs[index]
        cells = {"run": str(index)}
        cells.update({n: cell(v) for n, v in run.overrides})
        cells.update({c: cell(result.get(c)) for c in RUN_COLUMNS})
        for k, v in flatten(result.get("summary") or {}).items():
            if k in self.fixed:
                raise TableError(f"summary field {k!r} clashes with a column of the sweep")
            if k not in self.extra:
                self.extra.append(k)
            cells[k] = cell(v)
        self.rows[index] = cells
        self.write()
        return cells

    def check_writable(self) -> None:
        """Raise TableError now if the file cannot be written (its directory is created)."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp.touch()
            tmp.unlink()
        except OSError as exc:
            raise TableError(f"{self.path}: cannot be written ({exc.strerror or exc})") from None

    def write(self) -> None:
        """Rewrite the file (temporary file + rename: never a partial row)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        cols = self.columns
        with tmp.open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(cols)
            for i in sorted(self.rows):
                r = self.rows[i]
                w.writerow([r.get(c, "") for c in cols])
        os.replace(tmp, self.path)

    def _load(self) -> None:
        try:
            with self.path.open(newline="", encoding="utf-8") as f:
                rows = list(csv.reader(f))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise TableError(f"{self.path}: cannot be read ({exc})") from None
        if not rows:
            return
        header, body = rows[0], rows[1:]
        n = len(self.fixed)
        if tuple(header[:n]) != self.fixed:
            raise TableError(
                f"{self.path}: columns {', '.join(header[:n])} are not this sweep's "
                f"({', '.join(self.fixed)}); --overwrite starts over"
            )
        self.extra = list(header[n:])
        for k, values in enumerate(body, start=2):
            if len(values) != len(header):
                raise TableError(
                    f"{self.path}: line {k} has {len(values)} cells, not {len(header)}"
                )
            r = dict(zip(header, values, strict=True))
            index = _index(r["run"], len(self.sweep.runs))
            if index is None:
                raise TableError(f"{self.path}: line {k}: run {r['run']!r} is not in this sweep")
            if index in self.rows:
                raise TableError(f"{self.path}: line {k}: run {index} appears twice")
            run = self.sweep.runs[index]
            for name, value in run.overrides:
                if r[name] != cell(value):
                    raise TableError(
                        f"{self.path}: line {k}: run {index} has {name} = {r[name]}, the sweep "
                        f"{cell(value)}; --overwrite starts over"
                    )
            self.rows[index] = r


def _index(text: str, n: int) -> int | None:
    try:
        i = int(text)
    except ValueError:
        return None
    return i if 0 <= i < n else None


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a results CSV, cells parsed (:func:`parse_cell`)."""
    with Path(path).open(newline="", encoding="utf-8") as f:
        return [{k: parse_cell(v) for k, v in r.items()} for r in csv.DictReader(f)]


def count(statuses: Iterable[str]) -> dict[str, int]:
    """Rows per status."""
    out: dict[str, int] = {}
    for s in statuses:
        out[s] = out.get(s, 0) + 1
    return out
