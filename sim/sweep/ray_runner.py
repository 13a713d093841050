"""``heeltoe sweep --ray [ADDRESS]``: the same runs as Ray tasks (optional extra ``cluster``).

Each run is one task (1 CPU, no retries) calling :func:`sim.sweep.task.run_task`, so a row is
the same whichever executor produced it. Without an address a local Ray instance is started
with ``workers`` CPUs; with one (``auto``, ``ray://host:10001``, ``host:6379``) the runs go to
that cluster, whose nodes must have heeltoe installed. Ray keeps its worker processes between
tasks, so the per-process model cache (:mod:`sim.model_cache`) serves a worker's later runs.

At most as many tasks are in flight as there are CPUs, so that a run's time limit counts from
about when it starts; a task that has not finished within its limit plus
:data:`sim.sweep.task.HARD_KILL_GRACE_S` (and the first run's start-up of a worker) is
cancelled with ``force=True`` (its worker is killed) and is a ``timeout`` row.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from typing import Any

from planner.errors import HeeltoeError
from sim.sweep.pool import OnResult, _failure
from sim.sweep.task import HARD_KILL_GRACE_S, Task, one_line

#: ``--ray`` without an address: start a local instance.
LOCAL = "local"
#: extra seconds a Ray task may take past its limit for its worker's start-up (imports)
RAY_STARTUP_S = 30.0


class RayError(HeeltoeError):
    """Ray is not installed or the cluster cannot be reached."""


_setup_done = False


def _ray_task(task: Task) -> dict[str, Any]:
    global _setup_done
    from sim.sweep.task import run_task, worker_setup

    if not _setup_done:
        worker_setup()
        _setup_done = True
    return run_task(task)


def require_ray() -> None:
    """RayError unless Ray can be imported."""
    try:
        import ray  # noqa: F401
    except ImportError:
        raise RayError(
            "--ray needs Ray: pip install 'heeltoe[cluster]' (or pip install ray)"
        ) from None


def run_ray(
    tasks: Sequence[Task], on_result: OnResult, address: str = LOCAL, workers: int | None = None
) -> None:
    """Run ``tasks`` as Ray tasks; ``on_result(task, result)`` as each finishes."""
    require_ray()
    import ray

    if not tasks:
        return
    started = not ray.is_initialized()
    try:
        if started:
            kwargs: dict[str, Any] = {
                "include_dashboard": False,
                "log_to_driver": False,
                "logging_level": logging.ERROR,
            }
            if address == LOCAL:
                from sim.sweep.pool import default_workers

                kwargs["num_cpus"] = workers or default_workers()
            else:
                kwargs["address"] = address
            ray.init(**kwargs)
    except Exception as exc:  # Ray raises ConnectionError, RuntimeError, ValueError...
        raise RayError(one_line(f"--ray {address}: cannot start or reach Ray ({exc})")) from None
    try:
        slots = workers or max(int(ray.cluster_resources().get("CPU", 1)), 1)
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
        queue = list(reversed(tasks))
        running: dict[Any, tuple[Task, float]] = {}
        while queue or running:
            while queue and len(running) < slots:
                task = queue.pop()
                limit = task.timeout_s
                deadline = float("inf")
                if limit is not None:
                    deadline = time.monotonic() + limit + HARD_KILL_GRACE_S + RAY_STARTUP_S
                running[remote.remote(task)] = (task, deadline)
            done, _ = ray.wait(list(running), num_returns=1, timeout=1.0)
            for ref in done:
                task, _ = running.pop(ref)
                try:
                    result = ray.get(ref)
                except Exception as exc:  # the worker died, or the task was cancelled
                    result = _failure(task, "crashed", one_line(f"Ray task failed: {exc}"))
                on_result(task, result)
            now = time.monotonic()
            for ref, (task, deadline) in list(running.items()):
                if now > deadline:
                    ray.cancel(ref, force=True)
                    running.pop(ref)
                    reason = f"no result within {task.timeout_s:g} s (Ray task cancelled)"
                    on_result(task, _failure(task, "timeout", reason))
    finally:
        if started:
            ray.shutdown()
