"""The analyses on a real logged walk (talos_short: four flat 0.2 m steps)."""

from __future__ import annotations

import numpy as np
import pytest
from log_fixtures import walk_log

from sim.analysis.gait import FLAT, classify_steps
from sim.analysis.knee import knee_cycles
from sim.analysis.traces import gait_traces, knee_joint, knee_trace, support_mask, zmp_error_x
from sim.analysis.zmp_spikes import touchdowns, zmp_spikes
from sim.log.mcap_log import read_log


@pytest.fixture(scope="module")
def log():
    path, summary = walk_log()
    return read_log(path), summary


def test_knee_joints_of_both_robots():
    assert knee_joint("talos", "right") == "leg_right_4_joint"
    assert knee_joint("g1", "left") == "left_knee_joint"


def test_measured_steps_match_the_plans(log):
    lg, _ = log
    g, r = gait_traces(lg), gait_traces(lg, reference=True)
    sim = classify_steps(g.t, g.contact, g.pitch, g.foot_x)
    plan = classify_steps(r.t, r.contact, r.pitch, r.foot_x)
    assert [s.kind for s in plan] == [FLAT] * 4 and [s.kind for s in sim] == [FLAT] * 4
    assert [s.foot for s in sim] == [s.foot for s in plan] == ["right", "left"] * 2
    # the reference's footsteps are the replanned ones, re-anchored on the measured feet
    assert [s.length_m for s in plan] == pytest.approx([0.2, 0.2, 0.2, 0.0], abs=2e-3)
    for a, b in zip(sim, plan, strict=True):
        assert abs(a.liftoff_t - b.liftoff_t) < 0.05 and abs(a.touchdown_t - b.touchdown_t) < 0.05


def test_zmp_metric_within_the_summarys_bounds(log):
    lg, summary = log
    g = gait_traces(lg)
    sup = support_mask(lg)
    m = zmp_spikes(g.t, sup, zmp_error_x(lg), touchdowns(g.t, g.contact))
    assert m.contacts == 4
    # the x error is part of the summary's horizontal distance, on the same ticks
    assert 0 < m.stance_rms_mm <= summary["zmp_rms_mm"]["all"] + 1e-6
    assert 0 < m.stance_peak_mm <= summary["zmp_peak_mm"]["all"] + 1e-6
    assert m.after_contact_peak_mm <= m.stance_peak_mm


def test_knee_cycles_of_the_right_leg(log):
    lg, _ = log
    t, knee, contact = knee_trace(lg, "right")
    kc = knee_cycles(t, knee, contact)
    assert kc.cycles_rad.shape[0] == 1  # right lands twice after its first lift-off
    assert 0.3 < kc.liftoff_phase[0] < 0.9
    # a flat walk at CoM 0.88 m keeps the knee bent (half_sitting bends it ~0.6 rad)
    assert 0.1 < kc.min_near_liftoff_rad[0] < np.max(kc.cycles_rad[0])


def test_the_plans_own_traces_match_its_logged_reference(log):
    from log_fixtures import SCENARIO_PATH

    from planner.plan import plan
    from planner.scenario import load_scenario
    from sim.analysis.traces import plan_gait_traces

    lg, _ = log
    p = plan_gait_traces(plan(load_scenario(SCENARIO_PATH)))
    r = gait_traces(lg, reference=True)
    a = classify_steps(p.t, p.contact, p.pitch, p.foot_x)
    b = classify_steps(r.t, r.contact, r.pitch, r.foot_x)
    assert [s.kind for s in a] == [s.kind for s in b] and len(a) == 4
    for x, y in zip(a, b, strict=True):
        assert (
            abs(x.liftoff_t - y.liftoff_t) <= 1.5e-3
            and abs(x.touchdown_t - y.touchdown_t) <= 1.5e-3
        )
        # the logged reference's footsteps are the replanned ones, re-anchored on the feet
        assert x.length_m == pytest.approx(y.length_m, abs=2e-3)
