"""The local process pool of ``heeltoe sweep``: N worker processes, one run each at a time.

Each worker is a spawned Python process that imports the simulation once, caches its models
(:mod:`sim.model_cache`) and then takes runs over a pipe until told to stop. The parent hands a
run to each idle worker and waits on all of them; a worker that does not answer within the
run's time limit plus :data:`sim.sweep.task.HARD_KILL_GRACE_S` is killed and replaced (the run
is a ``timeout`` row), one that dies is replaced (a ``crashed`` row with its exit code; a run
it had not yet taken goes to another worker).

Workers run in their own session, so Ctrl-C on the terminal reaches only the parent, which
then stops them; on Linux they also die with the parent (``PR_SET_PDEATHSIG``), so a killed
sweep leaves no runs behind.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from multiprocessing.context import SpawnContext
from typing import Any

from planner.errors import HeeltoeError
from sim.sweep.task import HARD_KILL_GRACE_S, Task, run_task, worker_setup

#: What the executors call with each finished run: (task, result of :func:`run_task`).
OnResult = Callable[[Task, dict[str, Any]], None]
_STOP = None


class PoolError(HeeltoeError):
    """The worker processes cannot be started."""


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not Linux
        return max(os.cpu_count() or 1, 1)


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _worker_main(conn: Connection, parent_pid: int) -> None:
    os.setsid()  # out of the terminal's process group: Ctrl-C goes to the parent only
    _die_with_parent()
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        return
    worker_setup()
    conn.send(("ready", os.getpid()))
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is _STOP:
            return
        try:
            conn.send(("started", task.index))
        except (BrokenPipeError, OSError):
            return
        result = run_task(task)
        try:
            conn.send(("result", result))
        except (BrokenPipeError, OSError):
            return


class _Worker:
    def __init__(self, ctx: SpawnContext) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, os.getpid()), daemon=True)
        self.process.start()
        child.close()
        self.task: Task | None = None
        self.started = False  # the worker has the task (it said so)
        self.deadline = float("inf")
        self.ready = False

    def give(self, task: Task) -> None:
        self.task = task
        self.started = False
        limit = task.timeout_s
        self.deadline = float("inf") if limit is None else time.monotonic() + limit
        self.deadline += HARD_KILL_GRACE_S if limit is not None else 0.0
        try:
            self.conn.send(task)
        except (BrokenPipeError, OSError):
            pass  # the worker just died: its sentinel reports it, and the run is a crashed row

    def stop(self, kill: bool = False) -> None:
        if self.process.is_alive():
            if kill:
                self.process.kill()
            else:
                try:
                    self.conn.send(_STOP)
                except (BrokenPipeError, OSError):
                    self.process.kill()
        self.process.join(timeout=5.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def run_pool(tasks: Sequence[Task], on_result: OnResult, workers: int | None = None) -> None:
    """Run ``tasks`` on ``workers`` processes (default: :func:`default_workers`), calling
    ``on_result(task, result)`` in this process as each finishes (in finishing order).

    KeyboardInterrupt stops every worker (their runs are dropped) and propagates.
    """
    n = max(1, min(workers or default_workers(), len(tasks)))
    if not tasks:
        return
    ctx = mp.get_context("spawn")
    queue = list(reversed(tasks))
    pool = [_Worker(ctx) for _ in range(n)]
    failed_starts = 0
    retries: dict[int, int] = {}
    try:
        while queue or any(w.task is not None for w in pool):
            for w in pool:
                if w.ready and w.task is None and queue:
                    w.give(queue.pop())
            now = time.monotonic()
            next_deadline = min((w.deadline for w in pool if w.task is not None), default=now + 1)
            timeout = max(0.0, min(next_deadline - now, 1.0))
            ready = wait([w.conn for w in pool] + [w.process.sentinel for w in pool], timeout)
            for i, w in enumerate(pool):
                kind, payload = "", {}
                if w.conn in ready:
                    try:
                        kind, payload = w.conn.recv()
                    except (EOFError, OSError):
                        kind = "died"
                elif w.process.sentinel in ready:
                    kind = "died"
                if kind == "ready":
                    w.ready, failed_starts = True, 0
                elif kind == "started":
                    w.started = True
                elif kind == "result" and w.task is not None:
                    task, w.task = w.task, None
                    on_result(task, payload)
                    if payload.get("status") == "timeout":
                        # stopped half-way (a model being cached, a kernel being compiled):
                        # a fresh worker takes the next run
                        w.stop()
                        pool[i] = _Worker(ctx)
                elif kind == "died":
                    # its run (if any) is a crashed row; a new worker takes its place
                    lost, was_ready = w.task, w.ready
                    w.stop(kill=True)
                    code = w.process.exitcode
                    if not was_ready:
                        failed_starts += 1
                        if failed_starts > 2 * n:
                            raise PoolError(f"sweep workers exit before they start ({_exit(code)})")
                    pool[i] = _Worker(ctx)
                    if lost is not None and not w.started and retries.get(lost.index, 0) < 2:
                        # it died before it had the run: the run goes to another worker
                        retries[lost.index] = retries.get(lost.index, 0) + 1
                        queue.append(lost)
                    elif lost is not None:
                        on_result(lost, _failure(lost, "crashed", f"worker died ({_exit(code)})"))
                elif w.task is not None and time.monotonic() > w.deadline:
                    task = w.task
                    w.stop(kill=True)
                    pool[i] = _Worker(ctx)
                    reason = f"no result within {task.timeout_s:g} s (worker killed)"
                    on_result(task, _failure(task, "timeout", reason))
    finally:
        for w in pool:
            w.stop(kill=w.task is not None)


def _exit(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"signal {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


def _failure(task: Task, status: str, reason: str) -> dict[str, Any]:
    return {
        "status": status,
        "reason": reason,
        "wall_s": None,
        "setup_s": None,
        "log": task.log,
        "summary": None,
        "stats": None,
        "commit": None,
    }
