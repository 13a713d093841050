"""One run of a sweep, as executed in a worker process (the pool's or a Ray task's).

:func:`run_task` validates the run's scenario text with the planner's loader, runs it through
:func:`sim.run.run_scenario` (the library behind ``heeltoe run``) and returns the row's fields:
a walk that falls is ``status = "fell"`` with the fall as its reason, an exception is
``status = "error"`` with its one-line message, a run past its time limit is
``status = "timeout"``. Nothing propagates: the sweep goes on.

The time limit is enforced twice: here with an interval timer (``SIGALRM``) that raises
:class:`RunTimeoutError` in the run (again every second, in case a caller swallowed it), and by the
executor, which kills a worker that has not answered a few seconds after that. A pool worker
whose run timed out is replaced either way: the run may have been stopped half-way through
building a cached model or compiling a kernel, which the worker's later runs would reuse.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from types import FrameType
from typing import Any

#: Seconds the executor waits past a run's time limit before it kills the worker.
HARD_KILL_GRACE_S = 10.0


@dataclass(frozen=True)
class Task:
    """What a worker needs for one run (picklable, small).

    Attributes:
        index: the run's index in the sweep.
        text: the run's scenario TOML.
        label: the path the run's scenario reports (``<sweep>#<index>``).
        log: MCAP file to write, or None.
        timeout_s: time limit of the run (wall, s), or None.
        options: keyword arguments of ``run_scenario`` (the sweep's ``options.*``).
    """

    index: int
    text: str
    label: str
    log: str | None = None
    timeout_s: float | None = None
    #: keyword arguments of ``run_scenario`` (the sweep's ``options.*``)
    options: tuple[tuple[str, Any], ...] = ()


class RunTimeoutError(BaseException):
    """The run went past its time limit.

    A ``BaseException`` like ``KeyboardInterrupt``: the handlers that turn a failure into a
    result (a QP back end's error, a replan that fails) must not swallow it, nor may numba's
    compiler when the limit falls inside a kernel's first compilation."""


def worker_setup() -> None:
    """Once per worker process: cache models across runs, one BLAS/OpenMP thread per worker
    (the workers are the parallelism), stay out of the terminal's Ctrl-C."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    from sim import model_cache

    model_cache.enable()
    # the imports run_scenario makes on first use (scipy.signal alone ~1 s), once per worker
    import control.qp  # noqa: F401
    import planner.plan  # noqa: F401
    import sim.controller_config  # noqa: F401
    import sim.log.mcap_log  # noqa: F401
    import sim.run  # noqa: F401
    import sim.runner  # noqa: F401

    compile_kernels()


#: the walk whose first ticks compile the loop's numba kernels in a new worker
WARM_UP_SCENARIO = "talos_short"


def compile_kernels(ticks: int = 5) -> None:
    """Compile (or load from numba's cache) the control loop's kernels before any run's time
    limit starts: plan :data:`WARM_UP_SCENARIO`, build its simulation and step ``ticks``
    ticks. The kernels' types do not depend on the robot, so one walk serves every sweep; a
    first compilation takes seconds, and one stopped by a time limit breaks the kernel for
    the rest of the process."""
    import scenarios
    from planner.scenario import load_scenario
    from sim.run import scenario_simulation

    sim = scenario_simulation(load_scenario(scenarios.resolve(WARM_UP_SCENARIO)), replan=True)
    for _ in range(ticks):
        sim.step()


def run_task(task: Task) -> dict[str, Any]:
    """Run ``task``; returns ``status``, ``reason``, ``wall_s``, ``setup_s``, ``log``,
    ``summary`` (None unless the run ended) and ``stats`` (worker pid, model builds)."""
    from planner.scenario import parse_scenario
    from sim import model_cache
    from sim.run import run_scenario

    t0 = time.perf_counter()
    out: dict[str, Any] = {"status": "error", "reason": "", "log": task.log, "summary": None}
    timer = _Timer(task.timeout_s)
    try:
        with timer:
            sc = parse_scenario(task.text, task.label)
            summary = run_scenario(sc, log=task.log, progress=False, **dict(task.options))
        out["summary"] = summary
        if summary["fell"]:
            out["status"], out["reason"] = "fell", summary["fall_reason"]
        elif summary["ended"] == "completed":
            out["status"] = "completed"
        else:
            out["status"], out["reason"] = summary["ended"], f"ended {summary['ended']}"
    except RunTimeoutError:
        out["status"], out["reason"] = "timeout", f"no result within {task.timeout_s:g} s"
    except Exception as exc:  # a failed run is a row, not the end of the sweep
        if timer.fired:  # the limit struck code that turned it into another error
            out["status"], out["reason"] = "timeout", f"no result within {task.timeout_s:g} s"
        else:
            out["status"] = "error"
            out["reason"] = one_line(f"{type(exc).__name__}: {exc}")
    wall = time.perf_counter() - t0
    out["wall_s"] = round(wall, 3)
    s = out["summary"]
    if s and s.get("real_time_factor"):
        # the loop's own wall time is duration / real-time factor; the rest came before it
        out["setup_s"] = round(wall - s["duration_s"] / s["real_time_factor"], 3)
    else:
        out["setup_s"] = None
    out["stats"] = {"pid": os.getpid(), "model_builds": model_cache.builds}
    out["commit"] = code_commit()
    return out


_commit: str | None = None


#: What counts as the code for ``code_commit``'s ``+`` (not the docs a sweep writes).
CODE_PATHS = ("planner", "control", "sim", "models", "scenarios", "pyproject.toml")


def code_commit() -> str:
    """The git commit of the heeltoe code in this process, ``+`` when its packages had
    uncommitted changes (results written into docs/ do not count); "unavailable" for an
    installed wheel. Looked up once per process."""
    global _commit
    if _commit is None:
        import subprocess
        from pathlib import Path

        from sim.versions import git_info

        g = git_info()
        _commit = g["commit"][:12]
        if g["commit"] != "unavailable":
            root = Path(__file__).resolve().parents[2]
            try:
                st = subprocess.run(
                    ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no",
                     "--", *CODE_PATHS],
                    capture_output=True, text=True, timeout=5,
                )  # fmt: skip
                _commit += "+" if st.stdout.strip() else ""
            except (OSError, subprocess.SubprocessError):
                pass
    return _commit


def one_line(text: str, limit: int = 300) -> str:
    """``text`` on one line, at most ``limit`` characters."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


class _Timer:
    """``with _Timer(seconds):`` raises :class:`RunTimeoutError` in the block after ``seconds``
    (and every second after, until the block is left); a no-op for None or off the main
    thread."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self.previous: Any = None
        self.armed = False
        self.fired = False

    def _fire(self, signum: int, frame: FrameType | None) -> None:
        self.fired = True
        raise RunTimeoutError(f"no result within {self.seconds:g} s")

    def __enter__(self) -> _Timer:
        if self.seconds is None or not hasattr(signal, "setitimer"):
            return self
        try:
            self.previous = signal.signal(signal.SIGALRM, self._fire)
        except ValueError:  # not the main thread
            return self
        signal.setitimer(signal.ITIMER_REAL, self.seconds, 1.0)
        self.armed = True
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, self.previous or signal.SIG_DFL)
            self.armed = False
