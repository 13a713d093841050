"""Figures of a logged run (matplotlib, Agg, no pyplot), in the style of the paper's figures.

- ``fig8a_com_zmp.png`` (Fig. 8a): the footprints of the scenario's footsteps, the measured
  and reference CoM, and each foot's measured ZMP while it is measured in contact (reference
  dashed) on the ground plane.
- ``fig9_pitch.png`` (Fig. 9): each foot's measured pitch against time with its measured
  contact periods shaded (reference pitch dashed).
- ``fig11_weight_zmp.png`` (Fig. 11): reference vs measured weight ratio of the right foot,
  and each support foot's ZMP x in its sole frame (reference in the planned, measured in
  the actual sole frame), reference vs measured.
- ``torques.png``: every joint's applied (and desired) torque against its motor limit.

The footsteps and the sole come from the scenario text stored in the log (no re-planning).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from planner.plot import COLORS, _footprint, _runs
from sim.log.mcap_log import LogError, RunLog, read_log
from sim.summary import SUPPORT_WEIGHT

if TYPE_CHECKING:
    from planner.scenario import Scenario

SIDES = (("right", "r"), ("left", "l"))
FIGURES = ("fig8a_com_zmp", "fig9_pitch", "fig11_weight_zmp", "torques")


def _new_figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _scenario(log: RunLog) -> Scenario:
    from planner.scenario import parse_scenario

    if not log.scenario_text:
        raise LogError(f"{log.path}: the log has no scenario text (footsteps, sole)")
    return parse_scenario(log.scenario_text, log.scenario_path or str(log.path))


def _ref_vs_meas(
    ax: Axes,
    t: np.ndarray,
    ref: np.ndarray,
    meas: np.ndarray,
    color: str,
    ylabel: str,
    lw: tuple[float, float] = (1.0, 1.3),
) -> None:
    """One panel of a reference (dashed black) against its measurement (``color``), with
    grid and legend; ``lw``: line widths (reference, measured)."""
    ax.plot(t, ref, "--", color="k", lw=lw[0], label="reference")
    ax.plot(t, meas, color=color, lw=lw[1], label="measured")
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper right", fontsize=8)


def _title(log: RunLog) -> str:
    s = log.summary
    ended = s.get("ended", "?")
    if ended == "fell":
        ended += f" at {s.get('fall_time_s', float('nan')):.2f} s"
    return f"{Path(log.scenario_path).name or log.path.name} ({ended})"


def support_mask(ts: dict[str, np.ndarray], s: str) -> np.ndarray:
    """Ticks where foot ``s`` ("r"/"l") supports: reference contact with a reference weight
    of at least ``SUPPORT_WEIGHT`` and measured in contact (as in :mod:`sim.summary`)."""
    return ts[f"contact_{s}_ref"] & ts[f"contact_{s}_meas"] & (ts[f"w_{s}_ref"] >= SUPPORT_WEIGHT)


def fig8a(log: RunLog) -> Figure:
    """Fig. 8a: CoM and per-foot ZMP (measured, reference dashed) over the footprints."""
    ts = log.ts
    sc = _scenario(log)
    sole = sc.sole
    tips = sole.contact_point(np.array([sole.d_min, sole.d_max]))[:, 0]
    half_w = 0.5 * sole.width
    fig = _new_figure((13.0, 4.8))
    ax = fig.add_subplot()
    corners = []
    for f in sc.footsteps:
        col = COLORS[f.foot]
        outline = _footprint(f.x, f.y, f.yaw, tips[0], tips[1], half_w)
        corners.append(outline)
        ax.add_patch(Polygon(outline, closed=True, fc=col, alpha=0.10, ec=col, lw=0.8))
        flat = _footprint(f.x, f.y, f.yaw, -sole.l_heel, sole.l_toe, half_w)
        ax.add_patch(Polygon(flat, closed=True, fc=col, alpha=0.18, ec="none"))
    for foot, s in SIDES:
        ref = ts[f"zmp_{s}_ref"].copy()
        ref[~ts[f"contact_{s}_ref"]] = np.nan
        ax.plot(ref[:, 0], ref[:, 1], "--", color=COLORS[foot], lw=0.9, label=f"ZMP {foot} ref")
        meas = ts[f"zmp_{s}_meas"].copy()
        meas[~ts[f"contact_{s}_meas"]] = np.nan
        ax.plot(meas[:, 0], meas[:, 1], color=COLORS[foot], lw=1.4, label=f"ZMP {foot} measured")
    ax.plot(ts["com_ref"][:, 0], ts["com_ref"][:, 1], "--", color="0.45", lw=1.6, label="CoM ref")
    ax.plot(ts["com_meas"][:, 0], ts["com_meas"][:, 1], color="k", lw=2.4, label="CoM measured")
    pts = np.concatenate(corners + [ts["com_meas"][:, :2]])
    pad = 0.05
    ax.set_xlim(np.nanmin(pts[:, 0]) - pad, np.nanmax(pts[:, 0]) + pad)
    ax.set_ylim(np.nanmin(pts[:, 1]) - pad, np.nanmax(pts[:, 1]) + pad)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", fontsize=8, ncols=3)
    ax.set_title(f"{_title(log)}: CoM and ZMP over the footprints (y axis stretched)", fontsize=10)
    return fig


def fig9(log: RunLog) -> Figure:
    """Fig. 9: each foot's pitch against time, measured contact periods shaded."""
    ts = log.ts
    t = ts["t"]
    fig = _new_figure((13.0, 6.0))
    axes: list[Axes] = []
    for row, (foot, s) in enumerate(SIDES):
        ax = fig.add_subplot(2, 1, row + 1, sharex=axes[0] if axes else None)
        axes.append(ax)
        col = COLORS[foot]
        for i0, i1 in _runs(ts[f"contact_{s}_meas"]):
            ax.axvspan(t[i0], t[i1], color=col, alpha=0.13, lw=0)
        ref, meas = np.degrees(ts[f"pitch_{s}_ref"]), np.degrees(ts[f"pitch_{s}_meas"])
        _ref_vs_meas(ax, t, ref, meas, col, f"{foot} foot pitch (deg)", lw=(0.9, 1.5))
        ax.axhline(0.0, color="k", lw=0.4)
        ax.text(0.005, 0.95, "shaded: measured in contact", transform=ax.transAxes, va="top",
                fontsize=8)  # fmt: skip
    axes[0].set_title(f"{_title(log)}: foot pitch", fontsize=10)
    axes[-1].set_xlabel("t (s)")
    axes[-1].set_xlim(t[0], t[-1])
    return fig


def fig11(log: RunLog) -> Figure:
    """Fig. 11: weight ratio and support-foot ZMP x (foot frame), reference vs measured."""
    ts = log.ts
    t = ts["t"]
    fig = _new_figure((13.0, 8.0))
    ax = fig.add_subplot(3, 1, 1)
    _ref_vs_meas(ax, t, ts["w_r_ref"], ts["w_r_meas"], COLORS["right"], "weight ratio, right foot")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"{_title(log)}: weight ratio and support-foot ZMP", fontsize=10)
    axes = [ax]
    for row, (foot, s) in enumerate(SIDES):
        axz = fig.add_subplot(3, 1, row + 2, sharex=axes[0])
        axes.append(axz)
        sup = support_mask(ts, s)
        ref = np.where(sup, ts[f"zmp_{s}_ref_foot"][:, 0], np.nan) * 1e3
        meas = np.where(sup, ts[f"zmp_{s}_meas_foot"][:, 0], np.nan) * 1e3
        _ref_vs_meas(axz, t, ref, meas, COLORS[foot], f"{foot} ZMP x, foot frame (mm)")
        axz.text(0.005, 0.95, f"while supporting (reference weight >= {SUPPORT_WEIGHT})",
                 transform=axz.transAxes, va="top", fontsize=8)  # fmt: skip
    axes[-1].set_xlabel("t (s)")
    axes[-1].set_xlim(t[0], t[-1])
    return fig


def torque_figure(log: RunLog) -> Figure:
    """Applied and desired torque of every joint against its motor limit."""
    ts = log.ts
    t = ts["t"]
    names = log.joint_names
    limits = log.run.get("tau_limit_nm") or [None] * len(names)
    n = len(names)
    cols = 4
    rows = max(1, math.ceil(n / cols))
    fig = _new_figure((16.0, 1.55 * rows + 0.8))
    for j, name in enumerate(names):
        ax = fig.add_subplot(rows, cols, j + 1)
        ax.plot(t, ts["tau_des"][:, j], color="0.6", lw=0.6)
        ax.plot(t, ts["tau_applied"][:, j], color="tab:purple", lw=0.8)
        lim = limits[j]
        peak = float(np.nanmax(np.abs(ts["tau_applied"][:, j]))) if len(t) else 0.0
        if lim:
            for sign in (-1.0, 1.0):
                ax.axhline(sign * lim, color="tab:red", ls="--", lw=0.8)
            label = f"{name}: peak {peak:.0f} / {lim:.0f} N m ({100 * peak / lim:.0f} %)"
        else:
            label = f"{name}: peak {peak:.0f} N m (no limit)"
        ax.set_title(label, fontsize=7)
        ax.tick_params(labelsize=6)
        ax.grid(True, lw=0.3)
    fig.suptitle(
        f"{_title(log)}: joint torques, applied (purple) and desired (grey), motor limits "
        "(red dashed)",
        fontsize=10,
    )
    return fig


def write_plots(log_path: str | Path, out_dir: str | Path, dpi: int = 110) -> list[Path]:
    """Write the four figures of a log as PNGs into ``out_dir`` (created if missing)."""
    log = read_log(log_path)
    if len(log.ts["t"]) == 0:
        raise LogError(f"{log_path}: the log has no /ts time series to plot")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise LogError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in zip(FIGURES, (fig8a, fig9, fig11, torque_figure), strict=True):
        path = out / f"{name}.png"
        make(log).savefig(path, dpi=dpi)
        paths.append(path)
    return paths
