"""The figures of docs/results.md (matplotlib, Agg; small PNGs)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Figure size (inches) and resolution: about 600 x 330 px, well under 100 kB.
SIZE = (6.4, 3.5)
DPI = 100
GAIT_COLORS = {"flat contact": "tab:blue", "heel-to-toe": "tab:red"}
KIND_MARKERS = {
    "flat": ("o", "tab:blue"),
    "heel-off in DSP": ("s", "tab:green"),
    "heel-off in SSP": ("^", "tab:red"),
    "early heel-off": ("x", "tab:gray"),
}


def _plt() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    _plt().close(fig)
    return path


def reach_figure(
    path: Path, series: dict[str, list[tuple[float, float | None, bool]]], title: str
) -> Path:
    """Peak speed against the held step length per gait; ``series[gait]``: (held step m,
    peak km/h or None, walked)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=SIZE)
    for gait, pts in series.items():
        color = GAIT_COLORS.get(gait)
        ok = [(L, v) for L, v, w in pts if w and v is not None]
        bad = [(L, v if v is not None else 0.0) for L, v, w in pts if not w]
        if ok:
            ax.plot(*zip(*ok, strict=True), "o-", color=color, label=f"{gait}: walks")
        if bad:
            ax.plot(*zip(*bad, strict=True), "x", color=color, ms=9, mew=2,
                    label=f"{gait}: falls or fails")  # fmt: skip
    ax.set_xlabel("held step length (m)")
    ax.set_ylabel("peak speed (km/h)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def gait_map_figure(path: Path, steps: dict[str, list[tuple[float, str]]], title: str) -> Path:
    """Each step's type by step length; ``steps[row label]``: (step length m, kind)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=SIZE)
    labels = list(steps)
    seen = set()
    for y, label in enumerate(labels):
        pts = steps[label]
        lengths = sorted({round(L, 2) for L, _ in pts})
        for L in lengths:
            kinds = sorted({k for x, k in pts if round(x, 2) == L})
            for j, kind in enumerate(kinds):
                marker, color = KIND_MARKERS[kind]
                off = (j - (len(kinds) - 1) / 2) * 0.18
                ax.plot(L, y + off, marker, color=color, ms=8,
                        label=None if kind in seen else kind)  # fmt: skip
                seen.add(kind)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_ylim(-0.6, len(labels) - 0.4)
    ax.set_xlabel("step length (m)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize=8, loc="upper left", ncol=2)
    return _save(fig, path)


def zmp_figure(
    path: Path,
    panels: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
    contacts: Sequence[Sequence[float]],
) -> Path:
    """Support-foot ZMP x in its sole frame over time, one panel per sole; each panel
    (label, t (n,), measured (n,) mm, reference (n,) mm); ``contacts``: heel contact times."""
    plt = _plt()
    fig, axes = plt.subplots(len(panels), 1, figsize=(SIZE[0], 1.9 * len(panels)), sharex=True)
    for ax, (label, t, meas, ref), tc in zip(np.atleast_1d(axes), panels, contacts, strict=True):
        ax.plot(t, ref, "--", color="k", lw=1, label="reference")
        ax.plot(t, meas, "-", color="tab:red", lw=1, label="measured (MuJoCo)")
        for x in tc:
            ax.axvline(x, color="tab:gray", lw=0.6, alpha=0.6)
        ax.set_ylabel("ZMP x (mm)")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8, loc="upper left")
    np.atleast_1d(axes)[-1].set_xlabel("time (s); grey lines: heel contacts")
    return _save(fig, path)


def knee_figure(
    path: Path, curves: Sequence[tuple[str, np.ndarray, np.ndarray, float, str]], title: str
) -> Path:
    """Knee angle over the gait cycle; ``curves``: (label, phase (m,), angle (m,) deg,
    lift-off phase, line style)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=SIZE)
    for label, phase, deg, lo, style in curves:
        color = GAIT_COLORS.get(label.split(",")[0])
        ax.plot(100 * phase, deg, style, color=color, label=label)
        ax.axvline(100 * lo, color=color, ls=":", lw=1)
    ax.set_xlabel("gait cycle (%), touch-down to touch-down; dotted: lift-off")
    ax.set_ylabel("knee angle (deg), 0 = straight")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def push_figure(path: Path, groups: list[str], bars: dict[str, list[float]]) -> Path:
    """The largest push survived (N s) per push direction and phase (``groups``), one bar per
    gait and loop (``bars[label]``: a value per group)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(SIZE[0], SIZE[1] + 0.4))
    n = max(len(bars), 1)
    width = 0.8 / n
    x = np.arange(len(groups))
    for j, (label, values) in enumerate(bars.items()):
        gait = label.split(",")[0]
        hatch = "//" if "replanning" in label else None
        ax.bar(x + (j - (n - 1) / 2) * width, values, width, label=label,
               color=GAIT_COLORS.get(gait), alpha=0.85, hatch=hatch)  # fmt: skip
    ax.set_xticks(x, groups, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("largest push survived (N s)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    return _save(fig, path)
