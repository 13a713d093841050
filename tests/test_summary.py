"""The run summary's walking figures on synthetic traces whose answer is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.summary import (
    RunTrace,
    peak_window_speed,
    summarize,
    walk_direction,
    walked_distance,
    walked_path,
)

DT = 1e-3
STEP = 0.7  # s, ssp + dsp
SWAY = 0.04  # m, lateral sway amplitude, one period per stride (two steps)


def trace_of(xy: np.ndarray, feet_mid: np.ndarray) -> RunTrace:
    """A trace whose base and CoM follow ``xy`` (n, 2) and the reference feet's midpoint
    ``feet_mid`` (n, 2), walking (one foot off) throughout but the first and last second."""
    n = xy.shape[0]
    tr = RunTrace.allocate(n)
    tr.t[:] = np.arange(n) * DT
    tr.base[:, :2] = tr.com[:, :2] = xy
    tr.feet_mid[:] = feet_mid
    tr.contact_ref[:] = True
    tr.contact_ref[1000 : n - 1000, 1] = False
    return tr


def summary_of(xy: np.ndarray, feet_mid: np.ndarray) -> dict:
    tr = trace_of(xy, feet_mid)
    n = xy.shape[0]
    return summarize(tr, n, DT, 1.0, ended="completed", fell=False, fall_time_s=None,
                     fall_reason="", qp_failures=0, step_period_s=STEP)  # fmt: skip


def walk(speed: float, duration: float, bend_radius: float | None, sway: float = SWAY):
    """Stand 1 s, walk at ``speed`` with a sway along a line or an arc, stand 1 s: (n, 2)."""
    t = np.arange(0.0, duration + 2.0, DT)
    s = speed * np.clip(t - 1.0, 0.0, duration)  # arc length along the walk
    y = sway * np.sin(np.pi * np.clip(t - 1.0, 0.0, duration) / STEP)
    if bend_radius is None:
        return np.stack([s, y], axis=1)
    a = s / bend_radius
    r = bend_radius - y
    return np.stack([r * np.sin(a), bend_radius - r * np.cos(a)], axis=1)


def test_straight_walk_distance_and_speeds():
    xy = walk(0.5, 6 * STEP, None)
    s = summary_of(xy, walk(0.5, 6 * STEP, None, sway=0.0))
    assert s["distance_m"] == pytest.approx(0.5 * 6 * STEP, abs=1e-9)  # the sway is not walked
    assert s["mean_speed_kmh"] == pytest.approx(1.8, rel=0.01)
    assert s["peak_speed_kmh"] == pytest.approx(1.8, rel=0.01)


def test_turning_walk_counts_the_arc_not_the_x_displacement():
    radius, speed, duration = 1.2, 0.5, 8 * STEP
    xy = walk(speed, duration, radius)
    s = summary_of(xy, walk(speed, duration, radius, sway=0.0))
    arc = speed * duration
    chord_x = radius * math.sin(arc / radius)
    assert s["distance_m"] == pytest.approx(arc, rel=0.005)
    assert abs(s["distance_m"] - chord_x) > 0.2 * arc  # far from what x alone gives
    assert s["mean_speed_kmh"] == pytest.approx(3.6 * speed, rel=0.02)
    # the peak over one step period: along the arc (the body swaying to the outside of the
    # turn goes faster by up to SWAY / radius)
    assert s["peak_speed_kmh"] == pytest.approx(3.6 * speed, rel=1.1 * SWAY / radius)


def test_walked_path_of_a_line_between_two_stands():
    x = np.concatenate([np.zeros(60), np.linspace(0.0, 1.0, 501), np.ones(60)])
    xy = np.stack([x, 0.5 * x], axis=1)
    m = walked_path(xy, 100)  # the stands are longer than half the window
    assert np.allclose(m[[0, -1]], xy[[0, -1]])
    u = walk_direction(xy, 100)
    assert np.allclose(u[100:-100], np.array([2.0, 1.0]) / math.sqrt(5.0))
    assert np.allclose(walked_distance(xy, u), math.hypot(1.0, 0.5) * x, atol=1e-12)


def test_peak_is_zero_for_a_record_shorter_than_a_step():
    t = np.arange(100) * DT
    assert peak_window_speed(t, np.zeros((100, 2)), np.zeros((100, 2)), STEP) == 0.0
