"""Phase sequence of Fig. 3: timing, contact states, weights and step counts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.footsteps import straight_walk
from planner.phases import make_phases, phase_index, total_duration

PAPER_STEPS = [0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]


@pytest.fixture(params=["right", "left"])
def walk(request: pytest.FixtureRequest):
    fs = straight_walk(PAPER_STEPS, 0.205, request.param)
    return fs, make_phases(fs, 0.5, 0.05, 1.0, 1.5)


def test_sequence_and_timing(walk) -> None:
    fs, ph = walk
    n = len(fs)
    assert len(ph) == 2 * n - 1
    kinds = "".join(p.kind for p in ph)
    first_support = "R" if fs[1].foot == "right" else "L"
    other = "L" if first_support == "R" else "R"
    ssp = [first_support if j % 2 == 0 else other for j in range(n - 2)]
    body = "D".join(ssp)
    assert kinds == "DD" + body + "DD"
    durations = [p.duration for p in ph]
    assert durations[0] == 1.0 and durations[-1] == 1.5
    assert all(d == 0.5 for p, d in zip(ph, durations, strict=True) if p.kind != "D")
    assert all(p.duration == 0.05 for p in ph[1:-1] if p.kind == "D")
    for a, b in zip(ph[:-1], ph[1:], strict=True):
        assert b.t_start == pytest.approx(a.t_end)
    assert ph[0].t_start == 0.0
    assert total_duration(ph) == pytest.approx(1.0 + 1.5 + 0.5 * (n - 2) + 0.05 * (n - 1))


def test_weights(walk) -> None:
    _, ph = walk
    # continuous in time, in [0, 1], summing to 1
    for a, b in zip(ph[:-1], ph[1:], strict=True):
        assert a.w_r_end == b.w_r_start
    for p in ph:
        t = np.linspace(p.t_start, p.t_end, 7)
        w_r, w_l = p.weights(t)
        np.testing.assert_allclose(w_r + w_l, 1.0, atol=1e-15)
        assert np.all((w_r >= 0) & (w_r <= 1))
        if p.kind == "R":
            assert p.w_r_start == p.w_r_end == 1.0
        if p.kind == "L":
            assert p.w_l_start == p.w_l_end == 1.0
    # initial and final D fixed at 0.5 / 0.5
    for p in (ph[0], ph[-1]):
        assert p.w_r_start == p.w_r_end == 0.5
    # an intermediate D moves the weight from the foot that supported to the one that landed
    for k in range(2, len(ph) - 3):
        if ph[k].kind == "D":
            prev, nxt = ph[k - 1].kind, ph[k + 1].kind
            assert ph[k].w_r_start == (1.0 if prev == "R" else 0.0)
            assert ph[k].w_r_end == (1.0 if nxt == "R" else 0.0)


def test_footholds_and_step_counts(walk) -> None:
    fs, ph = walk
    for k, p in enumerate(ph):
        assert fs[p.foothold_r].foot == "right" and fs[p.foothold_l].foot == "left"
        assert p.contact_r == (p.kind != "L") and p.contact_l == (p.kind != "R")
        if p.kind == "D":
            assert p.swing_to is None and p.swing_foot is None
        else:
            assert fs[p.swing_to].foot == p.swing_foot
            # the swing foot stands on its target in the next phase
            assert ph[k + 1].foothold(p.swing_foot) == p.swing_to
        # step count = number of touchdowns of that foot so far
        for foot, count in (("right", p.step_r), ("left", p.step_l)):
            landed = sum(1 for q in ph[:k] if q.swing_foot == foot)
            assert count == landed
    # every footstep from 2 on is the target of exactly one swing, in order
    assert [p.swing_to for p in ph if p.swing_to is not None] == list(range(2, len(fs)))


def test_phase_index(walk) -> None:
    _, ph = walk
    starts = np.array([p.t_start for p in ph])
    np.testing.assert_array_equal(phase_index(ph, starts), np.arange(len(ph)))
    np.testing.assert_array_equal(phase_index(ph, starts[1:] - 1e-9), np.arange(len(ph) - 1))
    assert phase_index(ph, -1.0) == 0 and phase_index(ph, 1e3) == len(ph) - 1


@pytest.mark.parametrize("field", ["ssp", "dsp", "initial_dsp", "final_dsp"])
@pytest.mark.parametrize("value", [-0.1, 0.0, math.nan, math.inf, None])
def test_bad_durations(field: str, value) -> None:
    fs = straight_walk([0.3, 0.3], 0.2, "right")
    kw = {"ssp": 0.5, "dsp": 0.1, "initial_dsp": 1.0, "final_dsp": 1.0, field: value}
    with pytest.raises(PlannerError) as e:
        make_phases(fs, **kw)
    assert str(e.value).startswith(field + ":")
