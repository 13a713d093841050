"""The gait classifier on hand-made contact and pitch traces whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.analysis.gait import (
    EARLY,
    FLAT,
    HEEL_OFF_DSP,
    HEEL_OFF_SSP,
    classify_steps,
    contact_intervals,
)

DT = 1.0 / 1024.0  # exact in binary: event times land on ticks
SSP, DSP, START = 0.5, 0.125, 1.0
TOE = math.radians(5.0)


def tick(t: float) -> int:
    return int(round(t / DT))


def walk(heel_off: list[float | None], lengths: list[float], strike: list[bool] | None = None):
    """A walk whose step k (right foot first) lifts off at START + k (SSP + DSP) and lands SSP
    later; ``heel_off[k]``: seconds before its lift-off at which the stepping foot's heel lifts
    (None: flat); ``lengths[k]``: the step's length; ``strike[k]``: it lands on its heel."""
    n_steps = len(heel_off)
    T = START + n_steps * (SSP + DSP) + 1.0
    n = tick(T)
    t = np.arange(n) * DT
    contact = np.ones((n, 2), bool)
    pitch = np.zeros((n, 2))
    foot_x = np.zeros((n, 2))
    x = [0.0, 0.0]
    for k in range(n_steps):
        i = k % 2
        lo = tick(START + k * (SSP + DSP))
        td = lo + tick(SSP)
        contact[lo:td, i] = False
        if heel_off[k] is not None:
            pitch[lo - tick(heel_off[k]) : lo, i] = TOE
            pitch[lo:td, i] = 2 * TOE  # in the air: whatever it is, it is not a contact
        x[i] = x[1 - i] + lengths[k]
        foot_x[td:, i] = x[i]
        if strike and strike[k]:
            pitch[td : td + tick(0.05), i] = -TOE
    return t, contact, pitch, foot_x


def test_flat_walk():
    t, c, p, fx = walk([None] * 4, [0.2, 0.3, 0.3, 0.0])
    steps = classify_steps(t, c, p, fx)
    assert [s.kind for s in steps] == [FLAT] * 4
    assert [s.foot for s in steps] == ["right", "left", "right", "left"]
    assert [s.liftoff_t for s in steps] == [START + k * (SSP + DSP) for k in range(4)]
    assert [s.touchdown_t for s in steps] == [START + k * (SSP + DSP) + SSP for k in range(4)]
    assert [s.length_m for s in steps] == pytest.approx([0.2, 0.3, 0.3, 0.0])
    assert all(s.heel_off_t is None and not s.heel_strike for s in steps)


def test_heel_off_in_single_support_and_in_double_support():
    # step 1, 2: heel lifts 0.25 s before lift-off (the other foot swings: SSP);
    # step 3: 0.0625 s before lift-off (the other foot has landed 0.125 s before lift-off: DSP)
    t, c, p, fx = walk([None, 0.25, 0.25, 0.0625], [0.3, 0.5, 0.6, 0.4], [False, True, True, True])
    steps = classify_steps(t, c, p, fx)
    assert [s.kind for s in steps] == [FLAT, HEEL_OFF_SSP, HEEL_OFF_SSP, HEEL_OFF_DSP]
    lo = [START + k * (SSP + DSP) for k in range(4)]
    assert steps[1].heel_off_t == lo[1] - 0.25 and steps[3].heel_off_t == lo[3] - 0.0625
    assert steps[2].toe_off_pitch_rad == pytest.approx(TOE)
    assert [s.heel_strike for s in steps] == [False, True, True, True]


def test_heel_off_before_the_other_foot_steps_is_early():
    # step 2's foot lifts its heel 0.75 s before lift-off: before the other foot (step 1) has
    # lifted off behind it; step 0 rolls onto its toe in the initial double support
    t, c, p, fx = walk([0.5, None, 0.75], [0.3, 0.3, 0.3])
    steps = classify_steps(t, c, p, fx)
    assert [s.kind for s in steps] == [EARLY, FLAT, EARLY]


def test_bounces_and_pitch_below_the_threshold_do_not_count():
    t, c, p, fx = walk([0.25, 0.25], [0.3, 0.3])
    # the right foot's landing (step 0, at START + SSP) bounces: 5 ms on, 6 ms off, then on
    td = tick(START + SSP)
    c[td - tick(0.011) : td, 0] = False
    c[td - tick(0.011) : td - tick(0.006), 0] = True
    # a 10 ms contact blip in the middle of the left foot's swing
    mid = tick(START + SSP + DSP + 0.2)
    c[mid : mid + tick(0.01), 1] = True
    p[:, :] += math.radians(0.5) * np.sin(np.arange(t.size))[:, None]  # jitter under 1 deg
    steps = classify_steps(t, c, p, fx)
    assert [s.kind for s in steps] == [EARLY, HEEL_OFF_SSP]
    assert steps[0].touchdown_t == pytest.approx(START + SSP - 0.011, abs=DT)
    assert steps[1].touchdown_t == START + 2 * SSP + DSP  # the blip is no landing
    assert steps[1].liftoff_t == START + SSP + DSP


def test_contact_intervals_fill_short_gaps_and_drop_short_contacts():
    t = np.arange(1000) * DT
    c = np.zeros(1000, bool)
    c[100:400] = True
    c[200:205] = False  # ~5 ms gap: filled
    c[600:610] = True  # ~10 ms contact: dropped
    c[800:] = True  # still in contact at the end
    assert contact_intervals(t, c) == [(100, 400), (800, 1000)]
