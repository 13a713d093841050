"""``heeltoe plan SCENARIO [--out plan.npz] [--plot plan.png]``: run the pattern generator.

Prints a short summary (duration, footsteps, pitch range per foot, the gait of each
footstep, solver iterations and times). ``--out`` writes the reference sampled every
``--dt`` (default 1 ms) as an npz with the keys of ``planner.plan.NPZ_KEYS``; ``--plot``
draws the Fig. 8a / Fig. 9 style figure. Files are written to a temporary name in the
target directory and renamed only when everything succeeded, so an error leaves no file.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, TYPE_CHECKING

import numpy as np

import scenarios
from planner.errors import HeeltoeError

if TYPE_CHECKING:
    from planner.plan import Plan


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plan",
        help="plan a scenario (both stages of the pattern generator)",
        description="Plan the CoM, ZMP and foot trajectories of a scenario file.",
    )
    p.add_argument(
        "scenario",
        help="scenario TOML file, or the name of a shipped scenario (e.g. paper_fig8)",
    )
    p.add_argument("--out", metavar="PLAN.npz", help="write the sampled reference (npz)")
    p.add_argument("--plot", metavar="PLAN.png", help="draw Fig. 8a / Fig. 9 style plots")
    p.add_argument("--dt", type=float, default=1e-3, help="sampling step of --out (s)")
    p.add_argument(
        "--solver", choices=("banded", "dense"), default="banded", help="stage-1 linear solver"
    )
    p.set_defaults(func=run)


def _target(path: str, option: str) -> Path:
    out = Path(path)
    if not out.parent.exists() or not out.parent.is_dir():
        raise HeeltoeError(f"{option} {path}: directory {out.parent} does not exist")
    return out


def _write_atomic(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    """Write through ``write(file)`` to a temporary file next to ``path``, then rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def summary_lines(p: Plan) -> list[str]:
    """The summary that ``heeltoe plan`` prints."""
    a = p.to_arrays(1e-3)
    n = len(p.footsteps)
    xy = np.array([[f.x, f.y] for f in p.footsteps])
    mid = 0.5 * (xy[1:] + xy[:-1])  # the stance midpoints: the walk without the sway
    walked = float(np.sum(np.linalg.norm(np.diff(mid, axis=0), axis=1)))
    lines = [
        f"scenario   {p.scenario.path} ({p.sole.kind} sole, {p.scenario.planner.com_height:g} m "
        f"CoM height)",
        f"duration   {p.duration:.3f} s, {len(p.phases)} phases, {n} footsteps "
        f"({n - 2} steps), {walked:.3f} m walked",
    ]
    for foot, s in (("right", "r"), ("left", "l")):
        pitch = np.degrees(a[f"pitch_{s}"])
        lines.append(f"pitch {foot:<5} {pitch.min():+.1f} .. {pitch.max():+.1f} deg")
    gait = p.gait_table()
    if gait:
        lines.append("gait       footstep: step length, heel strike / toe-off (deg), heel-off")
        for g in gait:
            lines.append(
                f"  {g.footstep:2d} {g.foot:<5}  {g.step_length:.2f} m  {g.heel_strike_deg:+6.1f} "
                f"/ {g.toe_off_deg:+5.1f}  {g.heel_off}"
            )
    status = "converged" if p.converged else "NOT converged"
    lines.append(
        f"solver     stage 1 ({p.com_zmp.solver}) {p.iterations} Gauss-Newton iterations, "
        f"{status}, {p.stage1_time_s * 1e3:.1f} ms; stage 2 {p.stage2_time_s * 1e3:.1f} ms"
    )
    return lines


def run(args: argparse.Namespace) -> int:
    from planner.plan import plan
    from planner.scenario import load_scenario
    from sim.run import check_scenario

    if not (math.isfinite(args.dt) and args.dt > 0.0):
        raise HeeltoeError(f"--dt: {args.dt!r}; must be a step > 0 s")
    out = _target(args.out, "--out") if args.out else None
    plot = _target(args.plot, "--plot") if args.plot else None
    if plot is not None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        kinds = FigureCanvasAgg.get_supported_filetypes()
        if plot.suffix.lstrip(".").lower() not in kinds:
            raise HeeltoeError(
                f"--plot {args.plot}: unknown image type; allowed: {', '.join(sorted(kinds))}"
            )
    sc = load_scenario(scenarios.resolve(args.scenario))
    check_scenario(sc)  # the tables the planner carries untouched, too
    p = plan(sc, solver=args.solver)
    arrays = p.to_arrays(args.dt) if out else None
    for line in summary_lines(p):
        print(line)
    if plot is not None:
        from planner.plot import save_plot

        fmt = plot.suffix.lstrip(".").lower()
        _write_atomic(plot, lambda f: save_plot(p, f, fmt=fmt))
        print(f"wrote      {plot}")
    if out is not None and arrays is not None:
        npz = arrays
        # numpy's stub types **kwds against savez's allow_pickle: bool
        _write_atomic(out, lambda f: np.savez(f, **npz))  # type: ignore[arg-type]
        print(f"wrote      {out} ({len(npz['t'])} samples every {args.dt * 1e3:g} ms)")
    if not p.converged:
        print("warning: stage 1 did not converge; the plan may violate its ZMP bounds")
    return 0
