"""The sole-shape metric on hand-made ZMP error traces with known peaks and RMS."""

from __future__ import annotations

import numpy as np
import pytest

from sim.analysis.zmp_spikes import touchdowns, zmp_spikes

DT = 1.0 / 1024.0
WINDOW = 100 * DT  # 100 ticks, exact


def test_peak_and_rms_after_contact_and_over_the_stance():
    n = 3000
    t = np.arange(n) * DT
    contact = np.zeros((n, 2), bool)
    contact[:1000, 0] = True  # right: initial stance (no touch-down)
    contact[1500:, 0] = True  # right lands at tick 1500
    contact[500:, 1] = True  # left lands at tick 500
    support = contact.copy()
    support[500:520, 1] = False  # left's first 20 ticks: not yet loaded (weight < 0.25)
    err = np.full((n, 2), 0.002)  # 2 mm everywhere
    err[505, 1] = 0.5  # a huge error before the foot is a support foot: not counted
    err[~contact] = 0.3  # the foot in the air: not counted
    err[1530:1541, 0] = -0.010  # right: 10 mm for 11 ticks, 30 ticks after its contact
    err[560:570, 1] = 0.006  # left: 6 mm for 10 ticks
    err[2500, 0] = 0.020  # 20 mm in mid-stance
    cs = touchdowns(t, contact)
    assert cs == [(1, 500), (0, 1500)]
    m = zmp_spikes(t, support, err, cs, window_s=WINDOW)
    assert m.contacts == 2 and m.window_s == WINDOW
    # windows: right ticks 1500..1600 (101), left ticks 520..600 (81, loaded from 520)
    after = np.r_[
        np.full(101 - 11, 2.0), np.full(11, 10.0), np.full(81 - 10, 2.0), np.full(10, 6.0)
    ]
    assert m.after_contact_peak_mm == pytest.approx(10.0)
    assert m.after_contact_rms_mm == pytest.approx(np.sqrt(np.mean(after**2)))
    stance_ticks = int(support.sum())
    sq = (stance_ticks - 11 - 10 - 1) * 4.0 + 11 * 100.0 + 10 * 36.0 + 400.0
    assert m.stance_peak_mm == pytest.approx(20.0)
    assert m.stance_rms_mm == pytest.approx(np.sqrt(sq / stance_ticks))


def test_no_support_no_numbers():
    t = np.arange(10) * DT
    m = zmp_spikes(t, np.zeros((10, 2), bool), np.ones((10, 2)), [])
    assert m.after_contact_peak_mm is None and m.stance_rms_mm is None and m.contacts == 0
