"""The sole-shape metric: the support foot's ZMP error just after each heel contact and over
the whole stance (the paper's Fig. 11: much smaller spikes with the clothoid sole).

The error is the x component (along the foot) of the measured ZMP minus the reference ZMP,
each in its own sole frame (the measured one in the measured sole frame, the reference one in
the reference frame: the "local coordinate of the support foot" of Fig. 11), on the ticks at
which the foot is a support foot as in the run summary (:mod:`sim.summary`: reference contact,
reference weight >= ``SUPPORT_WEIGHT``, measured contact). "After contact" is the
``window_s`` (0.1 s) after each measured touch-down of that foot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.analysis.gait import DEBOUNCE_S, contact_intervals

#: Seconds after a heel contact over which the spike is measured.
WINDOW_S = 0.1


@dataclass(frozen=True)
class ZmpSpikes:
    """Support-foot ZMP x errors (mm): peak and RMS in the window after each contact and over
    every support tick; ``contacts``: the touch-downs counted."""

    after_contact_peak_mm: float | None
    after_contact_rms_mm: float | None
    stance_peak_mm: float | None
    stance_rms_mm: float | None
    contacts: int
    window_s: float


def touchdowns(
    t: np.ndarray, contact: np.ndarray, debounce_s: float = DEBOUNCE_S
) -> list[tuple[int, int]]:
    """(foot index, tick) of every touch-down in ``contact`` (n, 2) (not the stance the
    trace starts in), in time order."""
    out = []
    for i in range(2):
        out += [(i, a) for a, _ in contact_intervals(t, contact[:, i], debounce_s) if a > 0]
    return sorted(out, key=lambda x: x[1])


def zmp_spikes(
    t: np.ndarray,
    support: np.ndarray,
    err_x_m: np.ndarray,
    contacts: list[tuple[int, int]],
    window_s: float = WINDOW_S,
) -> ZmpSpikes:
    """The metric from per-tick arrays.

    Args:
        t: (n,) times (s).
        support: (n, 2) bool, the foot is a support foot at that tick.
        err_x_m: (n, 2) measured minus reference ZMP x, each in its sole frame (m).
        contacts: (foot index, tick) of the heel contacts (:func:`touchdowns`).
        window_s: the window after each contact (s).
    """
    t = np.asarray(t, float)
    support = np.asarray(support, bool)
    err = np.abs(np.asarray(err_x_m, float)) * 1e3
    after = np.zeros_like(support)
    for i, k in contacts:
        after[k : int(np.searchsorted(t, t[k] + window_s, side="right")), i] = True
    after &= support

    def peak_rms(mask: np.ndarray) -> tuple[float | None, float | None]:
        x = err[mask & np.isfinite(err)]
        if not x.size:
            return None, None
        return float(x.max()), float(np.sqrt(np.mean(x**2)))

    ap, ar = peak_rms(after)
    sp, sr = peak_rms(support)
    return ZmpSpikes(ap, ar, sp, sr, len(contacts), window_s)
