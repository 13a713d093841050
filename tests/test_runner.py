"""The run loop and ``heeltoe run`` on a real short Talos walk in MuJoCo.

Regression bounds of the short flat walk (4 steps of 0.2 m, ``scenarios/talos_short.toml``):
no fall, support-foot ZMP RMS error below 15 mm, weight-ratio RMS error below 0.05 (the
issue's targets for the nominal walk), no QP failure. The summary's numbers are re-derived from
the per-tick records with independent code; the fast sole-wrench measurement is checked
against ``sim.contact`` (MuJoCo contact forces); falls and infeasible QPs are results.
"""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import models
from planner.plan import plan as make_plan
from planner.scenario import load_scenario
from sim.cli import main as cli_main
from sim.runner import RunOptions, Simulation

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "scenarios" / "talos_short.toml"
SUMMARY_KEYS = (
    "scenario",
    "robot",
    "qp_backend",
    "ended",
    "fell",
    "fall_time_s",
    "fall_reason",
    "duration_s",
    "distance_m",
    "mean_speed_kmh",
    "peak_speed_kmh",
    "longest_step_m",
    "zmp_rms_mm",
    "zmp_peak_mm",
    "zmp_world_rms_mm",
    "weight_rms",
    "weight_peak",
    "qp_failures",
    "dynamics_filter_mm",
    "leg_reach_mm",
    "reach_drop_mm",
    "real_time_factor",
    "torque_saturation_pct",
    "torque_demand_peak",
    "torque_hf_share",
    "disturbances",
    "replan",
    "torque_clip_pct",
    "ik_bounded_pct",
)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The CLI on the short walk (summary file), plus the same walk with records kept."""
    out = tmp_path_factory.mktemp("run") / "summary.json"
    err = io.StringIO()  # not a terminal: progress as plain lines
    with contextlib.redirect_stderr(err):
        code = cli_main(["run", str(SHORT), "--summary", str(out)])
    summary = json.loads(out.read_text())
    return code, summary, err.getvalue()


@pytest.fixture(scope="module")
def recorded():
    sc = load_scenario(SHORT)
    sim = Simulation(make_plan(sc), models.get_robot("talos"), sc.sole, RunOptions(records=True))
    res = sim.run(step_period_s=sc.timing.ssp + sc.timing.dsp)
    return sc, sim, res


def test_progress_names_each_stage_in_plain_lines(short_run):
    err = short_run[2]
    assert "\r" not in err
    lines = err.splitlines()
    stages = ("planning talos_short", "building the talos models", "setting up the controller",
              "dynamics filter: 3 passes", "the robot settles", "simulating")  # fmt: skip
    at = [next(i for i, line in enumerate(lines) if s in line) for s in stages]
    assert at == sorted(at)  # in the order they happen
    assert "simulated" in lines[-1] and "100.0%" in lines[-1]
    assert all(line.startswith("heeltoe: ") for line in lines)


def test_short_walk_completes_with_tracking_bounds(short_run):
    code, s, _ = short_run
    assert code == 0
    assert tuple(s) == SUMMARY_KEYS
    assert s["ended"] == "completed" and not s["fell"]
    assert s["qp_failures"] == 0
    assert s["zmp_rms_mm"]["all"] < 15.0
    assert s["weight_rms"] < 0.05
    assert s["longest_step_m"] == pytest.approx(0.2)
    # the feet end 0.6 m ahead: the base must have followed
    assert s["distance_m"] == pytest.approx(0.6, abs=0.05)
    # the whole-body ZMP error of the IK's motion, one entry per replay, does not grow
    f = s["dynamics_filter_mm"]
    assert len(f) == 4 and f[-1] <= f[0]
    # 0.2 m steps stay well within the legs' reach (control.leg_reach), in swing and in contact
    assert set(s["leg_reach_mm"]) == {"swing", "contact"}
    assert all(-150.0 < v < -10.0 for v in s["leg_reach_mm"].values())


def test_bad_dynamics_filter_passes_is_a_one_line_error(tmp_path, capsys):
    out = tmp_path / "summary.json"
    code = cli_main(["run", str(SHORT), "--dynamics-filter", "-2", "--summary", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists()
    assert len(err.splitlines()) == 1 and "--dynamics-filter" in err and ">= 0" in err


def test_summary_matches_records(recorded):
    sc, sim, res = recorded
    recs = sim.records
    assert not res["fell"] and len(recs) == sim.n_ticks
    # the plan, then settle_s standing on its last sample
    assert res["duration_s"] == pytest.approx(sim.plan.duration + sim.options.settle_s + sim.dt)
    t = np.array([r.t for r in recs])
    base_x = np.array([r.base_pos[0] for r in recs])
    com_x = np.array([r.com_meas[0] for r in recs])
    both = np.array([r.ref.contact_r and r.ref.contact_l for r in recs])
    lift = next(i for i, b in enumerate(both) if not b)
    land = max(i for i, b in enumerate(both) if not b) + 1
    # a straight walk: the walked path's length is the forward displacement (the stride
    # average removes the sway), so plain x differences give the speeds within 1 %
    mean = (base_x[land] - base_x[lift]) / (t[land] - t[lift]) * 3.6
    assert res["mean_speed_kmh"] == pytest.approx(mean, rel=0.01)
    assert res["distance_m"] == pytest.approx(base_x[-1] - base_x[0], rel=0.01)
    # peak: a plain loop over windows of one step period
    n = int(round((sc.timing.ssp + sc.timing.dsp) / 1e-3))
    peak = max((com_x[i + n] - com_x[i]) / (t[i + n] - t[i]) for i in range(len(t) - n)) * 3.6
    assert res["peak_speed_kmh"] == pytest.approx(peak, rel=1e-3)
    # the plan's own CoM speed over the same window bounds what the robot did
    plan_com = np.array([r.ref.com[0] for r in recs])
    plan_mean = (plan_com[land] - plan_com[lift]) / (t[land] - t[lift]) * 3.6
    assert mean == pytest.approx(plan_mean, rel=0.15)
    # ZMP RMS from the records, support feet only
    errs = []
    for r in recs:
        for c_ref, w, c, zm, zr in (
            (r.ref.contact_r, r.ref.w_r, r.contact_r_meas, r.zmp_r_meas_foot, r.zmp_r_ref_foot),
            (r.ref.contact_l, r.ref.w_l, r.contact_l_meas, r.zmp_l_meas_foot, r.zmp_l_ref_foot),
        ):
            if c_ref and c and w >= 0.25:
                errs.append(1e3 * np.hypot(*(zm - zr)[:2]))
    assert res["zmp_rms_mm"]["all"] == pytest.approx(np.sqrt(np.mean(np.square(errs))))
    # the same support ticks in world coordinates
    errs_w = []
    for r in recs:
        for c_ref, w, c, zm, zr in (
            (r.ref.contact_r, r.ref.w_r, r.contact_r_meas, r.zmp_r_meas, r.ref.zmp_r),
            (r.ref.contact_l, r.ref.w_l, r.contact_l_meas, r.zmp_l_meas, r.ref.zmp_l),
        ):
            if c_ref and c and w >= 0.25:
                errs_w.append(1e3 * np.hypot(*(zm - zr)[:2]))
    assert res["zmp_world_rms_mm"]["all"] == pytest.approx(np.sqrt(np.mean(np.square(errs_w))))
    w_err = [r.w_r_meas - r.ref.w_r for r in recs]
    assert res["weight_rms"] == pytest.approx(np.sqrt(np.mean(np.square(w_err))))


def test_measured_zmp_is_on_the_measured_sole(recorded):
    """The measured ZMP in the MEASURED sole frame lies on the sole: on its curve (the
    sole's x-z outline; flat in the middle, rising on the heel and toe arcs) and inside its
    width, whether or not the foot landed where the plan put it."""
    sc, sim, _ = recorded
    curve = sc.sole.outline(200)  # (M, 2) [x, z], heel tip to toe tip
    assert np.all(np.diff(curve[:, 0]) > 0)
    n = 0
    for r in sim.records:
        for loaded, z in (
            (r.contact_r_meas, r.zmp_r_meas_foot),
            (r.contact_l_meas, r.zmp_l_meas_foot),
        ):
            if not loaded:
                continue
            n += 1
            assert curve[0, 0] <= z[0] <= curve[-1, 0]
            assert z[2] == pytest.approx(np.interp(z[0], curve[:, 0], curve[:, 1]), abs=2e-3)
            assert abs(z[1]) <= 0.5 * sc.sole.width + 1e-3
    assert n > 1000


def test_sole_wrenches_match_contact_forces(recorded):
    """The cfrc_ext measurement equals sim.contact's sum over MuJoCo contacts."""
    sc, sim, _ = recorded
    cr, cl = sim.contact.body_contacts(sim.mj_data)
    ref = sim.contact.from_contacts(sim.mj_data)
    for mine, theirs in ((cr, ref["right"]), (cl, ref["left"])):
        np.testing.assert_allclose(mine.force, theirs.force, atol=1e-6)
        assert mine.in_contact == theirs.in_contact
        if mine.in_contact:
            np.testing.assert_allclose(mine.zmp, theirs.zmp, atol=1e-7)
    # and during single support, mid-walk
    sc2 = load_scenario(SHORT)
    s2 = Simulation(make_plan(sc2), models.get_robot("talos"), sc2.sole)
    for _ in range(1300):
        s2.step()
    mine = s2.contact.body_contacts(s2.mj_data)
    theirs = s2.contact.from_contacts(s2.mj_data)
    for a, side in zip(mine, ("right", "left"), strict=True):
        np.testing.assert_allclose(a.force, theirs[side].force, atol=1e-6)
        assert a.weight_ratio == pytest.approx(theirs[side].weight_ratio, abs=1e-9)


def test_push_is_detected_as_fall():
    sc = load_scenario(SHORT)
    sim = Simulation(make_plan(sc), models.get_robot("talos"), sc.sole)
    base = sim.mj_model.body(sim.robot.base_link).id
    for _ in range(100):
        sim.step()
    sim.mj_data.xfrc_applied[base, 0] = 3000.0  # a 3 kN shove for 0.1 s
    for _ in range(100):
        sim.step()
    sim.mj_data.xfrc_applied[base, 0] = 0.0
    res = sim.run()
    assert res["fell"] and res["ended"] == "fell"
    assert res["fall_time_s"] < 3.0
    assert res["fall_reason"]


def test_infeasible_qp_ticks_are_counted_and_survived():
    sc = load_scenario(SHORT)
    sim = Simulation(make_plan(sc), models.get_robot("talos"), sc.sole)
    for _ in range(300):
        sim.step()
    qp = sim.controller.qp
    good = qp.params
    qp.params = replace(good, f_min=10.0, cop_margin=-1.0)  # empty CoP region: infeasible
    for _ in range(5):
        sim.step()
        assert sim.last_output.qp_status in ("infeasible", "error")
    qp.params = good
    for _ in range(500):
        sim.step()
    assert qp.failures == 5
    assert not sim.fell


def test_bad_backend_is_a_one_line_error(capsys):
    assert cli_main(["run", str(SHORT), "--qp", "nope", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "nope" in err and "allowed" in err and "\n" not in err


@pytest.mark.parametrize(
    ("robot_table", "expected"),
    [
        ("", "robot.name: missing; heeltoe run needs [robot] name = one of g1, talos"),
        ('[robot]\nname = "asimo"\n', "robot.name: unknown robot 'asimo'; choose one of g1, talos"),
    ],
)
def test_scenario_without_known_robot_is_a_one_line_error(tmp_path, capsys, robot_table, expected):
    text = SHORT.read_text().replace('[robot]\nname = "talos"\n', robot_table)
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out = tmp_path / "summary.json"
    assert cli_main(["run", str(bad), "--summary", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"heeltoe run: error: {bad}: {expected}"]
    assert not out.exists()


def test_osqp_backend_walks():
    """The native OSQP back end drives the same walk through lift-off and a full step."""
    from control.controller import ControllerParams

    sc = load_scenario(SHORT)
    cp = replace(ControllerParams(), qp_backend="osqp")
    sim = Simulation(make_plan(sc), models.get_robot("talos"), sc.sole, RunOptions(controller=cp))
    for _ in range(2400):
        sim.step()
    assert not sim.fell
    assert sim.controller.qp.failures == 0
    assert sim.trace.contact_meas[:2400, 0].min() == 0  # the right foot did lift off


def test_fall_height_is_a_fraction_of_the_standing_base_height(recorded):
    """The base height that counts as a fall scales with the robot: a fraction of the base's
    height over the soles as the robot stands at the start of the walk (measured)."""
    _, sim, _ = recorded
    r0 = sim.records[0]
    standing = r0.base_pos[2] - 0.5 * (r0.ref.foot_r_pos[2] + r0.ref.foot_l_pos[2])
    fraction = sim.options.fall.min_base_height_fraction
    assert sim.min_base_height_m == pytest.approx(fraction * standing, abs=0.01)
