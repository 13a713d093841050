"""``heeltoe info RUN.mcap``: a short summary of a log.

Prints the scenario, robot and QP back end, the versions and git commit of the run, its
simulated duration, how it ended, the speed and tracking figures of the run summary, its
torque figures per joint group (with the share of ticks in which the IK's bounds acted), the
QP solve times and the channels (schema, message count, rate). When the summary has no tracking
figures (a run that was aborted), they are recomputed from the logged time series with the
run loop's own definitions (:mod:`sim.summary`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from sim.log.mcap_log import RunLog, channels, read_log
from sim.summary import summary_from_log
from sim.torque_stats import HF_CUT_HZ, SKIP_S


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "info",
        help="summary of an MCAP log (scenario, duration, channels, outcome, tracking)",
        description="Print a short summary of an MCAP log written by heeltoe run --log.",
    )
    p.add_argument("log", metavar="RUN.mcap", help="log written by heeltoe run --log")
    p.set_defaults(func=run)


def _step_period(log: RunLog) -> float | None:
    from planner.errors import HeeltoeError
    from planner.scenario import parse_scenario

    try:
        t = parse_scenario(log.scenario_text, log.scenario_path or "log").timing
    except HeeltoeError:
        return None
    return t.ssp + t.dsp


def _fmt(v: Any, unit: str = "", digits: int = 2) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{digits}f}{unit}"
    return f"{v}{unit}"


def describe(path: str | Path) -> list[str]:
    """The lines that ``heeltoe info`` prints."""
    path = Path(path)
    log = read_log(path)
    s, run = log.summary, log.run
    lines = [
        f"file       {path} ({path.stat().st_size / 1e6:.1f} MB; "
        + ("summary and index present)" if log.complete else "INCOMPLETE: no summary section)")
    ]
    desc = ""
    if log.scenario_text:
        for line in log.scenario_text.splitlines():
            if line.strip().startswith("description"):
                desc = line.split("=", 1)[1].strip().strip('"')
                break
    lines.append(f"scenario   {log.scenario_path or '?'}" + (f": {desc}" if desc else ""))
    lines.append(
        f"robot      {run.get('robot', s.get('robot', '?'))}, "
        f"QP back end {run.get('qp_backend', s.get('qp_backend', '?'))}, "
        f"{len(log.joint_names)} joints"
    )
    v, g = log.metadata.get("versions", {}), log.metadata.get("git", {})
    commit = g.get("commit", "?")[:12] + (" (dirty)" if g.get("dirty") == "true" else "")
    backend = str(run.get("qp_backend", s.get("qp_backend", "")))
    qp_pkg = next((p for p in ("daqp", "osqp", "proxsuite", "clarabel") if p in backend), None)
    qp_ver = f", {qp_pkg} {v[qp_pkg]}" if qp_pkg and qp_pkg in v else ""
    lines.append(
        f"software   heeltoe {v.get('heeltoe', '?')} at {commit}; mujoco {v.get('mujoco', '?')}, "
        f"pin {v.get('pin', '?')}, qpsolvers {v.get('qpsolvers', '?')}{qp_ver}, "
        f"python {v.get('python')}"
    )
    ts = log.ts
    n = len(ts["t"])
    dur = float(ts["t"][-1] - ts["t"][0] + run.get("timestep_s", 1e-3)) if n else 0.0
    lines.append(
        f"duration   {dur:.3f} s simulated, {n} ticks; states and poses at "
        f"{run.get('rate_hz', '?')} Hz"
    )
    ended = s.get("ended", "?")
    if s.get("fell"):
        ended += f" at t = {_fmt(s.get('fall_time_s'), ' s', 3)} ({s.get('fall_reason', '')})"
    if s.get("error"):
        ended += f" ({s['error']})"
    lines.append(f"ended      {ended}")
    fig = s
    note = ""
    if "zmp_rms_mm" not in s and n:
        fig = summary_from_log(log, _step_period(log))
        note = " (recomputed from the log)"
    if "zmp_rms_mm" in fig:
        step = f", longest step {_fmt(s['longest_step_m'], ' m')}" if "longest_step_m" in s else ""
        lines.append(
            f"speed      distance {_fmt(fig.get('distance_m'), ' m', 3)}, "
            f"mean {_fmt(fig.get('mean_speed_kmh'), ' km/h')}, "
            f"peak {_fmt(fig.get('peak_speed_kmh'), ' km/h')}{step}{note}"
        )
        rms, peak = fig.get("zmp_rms_mm") or {}, fig.get("zmp_peak_mm") or {}
        lines.append(
            f"tracking   ZMP RMS {_fmt(rms.get('all'), ' mm', 1)} "
            f"(right {_fmt(rms.get('right'), '', 1)}, left {_fmt(rms.get('left'), '', 1)}), "
            f"peak {_fmt(peak.get('all'), ' mm', 1)}; "
            f"weight RMS {_fmt(fig.get('weight_rms'), '', 3)}, "
            f"peak {_fmt(fig.get('weight_peak'), '', 3)}{note}"
        )
    reach = s.get("leg_reach_mm") or {}
    if reach:
        swing, contact = (_fmt(reach.get(k), " mm", 1) for k in ("swing", "contact"))
        lines.append(
            f"leg reach  the plan's ankles beyond the stretched legs: in swing {swing}, "
            f"in contact {contact} (> 0: out of reach)"
            + (f"; the CoM lowered by up to {s['reach_drop_mm']:.0f} mm to reach"
               if s.get("reach_drop_mm") else "")
        )  # fmt: skip
    sat, hf = s.get("torque_saturation_pct") or {}, s.get("torque_hf_share") or {}
    if sat or hf:
        groups = list(sat or hf)
        at = " / ".join(_fmt(sat.get(g), "", 1) for g in groups)
        share = " / ".join(_fmt(100 * hf[g] if g in hf else None, "", 1) for g in groups)
        bounded = ""
        if "ik_bounded_pct" in s:
            bounded = f"; the IK at a bound in {s['ik_bounded_pct']:.1f} % of them"
        lines.append(
            f"torques    {' / '.join(groups)}: at a limit in {at} % of the ticks after "
            f"{SKIP_S:g} s, variance above {HF_CUT_HZ:g} Hz {share} %{bounded}"
        )
    if n:
        st = ts["qp_solve_time_s"] * 1e6
        lines.append(
            f"QP         {int(np.sum(ts['qp_status'] != 'solved'))} ticks not solved; solve time "
            f"median {np.median(st):.0f} us, p99 {np.percentile(st, 99):.0f} us"
        )
    if "real_time_factor" in s:
        lines.append(f"real time  factor {_fmt(s['real_time_factor'])}")
    lines.append("channels")
    infos = channels(path) if log.complete else []
    counts = {c.topic: c.count for c in infos} or log.counts
    names = {c.topic: c.schema_name for c in infos}
    width = max((len(t) for t in counts), default=0)
    for topic, count in counts.items():
        rate = f"{count / dur:7.1f} Hz" if dur > 0 and count > 1 else ""
        lines.append(f"  {topic:<{width}}  {names.get(topic, ''):<26} {count:>7} msgs {rate}")
    return lines


def run(args: argparse.Namespace) -> int:
    print("\n".join(describe(args.log)))
    return 0
