"""docs/results.md from the sweep tables: the paper's experiments, one section each.

Each :class:`Experiment` names its sweep file in ``scenarios/sweeps/`` and turns the sweep's
rows (and, where it needs them, the runs' MCAP logs) into a figure, a table and the difference
from the paper stated in numbers. :func:`write_report` runs the sweeps that are asked for
(``heeltoe sweep`` underneath) and writes the document; nothing in it is typed by hand.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import HeeltoeError
from sim.analysis import figures
from sim.analysis.gait import EARLY, FLAT, HEEL_OFF_DSP, HEEL_OFF_SSP, classify_steps
from sim.sweep.execute import log_path
from sim.sweep.spec import Sweep, load_sweep
from sim.sweep.table import read_rows

#: Experiments whose sweeps cannot be written yet, and why.
PENDING = (
    "Pushes: the largest impulse survived per direction and gait phase, flat contact and "
    "heel-to-toe, with and without replanning; waits for the scenarios' `[[disturbances]]` "
    "and replanning.",
)
#: The command that regenerates the whole document (run from the repository's root).
COMMAND = "heeltoe report scenarios/sweeps/ --out docs/ --rerun --workers 2"
SHORT_KIND = {FLAT: "flat", HEEL_OFF_DSP: "DSP", HEEL_OFF_SSP: "SSP", EARLY: "early"}


class ReportError(HeeltoeError):
    """A sweep's rows or logs that the report needs are missing."""


@dataclass
class Context:
    """What an experiment's analysis reads: its sweep, rows and logs, where figures go."""

    name: str
    sweep: Sweep
    rows: list[dict[str, Any]]
    logs_dir: Path
    figures_dir: Path

    def log_file(self, index: int) -> Path:
        return Path(log_path(self.logs_dir, index, len(self.sweep.runs)))

    def log(self, index: int) -> Any:
        from sim.log.mcap_log import read_log

        return read_log(self.log_file(index))

    def scenario(self, index: int) -> Any:
        from planner.scenario import parse_scenario

        run = self.sweep.runs[index]
        return parse_scenario(run.text, run.label)

    def figure(self, suffix: str = "") -> Path:
        return self.figures_dir / f"results_{self.name}{suffix}.png"


@dataclass(frozen=True)
class Section:
    """An experiment's findings: what was run, the figure, a table, the difference."""

    here: str
    figure: Path
    table: str
    difference: str


@dataclass(frozen=True)
class Experiment:
    name: str
    title: str
    claim: str
    needs_logs: bool
    analyse: Callable[[Context], Section]


# ------------------------------------------------------------------------------ helpers
def gait_of(row: dict[str, Any], rows: list[dict[str, Any]]) -> str:
    """``"flat contact"`` when the run's l_flat is beyond every step of the sweep's ``rows``
    (eq. (19): no step pitches the feet), else ``"heel-to-toe"``."""
    longest = max(max(r.get("walk.step_lengths") or [r["longest_step_m"] or 0.0]) for r in rows)
    return "flat contact" if row["planner.l_flat"] > longest else "heel-to-toe"


def outcome(row: dict[str, Any]) -> str:
    if row["status"] == "completed":
        return "walks"
    if row["status"] == "fell":
        return f"falls at {row['fall_time_s']:.2f} s"
    return f"{row['status']} ({row['reason']})"


def table(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines)


def _f(x: float | None, fmt: str = ".1f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def held_length(row: dict[str, Any]) -> float:
    return float(max(row["walk.step_lengths"]))


# ------------------------------------------------------------------------------ 1, 5: reach
def analyse_reach(ctx: Context, paper: tuple[float, float, float] | None) -> Section:
    """Longest held step and peak speed per gait; ``paper``: (flat failed at, heel-to-toe
    reached, its top speed km/h) when the paper has numbers for this robot."""
    by_gait: dict[str, dict[float, dict[str, Any]]] = {}
    for r in ctx.rows:
        by_gait.setdefault(gait_of(r, ctx.rows), {})[held_length(r)] = r
    gaits = [g for g in ("flat contact", "heel-to-toe") if g in by_gait]
    lengths = sorted({L for g in gaits for L in by_gait[g]})
    series = {
        g: [(L, r["peak_speed_kmh"], r["status"] == "completed") for L, r in sorted(d.items())]
        for g, d in by_gait.items()
    }
    robot = ctx.rows[0]["robot"] if ctx.rows else "?"
    fig = figures.reach_figure(ctx.figure(), series, f"{robot}: peak speed by held step length")
    body = []
    for L in lengths:
        cells = [f"{L:.2f}"]
        for g in gaits:
            r = by_gait[g].get(L)
            if r is None:
                cells.append("-")
            elif r["status"] == "completed":
                cells.append(f"walks, {r['peak_speed_kmh']:.2f} km/h")
            else:
                cells.append(outcome(r))
        body.append(cells)
    best: dict[str, tuple[float | None, float | None, float | None]] = {}
    for g in gaits:
        walked = [L for L, r in by_gait[g].items() if r["status"] == "completed"]
        failed = [L for L, r in by_gait[g].items() if r["status"] != "completed"]
        top = max((r["peak_speed_kmh"] for r in by_gait[g].values()
                   if r["status"] == "completed"), default=None)  # fmt: skip
        best[g] = (max(walked, default=None), min(failed, default=None), top)
    parts = []
    for g in gaits:
        longest, first_fail, top = best[g]
        s = f"{g} walks held steps up to {_f(longest, '.2f')} m"
        if top is not None:
            s += f" (peak {top:.2f} km/h)"
        s += f", first fails at {first_fail:.2f} m" if first_fail is not None else ", fails at none"
        parts.append(s)
    diff = "Here: " + "; ".join(parts) + "."
    if paper is not None and len(gaits) == 2:
        flat_fail, ht_reach, ht_speed = paper
        lf, ff, _ = best["flat contact"]
        lh, _, th = best["heel-to-toe"]
        diff += (
            f" The paper: flat contact became unstable at {flat_fail:.2f} m, heel-to-toe "
            f"reached {ht_reach:.2f} m and {ht_speed:.1f} km/h."
        )
        if lf is not None:
            diff += f" Flat contact walks {lf - flat_fail:+.2f} m beyond the paper's failure."
        if lh is not None:
            diff += f" Heel-to-toe reaches {lh - ht_reach:+.2f} m against the paper's reach"
            diff += f" and {th - ht_speed:+.2f} km/h against its top speed." if th else "."
    if len(gaits) == 2 and best["flat contact"][0] is not None and best["heel-to-toe"][0]:
        gain = best["heel-to-toe"][0] - best["flat contact"][0]
        diff += f" Heel-to-toe adds {gain:+.2f} m of held step over flat contact"
        diff += " (the paper: +0.33 m)." if paper is not None else "."
    return Section(_here(ctx), fig, table(["held step (m)", *gaits], body), diff)


def _here(ctx: Context) -> str:
    n = len(ctx.rows)
    run_s = sum(r["wall_s"] or 0.0 for r in ctx.rows)
    return (
        f"{ctx.sweep.description} ({n} runs of `{Path(ctx.sweep.base).name}`; "
        f"{run_s / 60:.1f} min of run time in total)."
    )


# ------------------------------------------------------------------------------ 2: gait types
def analyse_gait(ctx: Context) -> Section:
    from planner.plan import plan as make_plan
    from sim.analysis.traces import gait_traces, plan_gait_traces

    cols: dict[str, dict[float, Counter]] = {}
    points: dict[str, list[tuple[float, str]]] = {}
    falls = []
    dsp_values = sorted({r["walk.dsp"] for r in ctx.rows})
    for r in ctx.rows:
        sc = ctx.scenario(r["run"])
        lengths = list(sc.walk.step_lengths)
        g = plan_gait_traces(make_plan(sc))
        plan_steps = classify_steps(g.t, g.contact, g.pitch)
        key_p, key_s = f"DSP {r['walk.dsp']:g} s, plan", f"DSP {r['walk.dsp']:g} s, MuJoCo"
        for k, s in enumerate(plan_steps[: len(lengths)]):
            if lengths[k] > 0:
                cols.setdefault(key_p, {}).setdefault(lengths[k], Counter())[s.kind] += 1
                points.setdefault(key_p, []).append((lengths[k], s.kind))
        if r["status"] == "fell":
            falls.append(f"max {max(lengths):.1f} m at DSP {r['walk.dsp']:g} s fell at "
                         f"{r['fall_time_s']:.2f} s")  # fmt: skip
        m = gait_traces(ctx.log(r["run"]))
        for s in classify_steps(m.t, m.contact, m.pitch):
            k = int(np.argmin([abs(p.liftoff_t - s.liftoff_t) for p in plan_steps]))
            if abs(plan_steps[k].liftoff_t - s.liftoff_t) > 0.2 or k >= len(lengths):
                continue
            if s.touchdown_t is None and r["status"] == "fell":
                continue  # lifted off and fell before landing: not a whole step
            if lengths[k] > 0:
                cols.setdefault(key_s, {}).setdefault(lengths[k], Counter())[s.kind] += 1
                points.setdefault(key_s, []).append((lengths[k], s.kind))
    order = [f"DSP {d:g} s, {w}" for d in dsp_values for w in ("plan", "MuJoCo")]
    order = [k for k in order if k in cols]
    fig = figures.gait_map_figure(
        ctx.figure(), {k: points[k] for k in order}, "Each step's gait type (Talos)"
    )
    lengths_all = sorted({L for k in order for L in cols[k]})
    body = []
    for L in lengths_all:
        row = [f"{L:.1f}"]
        for k in order:
            c = cols[k].get(L)
            cell = ", ".join(f"{SHORT_KIND[x]} {n}" for x, n in sorted(c.items())) if c else "-"
            row.append(cell)
        body.append(row)

    def total(key: str, kind: str) -> int:
        return sum(c[kind] for c in cols.get(key, {}).values())

    parts = []
    for d in dsp_values:
        kp, ks = f"DSP {d:g} s, plan", f"DSP {d:g} s, MuJoCo"
        n_p, n_s = (
            sum(sum(c.values()) for c in cols.get(kp, {}).values()),
            sum(sum(c.values()) for c in cols.get(ks, {}).values()),
        )
        parts.append(
            f"at DSP {d:g} s the plan's {n_p} steps are {total(kp, FLAT)} flat, "
            f"{total(kp, HEEL_OFF_DSP)} heel-off in DSP, {total(kp, HEEL_OFF_SSP)} heel-off in "
            f"SSP, {total(kp, EARLY)} early; MuJoCo's {n_s} steps are {total(ks, FLAT)} flat, "
            f"{total(ks, HEEL_OFF_DSP)} heel-off in DSP, {total(ks, HEEL_OFF_SSP)} heel-off in "
            f"SSP, {total(ks, EARLY)} early"
        )
    dsp_sim = sum(total(f"DSP {d:g} s, MuJoCo", HEEL_OFF_DSP) for d in dsp_values)
    dsp_plan = sum(total(f"DSP {d:g} s, plan", HEEL_OFF_DSP) for d in dsp_values)
    diff = "Here: " + "; ".join(parts) + ". "
    diff += (
        f"The plan has heel-off during double support in {dsp_plan} steps, the simulated robot "
        f"in {dsp_sim}: "
    )
    if dsp_plan == 0 and dsp_sim == 0:
        diff += "neither shows the paper's Fig. 9b gait (flat -> heel-off in DSP -> SSP)."
    elif dsp_plan == 0:
        diff += "the simulated robot does roll off during double support where the plan does not."
    else:
        diff += "the paper's Fig. 9b gait appears."
    if falls:
        diff += " MuJoCo's steps are counted up to a fall: " + "; ".join(falls) + "."
    header = ["step (m)", *order]
    return Section(_here(ctx), fig, table(header, body), diff)


# ------------------------------------------------------------------------------ 3: sole shape
def analyse_sole(ctx: Context) -> Section:
    from sim.analysis.traces import gait_traces, support_mask, zmp_error_x
    from sim.analysis.zmp_spikes import WINDOW_S, touchdowns, zmp_spikes

    body, panels, marks, metrics = [], [], [], {}
    for r in ctx.rows:
        kind = r["sole"]["kind"] if isinstance(r.get("sole"), dict) else str(r.get("sole"))
        lg = ctx.log(r["run"])
        g = gait_traces(lg)
        sup = support_mask(lg)
        cs = touchdowns(g.t, g.contact)
        m = zmp_spikes(g.t, sup, zmp_error_x(lg), cs)
        metrics[kind] = m
        body.append([
            kind, outcome(r), f"{_f(m.after_contact_peak_mm)} / {_f(m.after_contact_rms_mm)}",
            f"{_f(m.stance_peak_mm)} / {_f(m.stance_rms_mm)}", str(m.contacts),
            _f(r.get("zmp_rms_mm.all")),
        ])  # fmt: skip
        # the support foot's ZMP x (the more loaded one), 1.5 s around the middle contact
        ts = lg.ts
        w = np.stack([ts["w_r_ref"], ts["w_l_ref"]], axis=1)
        foot = np.argmax(w, axis=1)
        idx = np.arange(g.t.size)
        meas = np.stack([ts["zmp_r_meas_foot"][:, 0], ts["zmp_l_meas_foot"][:, 0]], 1)
        ref = np.stack([ts["zmp_r_ref_foot"][:, 0], ts["zmp_l_ref_foot"][:, 0]], 1)
        ok = sup[idx, foot]
        mx = np.where(ok, 1e3 * meas[idx, foot], np.nan)
        rx = np.where(ok, 1e3 * ref[idx, foot], np.nan)
        tc = [g.t[k] for _, k in cs]
        mid = tc[len(tc) // 2] if tc else g.t[-1] / 2
        sel = (g.t >= mid - 0.5) & (g.t <= mid + 1.0)
        panels.append((f"{kind} sole", g.t[sel], mx[sel], rx[sel]))
        marks.append([x for x in tc if mid - 0.5 <= x <= mid + 1.0])
    fig = figures.zmp_figure(ctx.figure(), panels, marks)
    diff = (
        "Here: "
        + "; ".join(
            f"{k} sole: {_f(m.after_contact_peak_mm)} mm peak and "
            f"{_f(m.after_contact_rms_mm)} mm RMS in the {WINDOW_S:g} s after heel contact, "
            f"{_f(m.stance_peak_mm)} / "
            f"{_f(m.stance_rms_mm)} mm over the stance"
            for k, m in metrics.items()
        )
        + "."
    )
    c, o = metrics.get("clothoid"), metrics.get("circular")
    if c and o and c.after_contact_peak_mm and o.after_contact_peak_mm:
        ratio = c.after_contact_peak_mm / o.after_contact_peak_mm
        verdict = "smaller" if ratio < 1 else "larger"
        diff += (
            f" The clothoid sole's spike after heel contact is {ratio:.2f} times the circular "
            f"sole's ({verdict}); the paper shows it much smaller."
        )
    header = ["sole", "result", "after heel contact: peak / RMS (mm)",
              "whole stance: peak / RMS (mm)", "heel contacts", "summary ZMP RMS (mm)"]  # fmt: skip
    return Section(_here(ctx), fig, table(header, body), diff)


# ------------------------------------------------------------------------------ 4: knee
def analyse_knee(ctx: Context) -> Section:
    from sim.analysis.knee import knee_cycles
    from sim.analysis.traces import gait_traces, knee_trace

    curves, body, mins = [], [], {}
    held_all = sorted({held_length(r) for r in ctx.rows})
    for r in ctx.rows:
        L, gait = held_length(r), gait_of(r, ctx.rows)
        lg = ctx.log(r["run"])
        ref = gait_traces(lg, reference=True)
        steps = classify_steps(ref.t, ref.contact, ref.pitch)
        lengths = list(r["walk.step_lengths"])
        held = [s for k, s in enumerate(steps[: len(lengths)]) if lengths[k] == L]
        if len(held) < 2 or held[0].touchdown_t is None:
            continue
        t0 = held[0].touchdown_t - 0.1
        t1 = max(s.touchdown_t or 0.0 for s in held) + 0.1
        t, knee, contact = knee_trace(lg, "right")
        kc = knee_cycles(t, knee, contact, t_range=(t0, t1))
        if not kc.cycles_rad.shape[0]:
            continue
        lo = float(np.mean(kc.liftoff_phase))
        mn = float(np.degrees(np.mean(kc.min_near_liftoff_rad)))
        mins[(L, gait)] = mn
        style = "-" if L == held_all[-1] else "--"
        curves.append((f"{gait}, {L:.1f} m", kc.phase, np.degrees(kc.mean_rad), lo, style))
        body.append([f"{L:.1f}", gait, outcome(r), f"{mn:.1f}",
                     f"{np.degrees(kc.mean_rad.min()):.1f}", f"{100 * lo:.0f}",
                     str(kc.cycles_rad.shape[0])])  # fmt: skip
    fig = figures.knee_figure(
        ctx.figure(), curves, "Right knee over the gait cycle (held steps, Talos)"
    )
    parts = []
    for L in held_all:
        a, b = mins.get((L, "flat contact")), mins.get((L, "heel-to-toe"))
        if a is not None and b is not None:
            parts.append(
                f"at {L:.1f} m steps the knee's minimum near lift-off is {a:.1f} deg flat-footed "
                f"and {b:.1f} deg heel-to-toe ({b - a:+.1f} deg)"
            )
    diff = "Here: " + ("; ".join(parts) if parts else "no whole held cycles") + "."
    diff += (
        " The paper: flat-footed, the knee is almost fully stretched near lift-off and landing;"
        " heel-to-toe, much less near lift-off."
    )
    header = ["held step (m)", "gait", "result", "min knee near lift-off (deg)",
              "min knee over the cycle (deg)", "lift-off (% of cycle)", "cycles"]  # fmt: skip
    return Section(_here(ctx), fig, table(header, body), diff)


EXPERIMENTS = (
    Experiment(
        "reach_talos",
        "Reach and speed (Talos)",
        "Kaleido (life-size, CoM 0.98 m): flat-contact walking became unstable at 0.47 m "
        "steps; heel-to-toe walking reached 0.8 m steps and 4.6 km/h (Section 4).",
        False,
        lambda ctx: analyse_reach(ctx, (0.47, 0.8, 4.6)),
    ),
    Experiment(
        "gait_types",
        "Gait types (Talos)",
        "Fig. 9: at DSP 0.05 s the walk goes from flat contact straight to heel-off during "
        "single support; at DSP 0.2 s from flat contact to heel-off during double support, "
        "then to heel-off during single support.",
        True,
        analyse_gait,
    ),
    Experiment(
        "sole_shape",
        "Sole shape and ZMP tracking (Talos)",
        "Fig. 11: the support foot's ZMP in its own frame tracks the reference with much "
        "smaller spikes on the clothoid sole than on the circular sole, at the transition "
        "from heel contact to mid-stance.",
        True,
        analyse_sole,
    ),
    Experiment(
        "knee_stretch",
        "Knee stretch (Talos)",
        "Fig. 10: flat-footed, the knee becomes almost fully stretched near lift-off and "
        "landing, and its first stretch comes after lift-off; heel-to-toe, knee stretching "
        "near lift-off is significantly reduced.",
        True,
        analyse_knee,
    ),
    Experiment(
        "reach_g1",
        "Reach and speed (Unitree G1)",
        "The paper simulates only its life-size robot (flat contact unstable at 0.47 m, "
        "heel-to-toe 0.8 m, 4.6 km/h); the G1 is smaller (standing CoM 0.69 m against Talos's "
        "0.88 m), so its steps are compared with its own flat-contact reach.",
        False,
        lambda ctx: analyse_reach(ctx, None),
    ),
)


# ------------------------------------------------------------------------------ the document
def write_report(
    sweeps_dir: str | Path,
    out: str | Path,
    *,
    results: str | Path | None = None,
    logs: str | Path | None = None,
    run: bool = False,
    rerun: bool = False,
    only: tuple[str, ...] = (),
    workers: int | None = None,
    timeout_s: float | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    say: Callable[[str], None] = lambda _t: None,
) -> Path:
    """Write ``<out>/results.md`` and its figures (``<out>/figures/``) from the sweeps in
    ``sweeps_dir``; ``run`` runs the sweeps whose rows (or logs) are missing, ``rerun`` all
    of them. Returns the document's path."""
    from sim.sweep.execute import run_sweep

    out = Path(out)
    results = Path(results) if results is not None else out / "results"
    logs = Path(logs) if logs is not None else results / "logs"
    known = [e.name for e in EXPERIMENTS]
    for name in only:
        if name not in known:
            raise ReportError(f"--only {name}: no such experiment; allowed: {', '.join(known)}")
    sections: list[str] = []
    missing: list[str] = []
    for number, e in enumerate(EXPERIMENTS, start=1):
        sweep_file = Path(sweeps_dir) / f"{e.name}.toml"
        csv = results / f"{e.name}.csv"
        selected = not only or e.name in only
        if not sweep_file.exists():
            missing.append(f"{number}. {e.title}: no sweep file `{sweep_file.name}` yet.")
            continue
        sweep = load_sweep(sweep_file)
        logs_dir = logs / e.name
        if selected and (run or rerun):
            complete = csv.exists() and len(read_rows(csv)) == len(sweep.runs)
            have_logs = not e.needs_logs or all(
                Path(log_path(logs_dir, r.index, len(sweep.runs))).exists() for r in sweep.runs
            )
            if rerun or not complete or not have_logs:
                fresh = rerun or not have_logs
                say(f"running {sweep_file} ({len(sweep.runs)} runs) -> {csv}")
                outcome = run_sweep(
                    sweep, csv, workers=workers, ray_address=ray_address, timeout_s=timeout_s,
                    logs=logs_dir if e.needs_logs else None, resume=not fresh and csv.exists(),
                    overwrite=fresh, progress=progress,
                )  # fmt: skip
                if outcome.interrupted:
                    raise ReportError(f"{sweep_file}: interrupted; rows so far in {csv}")
        try:
            ctx = _context(e, sweep, sweep_file, csv, logs_dir, out)
        except ReportError as exc:
            if selected:
                raise
            missing.append(f"{number}. {e.title}: {exc}")
            continue
        say(f"analysing {e.name}")
        s = e.analyse(ctx)
        sections.append(_section(number, e, s, sweep_file, out))
    missing += [f"{len(EXPERIMENTS) + k + 1}. {p}" for k, p in enumerate(PENDING)]
    doc = _document(sections, missing)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.md"
    path.write_text(doc, encoding="utf-8")
    return path


def _context(
    e: Experiment, sweep: Sweep, sweep_file: Path, csv: Path, logs_dir: Path, out: Path
) -> Context:
    if not csv.exists():
        raise ReportError(f"{csv}: no rows for {e.name}; --run runs its sweep ({sweep_file})")
    rows = read_rows(csv)
    if len(rows) < len(sweep.runs):
        raise ReportError(f"{csv}: {len(rows)} of {len(sweep.runs)} rows; --run completes it")
    ctx = Context(e.name, sweep, rows, logs_dir, out / "figures")
    if e.needs_logs:
        absent = [r["run"] for r in rows if not ctx.log_file(r["run"]).exists()]
        if absent:
            raise ReportError(
                f"{e.name}: the logs of runs {absent} are not in {logs_dir}; --run reruns it"
            )
    return ctx


def _section(number: int, e: Experiment, s: Section, sweep_file: Path, out: Path) -> str:
    fig = s.figure.relative_to(out) if s.figure.is_relative_to(out) else s.figure
    return "\n\n".join([
        f"## {number}. {e.title}",
        f"**The paper.** {e.claim}",
        f"**Here.** {s.here}",
        f"![{e.title}]({fig.as_posix()})",
        s.table,
        f"**Difference.** {s.difference}",
        f"**Regenerate.** `heeltoe report scenarios/sweeps/ --out docs/ --rerun --only {e.name}` "
        f"(the sweep `scenarios/sweeps/{sweep_file.name}`; rows in "
        f"`docs/results/{e.name}.csv`).",
    ])  # fmt: skip


def _document(sections: list[str], missing: list[str]) -> str:
    from sim.versions import git_info

    commit = git_info().get("commit", "unavailable")
    head = [
        "# Results: the paper's experiments as sweeps",
        "",
        "Generated by `heeltoe report` from the sweep tables in `docs/results/` "
        "(do not edit by hand). Every number below comes from the sweep named in its section; "
        f"all of them are regenerated by `{COMMAND}` (see docs/scenarios.md for sweep files).",
        "",
        f"Code: commit `{commit[:12]}`.",
    ]
    if missing:
        head += ["", "Not measured yet:", "", *[f"- {m}" for m in missing]]
    return "\n".join(head) + "\n\n" + "\n\n".join(sections) + "\n"
