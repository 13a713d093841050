"""Plots of a plan in the style of the paper's Fig. 8a and Fig. 9 (matplotlib, Agg, no pyplot).

Top: the ground plane, with each footprint drawn at its foothold (the sole's full length,
heel tip to toe tip, and width; the flat section darker), the CoM (thick black), the ZMP
(thin black) and each foot's ZMP while it is in contact (right red, left blue), as Fig. 8a.
Below: each foot's pitch against time with its contact periods shaded and the eq. (19)
pitch limits of each support dotted, as Fig. 9.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import IO

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from planner.plan import Plan

COLORS = {"right": "tab:red", "left": "tab:blue"}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [a, b] of the True runs of a boolean array."""
    m = np.concatenate([[False], mask, [False]]).astype(int)
    edges = np.flatnonzero(np.diff(m))
    return [(a, b - 1) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _footprint(x: float, y: float, yaw: float, x0: float, x1: float, half_w: float) -> np.ndarray:
    corners = np.array([[x0, -half_w], [x1, -half_w], [x1, half_w], [x0, half_w]])
    c, s = math.cos(yaw), math.sin(yaw)
    return corners @ np.array([[c, s], [-s, c]]) + [x, y]


def figure(p: Plan, dt: float = 1e-3) -> Figure:
    """The Fig. 8a / Fig. 9 style figure of a plan."""
    a = p.to_arrays(dt)
    t = a["t"]
    sole = p.sole
    tips = sole.contact_point(np.array([sole.d_min, sole.d_max]))[:, 0]
    half_w = 0.5 * sole.width

    fig = Figure(figsize=(13.0, 9.0), layout="constrained")
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(3, 1, height_ratios=[1.1, 1.0, 1.0])
    ax = fig.add_subplot(gs[0])
    for f in p.footsteps:
        col = COLORS[f.foot]
        ax.add_patch(Polygon(_footprint(f.x, f.y, f.yaw, tips[0], tips[1], half_w),
                             closed=True, fc=col, alpha=0.10, ec=col, lw=0.8))  # fmt: skip
        ax.add_patch(Polygon(_footprint(f.x, f.y, f.yaw, -sole.l_heel, sole.l_toe, half_w),
                             closed=True, fc=col, alpha=0.18, ec="none"))  # fmt: skip
    for foot, s in (("right", "r"), ("left", "l")):
        z = a[f"zmp_{s}"].copy()
        z[~a[f"contact_{s}"]] = np.nan  # a swinging foot's ZMP means nothing
        ax.plot(z[:, 0], z[:, 1], color=COLORS[foot], lw=1.6, label=f"ZMP {foot} foot")
    ax.plot(a["zmp"][:, 0], a["zmp"][:, 1], color="k", lw=0.7, label="ZMP")
    ax.plot(a["com"][:, 0], a["com"][:, 1], color="k", lw=2.6, label="CoM")
    corners = np.concatenate(
        [_footprint(f.x, f.y, f.yaw, tips[0], tips[1], half_w) for f in p.footsteps]
    )
    pad = 0.05
    ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
    ax.set_ylim(corners[:, 1].min() - pad, corners[:, 1].max() + pad)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", fontsize=8, ncols=4)
    ax.set_title(
        f"{p.scenario.name}: CoM and ZMP over the footprints (sole {sole.kind}, "
        f"{sole.length * 100:.1f} x {sole.width * 100:.1f} cm, flat section darker; "
        "y axis stretched)",
        fontsize=10,
    )

    lo, hi = p.com_zmp.bounds.pitch_lower, p.com_zmp.bounds.pitch_upper
    axes: list[Axes] = []
    for row, (foot, s) in enumerate((("right", "r"), ("left", "l"))):
        axp = fig.add_subplot(gs[row + 1], sharex=axes[0] if axes else None)
        axes.append(axp)
        col = COLORS[foot]
        contact = a[f"contact_{s}"]
        for i0, i1 in _runs(contact):
            axp.axvspan(t[i0], t[i1], color=col, alpha=0.12, lw=0)
        for i0, i1 in _runs(contact & (a["phase"] == "D")):
            axp.axvspan(t[i0], t[i1], color="0.6", alpha=0.25, lw=0)
        for ph in p.phases:
            if not (ph.contact_r if s == "r" else ph.contact_l):
                continue
            j = ph.foothold(foot)
            for lim in (lo[j], hi[j]):
                if lim != 0.0:
                    axp.plot([ph.t_start, ph.t_end], [math.degrees(lim)] * 2, ":", color=col,
                             lw=0.9)  # fmt: skip
        axp.plot(t, np.degrees(a[f"pitch_{s}"]), color=col, lw=1.6)
        axp.axhline(0.0, color="k", lw=0.5)
        axp.set_ylabel(f"{foot} foot pitch (deg)")
        axp.grid(True, lw=0.3)
        axp.text(0.005, 0.95, "shaded: in contact (grey: double support); dotted: eq. (19) limits",
                 transform=axp.transAxes, va="top", fontsize=8)  # fmt: skip
    axes[-1].set_xlabel("t (s)")
    axes[-1].set_xlim(t[0], t[-1])
    return fig


def save_plot(p: Plan, out: str | Path | IO[bytes], fmt: str | None = None, dpi: int = 110) -> None:
    """Draw :func:`figure` to a file name or binary file object (``fmt`` e.g. "png")."""
    fig = figure(p)
    fig.savefig(out, format=fmt, dpi=dpi)
