"""Knee stretch over a gait cycle (the paper's Fig. 10).

A gait cycle of one leg runs from a touch-down of its foot to the next. Each cycle's knee angle
is resampled on a phase grid 0..1 and the cycles averaged; lift-off falls at the phase where
the foot leaves the ground. The knee's stretch near lift-off is the minimum knee angle within
``window_s`` of each lift-off (0 rad: a straight knee; both robots bend their knees positive).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.analysis.gait import DEBOUNCE_S, contact_intervals

#: Seconds either side of lift-off in which the knee's minimum counts as "near lift-off".
WINDOW_S = 0.1
#: Points of the phase grid of one cycle.
PHASE_POINTS = 101


@dataclass(frozen=True)
class KneeCycles:
    """Knee angle over the gait cycles of one leg.

    Attributes:
        phase: (m,) the phase grid, 0..1 from touch-down to the next touch-down.
        mean_rad: (m,) knee angle averaged over the cycles (rad).
        cycles_rad: (c, m) each cycle's knee angle.
        liftoff_phase: (c,) where in each cycle the foot lifts off.
        min_near_liftoff_rad: (c,) each cycle's minimum knee angle within ``window_s`` of its
            lift-off.
        window_s: that window (s).
    """

    phase: np.ndarray
    mean_rad: np.ndarray
    cycles_rad: np.ndarray
    liftoff_phase: np.ndarray
    min_near_liftoff_rad: np.ndarray
    window_s: float


def knee_cycles(
    t: np.ndarray,
    knee_rad: np.ndarray,
    contact: np.ndarray,
    t_range: tuple[float, float] | None = None,
    window_s: float = WINDOW_S,
    debounce_s: float = DEBOUNCE_S,
) -> KneeCycles:
    """The cycles of one leg: ``knee_rad`` (n,) its knee angle, ``contact`` (n,) its foot's
    contact; only cycles lying entirely within ``t_range`` (s) when given."""
    t = np.asarray(t, float)
    knee = np.asarray(knee_rad, float)
    spans = contact_intervals(t, contact, debounce_s)
    phase = np.linspace(0.0, 1.0, PHASE_POINTS)
    curves, lo_phase, mins = [], [], []
    for (a, b), (c, _) in zip(spans, spans[1:], strict=False):
        if a == 0:  # the trace starts in this stance: not a whole cycle
            continue
        t0, t1, t_lo = t[a], t[c], t[b]
        if t_range is not None and not (t_range[0] <= t0 and t1 <= t_range[1]):
            continue
        seg = slice(a, c + 1)
        curves.append(np.interp(t0 + phase * (t1 - t0), t[seg], knee[seg]))
        lo_phase.append((t_lo - t0) / (t1 - t0))
        near = (t >= t_lo - window_s) & (t <= t_lo + window_s)
        mins.append(float(knee[near].min()))
    cycles = np.array(curves).reshape(len(curves), PHASE_POINTS)
    mean = cycles.mean(axis=0) if len(curves) else np.full(PHASE_POINTS, np.nan)
    return KneeCycles(phase, mean, cycles, np.array(lo_phase), np.array(mins), window_s)
