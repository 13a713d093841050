"""Knee cycles on a hand-made knee trace: a dip of known depth at each lift-off."""

from __future__ import annotations

import numpy as np
import pytest

from sim.analysis.knee import knee_cycles

DT = 1.0 / 1024.0
T_CYCLE = 1.25  # s, exact in binary
LIFTOFF = 0.75  # s after touch-down: phase 0.6


def trace(n_cycles: int = 4, dip: float = 0.05):
    t = np.arange(int((0.5 + n_cycles * T_CYCLE + 0.3) / DT)) * DT
    contact = np.zeros(t.size, bool)
    knee = np.full(t.size, 0.5)
    contact[t < 0.3] = True  # the trace starts in stance: not a whole cycle
    for k in range(n_cycles + 1):
        td = 0.5 + k * T_CYCLE
        contact[(t >= td) & (t < td + LIFTOFF)] = True
        lo = td + LIFTOFF
        knee -= (0.5 - dip) * np.exp(-(((t - lo) / 0.02) ** 2))
    return t, knee, contact


def test_cycles_phase_and_minimum_near_liftoff():
    t, knee, contact = trace(4, dip=0.05)
    kc = knee_cycles(t, knee, contact)
    assert kc.cycles_rad.shape == (4, 101)  # touch-down to touch-down, whole cycles only
    assert kc.liftoff_phase == pytest.approx(np.full(4, LIFTOFF / T_CYCLE))
    assert kc.min_near_liftoff_rad == pytest.approx(np.full(4, 0.05), abs=1e-9)
    # every cycle is the same: the mean is each cycle, lowest at the lift-off phase 0.6
    assert kc.mean_rad == pytest.approx(kc.cycles_rad[2], abs=1e-12)
    assert kc.phase[int(np.argmin(kc.mean_rad))] == pytest.approx(0.6)
    assert kc.mean_rad[0] == pytest.approx(0.5, abs=1e-6)


def test_time_range_selects_whole_cycles():
    t, knee, contact = trace(4)
    kc = knee_cycles(t, knee, contact, t_range=(0.5 + T_CYCLE, 0.5 + 3 * T_CYCLE))
    assert kc.cycles_rad.shape == (2, 101)
    none = knee_cycles(t, knee, contact, t_range=(0.0, 1.0))
    assert none.cycles_rad.shape == (0, 101) and np.isnan(none.mean_rad).all()
