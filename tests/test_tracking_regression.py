"""Regression tests on ZMP and weight tracking error: four short Talos walks in MuJoCo.

Each walk runs once per test session through the real run loop (``sim.runner.Simulation``:
plan -> IK -> wrench -> ID QP -> delayed PD -> ``mj_step`` -> measured contact), records kept:

================================  ============  ========  ===================================
scenario                          contact       sole      steps (m)
================================  ============  ========  ===================================
talos_short.toml                  flat          clothoid  0.2, 0.2, 0.2, 0
talos_short_circular.toml         flat          circular  0.2, 0.2, 0.2, 0
talos_short_heeltoe.toml          heel-to-toe   clothoid  0.3, 0.45, 0.45, 0.3, 0
talos_short_heeltoe_circular.toml heel-to-toe   circular  0.3, 0.45, 0.45, 0.3, 0
================================  ============  ========  ===================================

The bounds are on the run summary's fields (``zmp_rms_mm``, ``zmp_peak_mm``, ``weight_rms``,
``weight_peak``, ``qp_failures``, ``fell``), so they hold whatever frame the summary measures the
ZMP in. Every bound is the value measured on 2026-12-13 (the runs are deterministic: three runs
gave the same numbers to the last digit) plus a margin: x 1.3 or + 2 mm, whichever is larger,
for ZMP errors; x 1.3 or + 0.01, whichever is larger, for weight-ratio errors. A change of the
controller, planner or simulation that degrades tracking by more than that fails here; one that
improves it should lower the bounds (run ``pytest tests/test_tracking_regression.py -s`` to
print the measured values).

Weight peak: in the heel-to-toe walks the summary's ``weight_peak`` comes from contact
transients at touch-down (the landing heel touches before the plan's touch-down and bounces
for a few ticks, so one foot is briefly unloaded: errors of 0.75-0.91 for single ticks before
the dynamics filter, 0.17-0.18 with it). Such single-tick spikes say little, so there the
bound is replaced by what is meaningful: the peak weight error more than 50 ms away from every
planned touch-down and lift-off, and the number of ticks at which the error exceeds 0.1 (how
long the transients last). The flat walks have no such spikes and keep the bound on ``weight_peak``.

Rolling: in the heel-to-toe walks the measured sole pitch (MuJoCo sole site, TickRecord
``pitch_*_meas``) must reach 80 % of the planned peak toe-off and heel-strike pitch of each
foot; in the flat walks the plan's pitch is 0 and the measured pitch stays within 1 deg.

The summary's tracking figures are also recomputed here from the per-tick records, per foot and
pooled, RMS and peak, for the three scenarios that tests/test_runner.py and
tests/test_mcap_log.py do not already recompute (they cover talos_short).

One longer walk, talos_heeltoe_reach (0.7 m heel-to-toe steps, the CoM lowered where the legs
cannot reach, arms held near their posture), bounds the torque figures of a walk whose motors
stay within their limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import models
from planner.plan import plan as make_plan
from planner.scenario import load_scenario
from sim.record import TickRecord
from sim.runner import RunOptions, Simulation

ROOT = Path(__file__).resolve().parents[1]
FLAT = ("talos_short", "talos_short_circular")
HEELTOE = ("talos_short_heeltoe", "talos_short_heeltoe_circular")
SCENARIOS = FLAT + HEELTOE

# Measured with the daqp back end and the default ControllerParams (dynamics filter of the
# plan's CoM, torso pitch held by the IK, arms within 50 rad/s^2 in the IK, base angular
# accelerations weighted 100 in the ID QP, the ID QP's torques bounded for the legs and the
# torso (control.controller.QP_TORQUE_LIMITS), contact band blended over 0.02 rad of pitch;
# ZMP of a support foot measured in its measured sole frame against the reference in the
# reference sole frame), value -> bound (bound = the larger of value x 1.3 and value + 2 mm,
# or + 0.01 for weights; tick counts x 1.3 rounded up):
#                      zmp_rms_mm all / right / left   zmp_peak_mm all   weight_rms   weight_peak
# talos_short          1.408 / 1.594 / 1.192           8.253             0.00735      0.0842
# talos_short_circular 1.504 / 1.662 / 1.327           9.156             0.00699      0.0845
# talos_short_heeltoe  2.951 / 3.534 / 2.360           30.32             0.01074      (0.138)
# ..._heeltoe_circular 2.818 / 2.926 / 2.724           62.38             0.01582      (0.199)
# heel-to-toe instead of weight_peak: peak |weight error| > 50 ms from planned contact
# changes 0.0091 / 0.0088; ticks with |weight error| > 0.1: 11 / 55.
# The torque bounds and the blended contact band changed the heel-to-toe walks only (the flat
# ones never reach a bound nor roll): RMS 3.011 / 2.856 mm, weight RMS 0.01095 / 0.01539 and
# 12 / 50 ticks above 0.1 before (the blend moves the rolling feet's CoP bounds over a few
# ticks instead of one); the bounds follow the new values.
# The circular heel-to-toe walk's ZMP peak is one tick (t = 2.561 s) in which the left sole,
# rolling down from its heel, lands flat: its measured ZMP jumps ~62 mm forward for that tick
# and is back within 12 mm at the next. An earlier controller peaked at 32.82 mm there with 37
# ticks above 0.1, and had RMS errors 3.708 / 2.832 mm (heel-to-toe).
# (Before the dynamics filter: heel-to-toe ZMP RMS 7.25 / 4.99 mm, peak 59.7 / 62.8 mm, weight
# peak 0.755 / 0.911.)
ZMP_RMS_MM = {  # (all, right, left)
    "talos_short": (3.41, 3.59, 3.19),
    "talos_short_circular": (3.50, 3.66, 3.33),
    "talos_short_heeltoe": (4.95, 5.53, 4.36),
    "talos_short_heeltoe_circular": (4.82, 4.93, 4.72),
}
ZMP_PEAK_MM = {
    "talos_short": 10.73,
    "talos_short_circular": 11.90,
    "talos_short_heeltoe": 39.42,
    "talos_short_heeltoe_circular": 81.09,
}
WEIGHT_RMS = {
    "talos_short": 0.0174,
    "talos_short_circular": 0.0170,
    "talos_short_heeltoe": 0.0207,
    "talos_short_heeltoe_circular": 0.0258,
}
WEIGHT_PEAK = {"talos_short": 0.1095, "talos_short_circular": 0.1099}
#: heel-to-toe: peak weight error away from planned contact changes, and ticks above 0.1
WEIGHT_PEAK_AWAY = {"talos_short_heeltoe": 0.0191, "talos_short_heeltoe_circular": 0.0188}
WEIGHT_SPIKE_TICKS = {"talos_short_heeltoe": 15, "talos_short_heeltoe_circular": 72}
#: window around each planned touch-down / lift-off excluded from WEIGHT_PEAK_AWAY (s)
CONTACT_EVENT_WINDOW_S = 0.05
WEIGHT_SPIKE = 0.1
#: fraction of the planned peak toe-off / heel-strike pitch the measured pitch must reach
ROLL_FRACTION = 0.8
#: the planned roll itself (so that the roll check cannot pass on a plan that stopped rolling)
MIN_PLANNED_TOE_DEG = 8.0
MIN_PLANNED_HEEL_DEG = 4.0
#: flat walks: largest measured sole pitch (deg), swing included; measured 0.22 deg
FLAT_PITCH_DEG = 1.0


@dataclass(frozen=True)
class Walk:
    """One simulated walk: the summary fields of ``Simulation.run`` and the records."""

    name: str
    summary: dict[str, Any]
    records: list[TickRecord]
    n_ticks: int


def simulate(name: str) -> Walk:
    sc = load_scenario(ROOT / "scenarios" / f"{name}.toml")
    sim = Simulation(make_plan(sc), models.get_robot("talos"), sc.sole, RunOptions(records=True))
    summary = sim.run(step_period_s=sc.timing.ssp + sc.timing.dsp)
    return Walk(name, summary, sim.records, sim.n_ticks)


@pytest.fixture(scope="module")
def walks() -> dict[str, Walk]:
    """The four walks, simulated once for this module (about 25 s on this machine)."""
    return {name: simulate(name) for name in SCENARIOS}


def series(walk: Walk) -> dict[str, np.ndarray]:
    """Per-tick arrays from the records: t (n,), pitch_meas / pitch_ref / contact_ref (n, 2)
    (right, left), w_err (n,) = w_r measured - reference."""
    r = walk.records
    return {
        "t": np.array([x.t for x in r]),
        "pitch_meas": np.array([(x.pitch_r_meas, x.pitch_l_meas) for x in r]),
        "pitch_ref": np.array([(x.ref.pitch_r, x.ref.pitch_l) for x in r]),
        "contact_ref": np.array([(x.ref.contact_r, x.ref.contact_l) for x in r]),
        "w_err": np.array([x.w_r_meas - x.ref.w_r for x in r]),
    }


def tracking_from_records(records: list[TickRecord], support_weight: float) -> dict[str, Any]:
    """ZMP (mm) and weight tracking recomputed tick by tick from the records, with the
    summary's definitions written out again: a foot counts at a tick when its reference
    contact is on, its reference weight is at least ``support_weight`` and it is measured in
    contact; its error is the horizontal distance of measured and reference foot-frame ZMP."""
    errs: dict[str, list[float]] = {"right": [], "left": []}
    for r in records:
        for side, c_ref, w, c, zm, zr in (
            ("right", r.ref.contact_r, r.ref.w_r, r.contact_r_meas, r.zmp_r_meas_foot,
             r.zmp_r_ref_foot),
            ("left", r.ref.contact_l, r.ref.w_l, r.contact_l_meas, r.zmp_l_meas_foot,
             r.zmp_l_ref_foot),
        ):  # fmt: skip
            if c_ref and c and w >= support_weight:
                dx, dy = zm[0] - zr[0], zm[1] - zr[1]
                errs[side].append(1e3 * (dx * dx + dy * dy) ** 0.5)
    errs["all"] = errs["right"] + errs["left"]
    w = [r.w_r_meas - r.ref.w_r for r in records]
    return {
        "zmp_rms_mm": {k: float(np.sqrt(np.mean(np.square(e)))) for k, e in errs.items()},
        "zmp_peak_mm": {k: max(e) for k, e in errs.items()},
        "n_support": {k: len(e) for k, e in errs.items()},
        "weight_rms": float(np.sqrt(np.mean(np.square(w)))),
        "weight_peak": max(abs(x) for x in w),
    }


def near_contact_events(t: np.ndarray, contact_ref: np.ndarray, window_s: float) -> np.ndarray:
    """(n,) bool: ticks within ``window_s`` of a change of either foot's planned contact."""
    changes = np.flatnonzero(np.any(contact_ref[1:] != contact_ref[:-1], axis=1)) + 1
    events = t[changes]
    return np.any(np.abs(t[:, None] - events[None, :]) <= window_s + 1e-9, axis=1)


@pytest.mark.parametrize("name", SCENARIOS)
def test_walk_completes_without_qp_failure(walks, name):
    w = walks[name]
    s = w.summary
    assert s["ended"] == "completed" and not s["fell"], s["fall_reason"]
    assert len(w.records) == w.n_ticks
    assert s["qp_failures"] == 0
    assert all(r.qp_status == "solved" for r in w.records)


@pytest.mark.parametrize("name", SCENARIOS)
def test_zmp_tracking_within_bounds(walks, name):
    s = walks[name].summary
    print(f"\n{name}: zmp_rms_mm {s['zmp_rms_mm']} zmp_peak_mm {s['zmp_peak_mm']}")
    rms_all, rms_r, rms_l = ZMP_RMS_MM[name]
    assert s["zmp_rms_mm"]["all"] < rms_all
    assert s["zmp_rms_mm"]["right"] < rms_r
    assert s["zmp_rms_mm"]["left"] < rms_l
    assert s["zmp_peak_mm"]["all"] < ZMP_PEAK_MM[name]


@pytest.mark.parametrize("name", SCENARIOS)
def test_weight_tracking_within_bounds(walks, name):
    w = walks[name]
    s = w.summary
    ts = series(w)
    away = ~near_contact_events(ts["t"], ts["contact_ref"], CONTACT_EVENT_WINDOW_S)
    peak_away = float(np.max(np.abs(ts["w_err"][away])))
    spikes = int(np.sum(np.abs(ts["w_err"]) > WEIGHT_SPIKE))
    print(
        f"\n{name}: weight_rms {s['weight_rms']:.5f} weight_peak {s['weight_peak']:.4f} "
        f"peak away from contact changes {peak_away:.4f} ticks > {WEIGHT_SPIKE}: {spikes}"
    )
    assert s["weight_rms"] < WEIGHT_RMS[name]
    assert away.mean() > 0.8  # the windows leave most of the walk
    if name in WEIGHT_PEAK:
        assert s["weight_peak"] < WEIGHT_PEAK[name]
    else:
        assert peak_away < WEIGHT_PEAK_AWAY[name]
        assert spikes < WEIGHT_SPIKE_TICKS[name]


@pytest.mark.parametrize("name", HEELTOE)
def test_heel_to_toe_walks_roll(walks, name):
    """Each foot's measured pitch reaches 80 % of its planned toe-off and heel-strike peaks."""
    ts = series(walks[name])
    meas, ref = np.degrees(ts["pitch_meas"]), np.degrees(ts["pitch_ref"])
    for i, side in enumerate(("right", "left")):
        toe_ref, heel_ref = ref[:, i].max(), ref[:, i].min()
        toe, heel = meas[:, i].max(), meas[:, i].min()
        print(
            f"\n{name} {side}: toe {toe:.2f} / {toe_ref:.2f} deg, heel {heel:.2f} / {heel_ref:.2f}"
        )
        assert toe_ref > MIN_PLANNED_TOE_DEG and heel_ref < -MIN_PLANNED_HEEL_DEG
        assert toe > ROLL_FRACTION * toe_ref, side
        assert heel < ROLL_FRACTION * heel_ref, side
        # and the peaks happen while the plan rolls that foot, not elsewhere
        k_toe, k_heel = meas[:, i].argmax(), meas[:, i].argmin()
        assert ref[k_toe, i] > 0.5 * toe_ref and ref[k_heel, i] < 0.5 * heel_ref, side


@pytest.mark.parametrize("name", FLAT)
def test_flat_walks_keep_the_soles_flat(walks, name):
    ts = series(walks[name])
    assert np.all(ts["pitch_ref"] == 0.0)
    peak = np.degrees(np.abs(ts["pitch_meas"]).max())
    print(f"\n{name}: largest measured sole pitch {peak:.3f} deg")
    assert peak < FLAT_PITCH_DEG


@pytest.mark.parametrize("name", SCENARIOS[1:])  # talos_short: tests/test_runner.py
def test_summary_equals_recomputation_from_records(walks, name):
    from sim.summary import SUPPORT_WEIGHT

    w = walks[name]
    s = w.summary
    again = tracking_from_records(w.records, SUPPORT_WEIGHT)
    for side in ("right", "left"):
        assert again["n_support"][side] > 1000  # each foot supported for > 1 s
    for key in ("right", "left", "all"):
        assert s["zmp_rms_mm"][key] == pytest.approx(again["zmp_rms_mm"][key], rel=1e-9)
        assert s["zmp_peak_mm"][key] == pytest.approx(again["zmp_peak_mm"][key], rel=1e-12)
    assert s["weight_rms"] == pytest.approx(again["weight_rms"], rel=1e-9)
    assert s["weight_peak"] == pytest.approx(again["weight_peak"], rel=1e-12)


#: talos_short_heeltoe's torque figures (sim.torque_stats; default controller), measured
#: 0.018 / 0 / 2.93 % of ticks at a limit and 0.007 / 0.119 / 0.052 of the variance above
#: 20 Hz (legs / torso / arms; the same as without the ID QP's torque bounds, which this walk
#: reaches in no tick); bounds x 1.3, or + 0.5 % and + 0.01 where larger
TORQUE_SATURATION_PCT = {"legs": 0.52, "torso": 0.5, "arms": 3.81}
TORQUE_HF_SHARE = {"legs": 0.017, "torso": 0.156, "arms": 0.068}


def test_heel_to_toe_torques_within_bounds(walks):
    """The share of ticks with a joint at its motor limit (where the PD clip acts) and the
    share of torque variance above 20 Hz, per joint group, on the short heel-to-toe walk;
    the figures are also recomputed here from the records' applied torques."""
    from sim.torque_stats import SKIP_S

    w = walks["talos_short_heeltoe"]
    s = w.summary
    print(f"\n{s['torque_saturation_pct']} {s['torque_hf_share']} {s['torque_demand_peak']}")
    for g, bound in TORQUE_SATURATION_PCT.items():
        assert s["torque_saturation_pct"][g] < bound, g
        # the drive's clip acts only where a joint is then applied at its limit (a tick
        # later: one tick's share of slack at the end of the record)
        one_tick = 100.0 / (w.n_ticks - round(SKIP_S / 1e-3))
        assert s["torque_clip_pct"][g] <= s["torque_saturation_pct"][g] + one_tick, g
    for g, bound in TORQUE_HF_SHARE.items():
        assert s["torque_hf_share"][g] < bound, g
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    arms = [i for i, n in enumerate(model.names[2:]) if n in robot.arms + robot.grippers]
    limit = model.effortLimit[6:]  # the URDF's efforts, the MuJoCo actuators' ctrlrange
    applied = np.array([r.tau_applied for r in w.records if r.t >= SKIP_S - 1e-9])
    assert np.all(np.abs(applied) <= limit + 1e-9)
    at_limit = np.any(np.abs(applied[:, arms]) >= limit[arms] * (1.0 - 1e-9), axis=1)
    assert 100.0 * at_limit.mean() == pytest.approx(s["torque_saturation_pct"]["arms"], abs=1e-9)


#: talos_heeltoe_reach's figures (legs / torso / arms), measured 0.21 / 0.00 / 0.24 % of the
#: ticks at a limit, 1.54 / 4.69 / 4.46 % of the torque variance above 20 Hz and ZMP RMS
#: 4.9 mm; bounds x 1.3, or + 0.5 % and + 2 mm where larger
REACH_SATURATION_PCT = {"legs": 0.71, "torso": 0.5, "arms": 0.74}
REACH_HF_SHARE = {"legs": 0.0200, "torso": 0.0610, "arms": 0.0580}
REACH_ZMP_RMS_MM = 6.9


def test_a_walk_lowered_within_the_legs_reach_keeps_its_torques_within_the_motors_and_smooth():
    """talos_heeltoe's 0.7 m heel-to-toe steps at CoM 0.86 m, the CoM lowered where a leg
    would be beyond its reach (``[controller.reach]``: the summary's reach_drop_mm, and
    leg_reach_mm within reach afterwards), the arms held near their posture, the swing
    cruising (within the swing leg's velocity limits) and the ID QP's torques bounded at the
    motor limits: every group is at a limit in under 1 % of the ticks (the arms in a quarter
    of them without these, the README's walks table), no torque the QP asks for exceeds a
    limit, the drive's clip never acts, about 5 % of the torques' variance lies above 20 Hz,
    and the walk tracks."""
    import scenarios
    from sim.run import run_scenario

    s = run_scenario(str(scenarios.path("talos_heeltoe_reach")), progress=False)
    print(f"\n{s['torque_saturation_pct']} {s['torque_hf_share']} {s['zmp_rms_mm']}")
    assert s["ended"] == "completed" and s["qp_failures"] == 0
    assert 50.0 < s["reach_drop_mm"] <= 80.0
    assert s["leg_reach_mm"]["swing"] < 0.0 and s["leg_reach_mm"]["contact"] < 0.0
    for g, bound in REACH_SATURATION_PCT.items():
        assert s["torque_saturation_pct"][g] < bound, g
        assert s["torque_demand_peak"][g] <= 1.0 + 1e-6, g
        assert s["torque_clip_pct"][g] == 0.0, g
        assert s["torque_hf_share"][g] < REACH_HF_SHARE[g], g
    assert s["zmp_rms_mm"]["all"] < REACH_ZMP_RMS_MM
