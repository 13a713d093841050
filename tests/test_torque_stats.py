"""The run summary's torque figures on synthetic torque traces whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from sim.torque_stats import (
    TorqueTrace,
    clip_pct,
    demand_peak,
    group_columns,
    hf_energy_share,
    hf_share,
    highpass,
    saturation_pct,
)

DT = 1e-3


def test_saturation_counts_ticks_with_any_joint_of_the_group_at_its_limit():
    limit = np.array([10.0, 5.0, 1.0])
    tau = np.zeros((200, 3))
    tau[0:50, 0] = 10.0  # joint 0 at +limit for 50 ticks
    tau[40:90, 1] = -5.0  # joint 1 at -limit for 50 ticks, 10 of them with joint 0
    tau[:, 2] = 0.999  # joint 2 just inside: never at its limit
    tau[100:110, 0] = 9.99
    assert saturation_pct(tau, limit, np.array([0, 1])) == pytest.approx(100.0 * 90 / 200)
    assert saturation_pct(tau, limit, np.array([0])) == pytest.approx(25.0)
    assert saturation_pct(tau, limit, np.array([2])) == 0.0


def test_clip_counts_ticks_where_qp_torque_plus_feedback_exceeds_the_limit():
    """The drive's clip acts where |tau_des + tau_pd| > limit: at the limit exactly (a QP
    bound leaving room for the feedback) it does not."""
    limit = np.array([10.0, 5.0])
    des = np.zeros((100, 2))
    pd = np.zeros((100, 2))
    des[:20, 0], pd[:20, 0] = 8.0, 2.0  # exactly at the limit: no clip
    des[20:30, 0], pd[20:30, 0] = 8.0, 2.5  # over: clipped
    des[25:45, 1], pd[25:45, 1] = -4.0, -1.5  # over, 5 ticks together with joint 0
    pd[60:70, 1] = 7.0  # the feedback alone over the limit
    cols = np.array([0, 1])
    assert clip_pct(des, pd, limit, cols) == pytest.approx(100.0 * (10 + 15 + 10) / 100)
    assert clip_pct(des, pd, limit, np.array([0])) == pytest.approx(10.0)
    assert clip_pct(des[:0], pd[:0], limit, cols) == 0.0


def test_demand_peak_is_the_largest_ratio_to_the_limit():
    limit = np.array([10.0, 2.0])
    tau = np.zeros((50, 2))
    tau[7, 0] = -15.0  # 1.5
    tau[30, 1] = 4.0  # 2.0
    assert demand_peak(tau, limit, np.array([0, 1])) == pytest.approx(2.0)
    assert demand_peak(tau, limit, np.array([0])) == pytest.approx(1.5)


@pytest.mark.parametrize("n", [2000, 2001])
def test_hf_share_of_two_sines_is_their_variance_ratio(n):
    """5 Hz of amplitude 3 plus 50 Hz of amplitude 1 on a mean of 7: the share above 20 Hz
    is 1 / (9 + 1) (each sine's variance is half its squared amplitude) for a record of whole
    periods; an odd length (whole periods missing by one tick) stays within 1e-3."""
    t = np.arange(n) * DT
    tau = np.stack([7.0 + 3.0 * np.sin(2 * np.pi * 5 * t) + np.sin(2 * np.pi * 50 * t)], axis=1)
    tol = 1e-9 if n == 2000 else 1e-3
    assert hf_share(tau, DT, np.array([0])) == pytest.approx(0.1, abs=tol)
    # pooled over joints: a second joint with only the slow sine of amplitude 3 adds 4.5
    both = np.hstack([tau, 3.0 * np.sin(2 * np.pi * 5 * t)[:, None]])
    assert hf_share(both, DT, np.array([0, 1])) == pytest.approx(0.5 / 9.5, abs=tol)
    assert hf_share(np.full((n, 1), 3.0), DT, np.array([0])) == 0.0


def test_hf_share_of_a_switching_torque():
    """A torque switching between +-1 every tick (500 Hz) is all high frequency; one
    switching every 100 ms (a 5 Hz square wave) has the odd harmonics above 20 Hz: 5, 25, 35
    ... Hz, power 1/k^2, so 1 - 8/pi^2 (1 + 1/9) = 0.0994 of it is above 20 Hz (the
    harmonics 25 Hz and up)."""
    n = 4000
    fast = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)[:, None]
    assert hf_share(fast, DT, np.array([0])) == pytest.approx(1.0)
    square = np.where((np.arange(n) // 100) % 2 == 0, 1.0, -1.0)[:, None]
    expected = 1.0 - 8.0 / np.pi**2 * (1.0 + 1.0 / 9.0)
    assert hf_share(square, DT, np.array([0])) == pytest.approx(expected, abs=2e-3)


def test_group_columns_and_trace_summary_skip_the_standing_start():
    groups = {"legs": ("l1", "l2"), "torso": ("t1",), "arms": ("a1",), "grippers": ("g1",),
              "head": ("h1",)}  # fmt: skip
    names = ("a1", "l1", "h1", "t1", "g1", "l2")
    cols = group_columns(groups, names)
    assert {k: v.tolist() for k, v in cols.items()} == {
        "legs": [1, 5],
        "torso": [3],
        "arms": [0, 4],
    }
    limit = np.full(6, 10.0)
    tr = TorqueTrace.allocate(1500, 6)
    for k in range(1500):
        des = np.zeros(6)
        des[1] = 30.0 if k < 500 else 8.0  # over its limit only in the first 0.5 s
        applied = np.clip(des, -limit, limit)
        applied[3] = 10.0 if k % 4 == 0 else 0.0  # torso at its limit in 1 tick of 4
        pd = np.zeros(6)
        pd[0] = 12.0 if k % 10 == 0 else 0.0  # arms: the feedback alone clipped, 1 tick in 10
        # the IK bounded in every tick of the standing start and in 1 tick of 5 after it
        tr.add(k, des, applied, pd, ik_bounded=k < 500 or k % 5 == 0)
    s = tr.summary(1500, DT, limit, cols)
    assert s["ik_bounded_pct"] == pytest.approx(20.0)
    assert s["torque_demand_peak"] == {"legs": 0.8, "torso": 0.0, "arms": 0.0}
    assert s["torque_saturation_pct"] == {"legs": 0.0, "torso": 25.0, "arms": 0.0}
    assert s["torque_clip_pct"] == {"legs": 0.0, "torso": 0.0, "arms": pytest.approx(10.0)}
    # a 250 Hz pulse train: its fundamental and harmonics are all above 20 Hz
    assert s["torque_hf_share"]["torso"] == pytest.approx(1.0)
    assert s["torque_hf_share"]["legs"] == 0.0


def test_highpass_keeps_the_fast_sine_and_its_energy_is_the_hf_share():
    """5 Hz (amplitude 3) plus 50 Hz (amplitude 1) on a mean: the high-passed record is the
    50 Hz sine, and its energy over the mean-removed record's is hf_share (Parseval)."""
    t = np.arange(2000) * DT
    slow, fast = 3.0 * np.sin(2 * np.pi * 5 * t), np.sin(2 * np.pi * 50 * t + 0.3)
    tau = np.column_stack([7.0 + slow + fast, -2.0 + slow])
    h = highpass(tau, DT)
    np.testing.assert_allclose(h[:, 0], fast, atol=1e-9)
    np.testing.assert_allclose(h[:, 1], 0.0, atol=1e-9)
    x = tau - tau.mean(axis=0)
    assert np.sum(h**2) / np.sum(x**2) == pytest.approx(hf_share(tau, DT, np.array([0, 1])))


def test_hf_energy_share_finds_a_burst_of_chatter():
    """A slow torque with 100 Hz chatter in ticks 500-599 only: nearly all of the energy
    above 20 Hz is in those ticks (the rest is the burst's edges, spread by the filter)."""
    t = np.arange(2000) * DT
    tau = np.column_stack([5.0 * np.sin(2 * np.pi * 2 * t)])
    burst = np.zeros(2000, dtype=bool)
    burst[500:600] = True
    tau[burst, 0] += 0.5 * np.sign(np.sin(2 * np.pi * 100 * t[burst]))
    share = hf_energy_share(tau, DT, np.array([0]), burst)
    assert 0.95 < share <= 1.0
    assert hf_energy_share(tau, DT, np.array([0]), ~burst) == pytest.approx(1.0 - share)
    assert hf_energy_share(np.full((100, 1), 2.0), DT, np.array([0]), burst[:100]) == 0.0
