"""docs/results.md from the sweep tables: the paper's experiments, one section each.

Each :class:`Experiment` names its sweep file in ``scenarios/sweeps/`` and turns the sweep's
rows (and, where it needs them, the runs' MCAP logs) into a figure, a table and the difference
from the paper stated in numbers. :func:`write_report` runs the sweeps that are asked for
(``heeltoe sweep`` underneath) and writes the document; nothing in it is typed by hand.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.errors import HeeltoeError, ScenarioError
from sim.analysis import figures
from sim.analysis.gait import EARLY, FLAT, HEEL_OFF_DSP, HEEL_OFF_SSP, classify_steps
from sim.sweep.execute import log_path
from sim.sweep.spec import Sweep, load_sweep
from sim.sweep.table import read_rows

if TYPE_CHECKING:
    from planner.plan import Plan
    from planner.scenario import Scenario
    from sim.log.mcap_log import RunLog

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

    def log(self, index: int) -> RunLog:
        from sim.log.mcap_log import read_log

        return read_log(self.log_file(index))

    def scenario(self, index: int) -> Scenario:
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
    #: the finding in a few words, for the summary table at the top
    short: str = ""


@dataclass(frozen=True)
class Experiment:
    name: str
    title: str
    claim: str
    needs_logs: bool
    analyse: Callable[[Context], Section]
    #: the paper's claim in a few words, for the summary table at the top
    paper_short: str = ""
    #: what its sweep needs that may not exist yet (said when the sweep file is absent)
    requires: str = ""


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
#: the sweep row's column of the summary's ``leg_reach_mm.swing`` (absent in older rows)
REACH_SWING = "leg_reach_mm.swing"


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
            hit = by_gait[g].get(L)
            if hit is None:
                cells.append("-")
                continue
            if hit["status"] == "completed":
                cell = f"walks, {hit['peak_speed_kmh']:.2f} km/h"
            else:
                cell = outcome(hit)
            if hit.get(REACH_SWING) is not None:
                cell += f"; reach {hit[REACH_SWING]:+.0f} mm"
            cells.append(cell)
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
    reasons = Counter(
        re.sub(r"[0-9.]+ (m|deg) (below|beyond)", r"\2", str(r["reason"]))
        for r in ctx.rows
        if r["status"] == "fell"
    )
    if reasons:
        diff += " The falls: " + ", ".join(f"{why} ({n})" for why, n in reasons.most_common()) + "."
    if any(why.startswith("base height") for why in reasons):
        from sim.runner import FallCriteria

        standing = standing_base_height(robot)
        fraction = FallCriteria().min_base_height_fraction
        diff += (
            f" A fall by base height is the base below {fraction:g} of its standing height "
            f"(sim.runner.FallCriteria): {fraction * standing:.2f} m for {robot}, whose base "
            f"stands {standing:.2f} m above its soles in its reference posture."
        )
    reach = {
        g: [L for L, r in sorted(by_gait[g].items()) if (r.get(REACH_SWING) or -1.0) > 0.0]
        for g in gaits
    }
    if any(r.get(REACH_SWING) is not None for r in ctx.rows):
        diff += (
            ' "reach": how far the plan puts a swinging foot\'s ankle beyond the stretched '
            "leg, the largest over the walk (the summary's leg_reach_mm.swing; > 0: out of "
            "reach): "
            + "; ".join(
                f"{g} plans leave the legs' reach from {reach[g][0]:.2f} m on"
                if reach[g]
                else f"{g} plans stay within the legs' reach"
                for g in gaits
            )
            + "."
        )
    if len(gaits) == 2 and best["flat contact"][0] is not None and best["heel-to-toe"][0]:
        gain = best["heel-to-toe"][0] - best["flat contact"][0]
        diff += f" Heel-to-toe adds {gain:+.2f} m of held step over flat contact"
        diff += " (the paper: +0.33 m)." if paper is not None else "."
    short = "; ".join(
        f"{g}: walks up to {_f(best[g][0], '.2f')} m"
        + (f", {best[g][2]:.2f} km/h" if best[g][2] is not None else "")
        for g in gaits
    )
    return Section(_here(ctx), fig, table(["held step (m)", *gaits], body), diff, short)


def standing_base_height(robot_name: str) -> float:
    """Height (m) of a robot's base above its soles in its reference posture (Pinocchio)."""
    import pinocchio as pin

    import models

    robot = models.get_robot(robot_name)
    model = models.build_pinocchio(robot)
    q = models.reference_configuration(robot, model)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    soles = [data.oMf[model.getFrameId(f.sole_frame)].translation[2] for f in robot.feet]
    return float(q[2] - np.mean(soles))


def _here(ctx: Context) -> str:
    n = len(ctx.rows)
    run_s = sum(r["wall_s"] or 0.0 for r in ctx.rows)
    commits = sorted({str(r.get("commit")) for r in ctx.rows if r.get("commit")})
    code = f"; code {', '.join(f'`{c}`' for c in commits)}" if commits else ""
    return (
        f"{ctx.sweep.description} ({n} runs of `{Path(ctx.sweep.base).name}`; "
        f"{run_s / 60:.1f} min of run time in total{code})."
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
        if sc.walk is None:
            raise ReportError(f"{sc.path}: the gait experiment varies [walk]; the run has none")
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
        for key in order:
            c = cols[key].get(L)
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
    short = f"heel-off in DSP: {dsp_plan} steps in the plan, {dsp_sim} in MuJoCo"
    return Section(_here(ctx), fig, table(header, body), diff, short)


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
    short = "ZMP x error peak after heel contact: " + ", ".join(
        f"{k} {_f(m.after_contact_peak_mm)} mm" for k, m in metrics.items()
    )
    return Section(_here(ctx), fig, table(header, body), diff, short)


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
        legs = [knee_cycles(*knee_trace(lg, foot), t_range=(t0, t1)) for foot in ("right", "left")]
        cycles = np.concatenate([kc.cycles_rad for kc in legs])
        if not cycles.shape[0]:
            continue
        phase = legs[0].phase
        mean = cycles.mean(axis=0)
        lo = float(np.mean(np.concatenate([kc.liftoff_phase for kc in legs])))
        near = np.concatenate([kc.min_near_liftoff_rad for kc in legs])
        mn = float(np.degrees(np.mean(near)))
        mins[(L, gait)] = mn
        style = "-" if L == held_all[-1] else "--"
        curves.append((f"{gait}, {L:.1f} m", phase, np.degrees(mean), lo, style))
        body.append([f"{L:.1f}", gait, outcome(r), f"{mn:.1f}",
                     f"{np.degrees(mean.min()):.1f}", f"{100 * lo:.0f}",
                     str(cycles.shape[0])])  # fmt: skip
    fig = figures.knee_figure(
        ctx.figure(), curves, "Knee over the gait cycle, both legs' held cycles (Talos)"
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
              "min knee over the cycle (deg)", "lift-off (% of cycle)",
              "cycles (both legs)"]  # fmt: skip
    L = held_all[-1] if held_all else 0.0
    a, b = mins.get((L, "flat contact")), mins.get((L, "heel-to-toe"))
    short = f"min knee near lift-off at {L:.1f} m: flat {_f(a)} deg, heel-to-toe {_f(b)} deg"
    return Section(_here(ctx), fig, table(header, body), diff, short)


# ------------------------------------------------------------------------------ 6: pushes
def push_direction(force: list[float]) -> str:
    """forward / backward / left / right: the larger horizontal component's sign (world)."""
    fx, fy = float(force[0]), float(force[1])
    if abs(fx) >= abs(fy):
        return "forward" if fx >= 0 else "backward"
    return "left" if fy >= 0 else "right"


def gait_phase(plan: Plan, t: float, dt: float = 1e-3) -> str:
    """``double support`` or ``single support, NN %`` of the plan at ``t`` (s)."""
    phase = plan.sample(t).phase
    if phase == "D":
        return "double support"
    start = t
    while start - dt >= 0.0 and plan.sample(start - dt).phase == phase:
        start -= dt
    end = t
    while end + dt <= plan.duration and plan.sample(end + dt).phase == phase:
        end += dt
    frac = (t - start) / max(end - start, dt)
    return f"single support, {100 * frac:.0f} %"


def analyse_pushes(ctx: Context) -> Section:
    import tomllib

    from planner.plan import plan as make_plan
    from planner.scenario import parse_scenario
    from sim.sweep.toml_write import dumps

    plans: dict[str, Plan] = {}
    cells: dict[tuple[str, str], dict[str, list[tuple[float, bool, dict]]]] = {}
    columns: list[str] = []
    for r in ctx.rows:
        run = ctx.sweep.runs[r["run"]]
        doc = tomllib.loads(run.text)
        (push,) = doc["disturbances"]
        doc.pop("disturbances")
        key = dumps(doc)
        if key not in plans:  # the walk without its push: the plan the push meets
            plans[key] = make_plan(parse_scenario(key, run.label))
        force = push["force"]
        impulse = float(np.linalg.norm(force)) * float(push.get("duration", 0.1))
        where = (push_direction(force), gait_phase(plans[key], float(push["t"])))
        loop = "replanning" if r.get("options.replan") else "open loop"
        col = f"{gait_of(r, ctx.rows)}, {loop}"
        if col not in columns:
            columns.append(col)
        cells.setdefault(where, {}).setdefault(col, []).append(
            (impulse, r["status"] == "completed", r)
        )
    columns.sort()
    best: dict[tuple[tuple[str, str], str], float] = {}
    body = []
    for where in sorted(cells):
        row = [where[0], where[1]]
        for col in columns:
            pts = sorted(cells[where].get(col, []), key=lambda x: x[0])
            ok = [i for i, survived, _ in pts if survived]
            bad = [i for i, survived, _ in pts if not survived]
            b = max(ok, default=0.0)
            best[(where, col)] = b
            text = f"{b:.0f} N s" if ok else "none"
            if bad:  # every impulse it fell at (not always all above the largest walked)
                text += " (falls at " + ", ".join(f"{x:.0f}" for x in sorted(set(bad))) + ")"
            row.append(text)
        body.append(row)
    fig = figures.push_figure(
        ctx.figure(),
        [f"{d}, {p}" for d, p in sorted(cells)],
        {c: [best[(w, c)] for w in sorted(cells)] for c in columns},
    )
    parts = []
    for gait in ("flat contact", "heel-to-toe"):
        o, rp = f"{gait}, open loop", f"{gait}, replanning"
        if o in columns and rp in columns:
            gains = [best[(w, rp)] - best[(w, o)] for w in cells]
            better = sum(g > 0 for g in gains)
            parts.append(
                f"{gait}: replanning survives a larger push in {better} of {len(gains)} cases "
                f"(median change {np.median(gains):+.0f} N s)"
            )
    for loop in ("open loop", "replanning"):
        f, h = f"flat contact, {loop}", f"heel-to-toe, {loop}"
        if f in columns and h in columns:
            d = [best[(w, h)] - best[(w, f)] for w in cells]
            parts.append(
                f"{loop}: heel-to-toe against flat contact, median {np.median(d):+.0f} N s"
            )
    diff = "Here: " + "; ".join(parts) + ". The paper has no push experiment."
    short = "; ".join(
        f"{c}: median largest {np.median([best[(w, c)] for w in cells]):.0f} N s" for c in columns
    )
    header = ["push", "phase", *columns]
    return Section(_here(ctx), fig, table(header, body), diff, short)


EXPERIMENTS = (
    Experiment(
        "reach_talos",
        "Reach and speed (Talos)",
        "Kaleido (life-size, CoM 0.98 m): flat-contact walking became unstable at 0.47 m "
        "steps; heel-to-toe walking reached 0.8 m steps and 4.6 km/h (Section 4).",
        False,
        lambda ctx: analyse_reach(ctx, (0.47, 0.8, 4.6)),
        "flat contact fails at 0.47 m; heel-to-toe 0.8 m, 4.6 km/h",
    ),
    Experiment(
        "gait_types",
        "Gait types (Talos)",
        "Fig. 9: at DSP 0.05 s the walk goes from flat contact straight to heel-off during "
        "single support; at DSP 0.2 s from flat contact to heel-off during double support, "
        "then to heel-off during single support.",
        True,
        analyse_gait,
        "heel-off in DSP at DSP 0.2 s (Fig. 9b)",
    ),
    Experiment(
        "sole_shape",
        "Sole shape and ZMP tracking (Talos)",
        "Fig. 11: the support foot's ZMP in its own frame tracks the reference with much "
        "smaller spikes on the clothoid sole than on the circular sole, at the transition "
        "from heel contact to mid-stance.",
        True,
        analyse_sole,
        "much smaller ZMP spikes on the clothoid sole",
    ),
    Experiment(
        "knee_stretch",
        "Knee stretch (Talos)",
        "Fig. 10: flat-footed, the knee becomes almost fully stretched near lift-off and "
        "landing, and its first stretch comes after lift-off; heel-to-toe, knee stretching "
        "near lift-off is significantly reduced.",
        True,
        analyse_knee,
        "flat: knee almost straight near lift-off; heel-to-toe: much less",
    ),
    Experiment(
        "reach_g1",
        "Reach and speed (Unitree G1)",
        "The paper simulates only its life-size robot (flat contact unstable at 0.47 m, "
        "heel-to-toe 0.8 m, 4.6 km/h); the G1 is smaller (standing CoM 0.69 m against Talos's "
        "0.88 m), so its steps are compared with its own flat-contact reach.",
        False,
        lambda ctx: analyse_reach(ctx, None),
        "(no G1 in the paper)",
    ),
    Experiment(
        "pushes",
        "Pushes",
        "Not in the paper. The largest push (impulse on the upper torso) survived per direction "
        "and gait phase, flat contact against heel-to-toe, with and without replanning.",
        False,
        analyse_pushes,
        "(no push experiment)",
        "the scenarios' [[disturbances]] and replanning in the run loop (options.replan)",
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
    summary: list[list[str]] = []
    for number, e in enumerate(EXPERIMENTS, start=1):
        sweep_file = Path(sweeps_dir) / f"{e.name}.toml"
        csv = results / f"{e.name}.csv"
        selected = not only or e.name in only
        if not sweep_file.exists():
            needs = f" (it needs {e.requires})" if e.requires else ""
            missing.append(f"{number}. {e.title}: no sweep file `{sweep_file.name}` yet{needs}.")
            continue
        try:
            sweep = load_sweep(sweep_file)
        except ScenarioError as exc:
            if not e.requires:
                raise
            # written ahead of what it needs: not measured until the loader takes it
            missing.append(f"{number}. {e.title}: it needs {e.requires}; here: {exc}")
            continue
        logs_dir = logs / e.name
        if selected and (run or rerun):
            ours = _rows_of(csv, sweep)  # None: no file, or another sweep's (or version's) rows
            complete = ours is not None and ours == len(sweep.runs)
            have_logs = not e.needs_logs or all(
                Path(log_path(logs_dir, r.index, len(sweep.runs))).exists() for r in sweep.runs
            )
            if rerun or not complete or not have_logs:
                fresh = rerun or not have_logs or ours is None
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
        summary.append([str(number), f"[{e.title}](#{_anchor(number, e.title)})",
                        e.paper_short, s.short])  # fmt: skip
    doc = _document(sections, missing, summary)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.md"
    path.write_text(doc, encoding="utf-8")
    return path


def _rows_of(csv: Path, sweep: Sweep) -> int | None:
    """How many of ``sweep``'s rows ``csv`` holds; None when it does not exist or is not this
    sweep's table (other runs or columns)."""
    from sim.sweep.table import ResultTable, TableError

    if not csv.exists():
        return None
    try:
        return len(ResultTable(csv, sweep, resume=True).rows)
    except TableError:
        return None


def _context(
    e: Experiment, sweep: Sweep, sweep_file: Path, csv: Path, logs_dir: Path, out: Path
) -> Context:
    if not csv.exists():
        raise ReportError(f"{csv}: no rows for {e.name}; --run runs its sweep ({sweep_file})")
    if _rows_of(csv, sweep) is None:
        raise ReportError(
            f"{csv}: not the rows of {sweep_file} as it is now; --rerun --only {e.name} runs it"
        )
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


def _anchor(number: int, title: str) -> str:
    """The GitHub-style anchor of the heading ``## <number>. <title>``."""
    text = f"{number}. {title}".lower()
    return re.sub(r"[^a-z0-9 _-]", "", text).replace(" ", "-")


def _document(sections: list[str], missing: list[str], summary: list[list[str]]) -> str:
    head = [
        "# Results: the paper's experiments as sweeps",
        "",
        "Generated by `heeltoe report` from the sweep tables in `docs/results/` "
        "(do not edit by hand). Every number below comes from the sweep named in its section; "
        f"all of them are regenerated by `{COMMAND}` (see docs/scenarios.md for sweep files).",
        "",
        table(["", "experiment", "the paper", "here"], summary),
    ]
    if missing:
        head += ["", "Not measured yet:", "", *[f"- {m}" for m in missing]]
    return "\n".join(head) + "\n\n" + "\n\n".join(sections) + "\n"
