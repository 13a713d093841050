"""Running a sweep: its runs not yet in the table, on the pool or on Ray, rows as they finish."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sim.sweep.progress import SweepProgress
from sim.sweep.spec import Sweep
from sim.sweep.table import FAILED, ResultTable, count
from sim.sweep.task import Task


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did.

    Attributes:
        out: the results CSV.
        total: runs in the sweep.
        skipped: runs whose rows were already there (``resume``).
        ran: runs that got a row now.
        counts: rows per status in the whole table.
        interrupted: Ctrl-C stopped the sweep before every run had a row.
        stats: per finished run (this call), the worker's stats (pid, model builds).
    """

    out: Path
    total: int
    skipped: int
    ran: int
    counts: dict[str, int]
    interrupted: bool
    stats: list[dict[str, Any]] = field(default_factory=list)


def default_out(sweep_path: str | Path) -> Path:
    """Where a sweep's rows go without ``--out``: beside the sweep file, ``.csv``."""
    return Path(sweep_path).with_suffix(".csv")


def log_path(logs: str | Path, index: int, total: int) -> str:
    """The MCAP file of run ``index``: ``<logs>/run<index>.mcap``, zero-padded."""
    width = max(3, len(str(max(total - 1, 0))))
    return str(Path(logs) / f"run{index:0{width}d}.mcap")


def run_sweep(
    sweep: Sweep,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    ray_address: str | None = None,
    timeout_s: float | None = None,
    logs: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    on_row: Callable[[dict[str, str]], None] | None = None,
) -> SweepOutcome:
    """Run every run of ``sweep`` that has no row in ``out`` yet and write the rows.

    ``workers``: processes of the local pool (default: the cores), or CPUs of a local Ray
    instance; ``ray_address``: run on Ray (:data:`sim.sweep.ray_runner.LOCAL` starts a local
    instance); ``timeout_s``: time limit per run; ``logs``: directory for one MCAP log per run.
    """
    table = ResultTable(out or default_out(sweep.path), sweep, resume=resume, overwrite=overwrite)
    table.check_writable()  # before the first run, not after it
    if ray_address is not None:
        from sim.sweep.ray_runner import require_ray

        require_ray()
    done = table.done()
    if logs is not None:
        Path(logs).mkdir(parents=True, exist_ok=True)
    total = len(sweep.runs)
    tasks = [
        Task(
            r.index,
            r.text,
            r.label,
            log=None if logs is None else log_path(logs, r.index, total),
            timeout_s=timeout_s,
            options=r.options,
        )
        for r in sweep.runs
        if r.index not in done
    ]
    bar = SweepProgress(total, len(done)) if progress else None
    stats: list[dict[str, Any]] = []

    def finished(task: Task, result: dict[str, Any]) -> None:
        cells = table.add(task.index, result)
        if result.get("stats"):
            stats.append(result["stats"])
        if bar is not None:
            note = f"run {task.index}: {result['status']}"
            if result.get("reason"):
                note += f" ({result['reason']})"
            bar.update(result["status"] in FAILED, note)
        if on_row is not None:
            on_row(cells)

    interrupted = False
    if bar is not None:
        bar.start()
    try:
        if ray_address is not None:
            from sim.sweep.ray_runner import run_ray

            run_ray(tasks, finished, ray_address, workers)
        else:
            from sim.sweep.pool import run_pool

            run_pool(tasks, finished, workers)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.finish()
    counts = count(r["status"] for r in table.rows.values())
    return SweepOutcome(
        table.path,
        total,
        len(done),
        len(table.rows) - len(done),
        counts,
        interrupted or len(table.rows) < total,
        stats,
    )
