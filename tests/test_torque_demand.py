"""Torques a plan needs in single support (control.torque_demand, ``heeltoe torques``).

Checked against physics derived without RNEA: statics (standing still on one foot, the sole
carries the weight with its centre of pressure under the CoM) and Newton's law on the replayed
CoM path (the stance force is m (c'' - g), c'' by finite differences of the IK's CoM positions).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.ndimage import uniform_filter1d
from test_cli_plan import heeltoe

import models
from control.controller import ControllerParams
from control.dynamics_filter import ReplayResult, replay
from control.joints import robot_ik
from control.torque_demand import single_support_torques
from planner.plan import plan as make_plan
from planner.scenario import load_scenario
from sim.contact import cop_on_plane

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "scenarios" / "talos_short_heeltoe.toml"
G = 9.81


@pytest.fixture(scope="module")
def talos():
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    return robot, model, tuple(f.sole_frame for f in robot.feet)


def test_standing_still_on_one_foot_is_statics(talos):
    """v = a = 0 at half-sitting with only the right sole loaded: the sole carries m g
    vertically, its centre of pressure is the CoM's ground projection, and a swing-leg joint
    holds just its own leg's weight (the generalized gravity of that joint)."""
    robot, model, feet = talos
    q0 = models.reference_configuration(robot, model)
    n = 5
    rep = ReplayResult(
        t=np.arange(n) * 1e-3,
        com=np.zeros((n, 3)),
        zmp_ref=np.zeros((n, 3)),
        zmp_mb=np.zeros((n, 2)),
        q=np.tile(q0, (n, 1)),
        v=np.zeros((n, model.nv)),
    )
    d = single_support_torques(model, rep, lambda t: (True, False), feet)
    m = pin.computeTotalMass(model)
    assert d.t.size == n and (d.stance == 0).all()
    np.testing.assert_allclose(d.wrench[:, :3], np.tile([0.0, 0.0, m * G], (n, 1)), atol=2e-2)
    com = pin.centerOfMass(model, model.createData(), q0)
    for w, o in zip(d.wrench, d.sole_origin, strict=True):
        np.testing.assert_allclose(cop_on_plane(w[:3], w[3:], o, 0.0)[:2], com[:2], atol=1e-9)
    g = pin.computeGeneralizedGravity(model, model.createData(), q0)[6:]
    swing = d.legs[1]
    np.testing.assert_allclose(d.tau[0, swing], g[swing], atol=1e-9)
    # the stance knee carries the body: far more than the swing knee
    assert abs(d.tau[0, d.legs[0][3]]) > 10 * abs(d.tau[0, d.legs[1][3]])


def test_stance_force_is_newtons_law_on_the_replayed_com(talos):
    """Walking: in single support the stance force equals m (c'' - g), with c'' the second
    finite difference of the replayed CoM positions (kinematics only, smoothed like the
    demand's accelerations)."""
    robot, model, feet = talos
    sc = load_scenario(SHORT)
    pl = make_plan(sc)
    q0 = models.reference_configuration(robot, model)
    cp = ControllerParams()
    ik = robot_ik(model, robot, q0, 1e-3, cp)
    rep = replay(ik, pl, 1e-3)

    def contacts(t):
        s = pl.sample(t)
        return s.contact_r, s.contact_l

    d = single_support_torques(model, rep, contacts, feet)
    arr = pl.to_arrays(1e-3)
    n_ssp = int(np.sum(arr["contact_r"] != arr["contact_l"]))
    assert abs(d.t.size - n_ssp) <= 2 and d.t.size > 500
    acc = np.gradient(np.gradient(rep.com, 1e-3, axis=0), 1e-3, axis=0)
    acc = uniform_filter1d(acc, 10, axis=0, mode="nearest")
    k = np.round(d.t / 1e-3).astype(int)
    m = pin.computeTotalMass(model)
    expected = m * (acc[k] + [0.0, 0.0, G])
    err = d.wrench[:, :3] - expected
    rms = np.sqrt(np.mean(err**2, axis=0))
    assert (rms < 1e-3 * m * G).all(), rms
    # the plan moves: the horizontal force is not trivially zero
    assert np.sqrt(np.mean(expected[:, 0] ** 2)) > 0.02 * m * G


def test_leg_ratio_rejects_unknown_role(talos):
    robot, model, feet = talos
    q0 = models.reference_configuration(robot, model)
    rep = ReplayResult(
        np.arange(2) * 1e-3, np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 2)),
        np.tile(q0, (2, 1)), np.zeros((2, model.nv)),
    )  # fmt: skip
    d = single_support_torques(model, rep, lambda t: (False, True), feet)
    assert d.leg_ratio("stance").shape == (2, 6)
    with pytest.raises(ValueError, match="'stance', 'swing'"):
        d.leg_ratio("support")


def test_speed_ratio_by_role_picks_each_legs_joints(talos):
    """The joint speeds over their limits, by role: tick 0 stands on the right foot with the
    left knee at its velocity limit, tick 1 on the left with the right hip pitch at half its."""
    robot, model, feet = talos
    q0 = models.reference_configuration(robot, model)
    v = np.zeros((2, model.nv))
    knee_l = model.joints[model.getJointId("leg_left_4_joint")].idx_v
    hip_r = model.joints[model.getJointId("leg_right_3_joint")].idx_v
    v[0, knee_l] = -model.velocityLimit[knee_l]
    v[1, hip_r] = 0.5 * model.velocityLimit[hip_r]
    rep = ReplayResult(np.arange(2) * 1e-3, np.zeros((2, 3)), np.zeros((2, 3)),
                       np.zeros((2, 2)), np.tile(q0, (2, 1)), v)  # fmt: skip
    d = single_support_torques(model, rep, lambda t: (t < 5e-4, t > 5e-4), feet)
    assert d.stance.tolist() == [0, 1]
    swing, stance = d.leg_ratio("swing", d.speed_ratio), d.leg_ratio("stance", d.speed_ratio)
    np.testing.assert_allclose(swing[0], [0, 0, 0, 1, 0, 0], atol=1e-12)  # left knee swings
    np.testing.assert_allclose(swing[1], [0, 0, 0.5, 0, 0, 0], atol=1e-12)  # right hip
    assert not stance.any()


def test_cli_torques_reports_the_plan(tmp_path):
    """``heeltoe torques`` as a user runs it: the table, a JSON whose single-support tick count
    is the plan's and whose peak speed is the plan's own CoM peak over one step period."""
    out = tmp_path / "tq.json"
    r = heeltoe("torques", str(SHORT), "--json", str(out))
    assert r.returncode == 0, r.stderr
    assert "stance" in r.stdout and "swing" in r.stdout and "over the limit" in r.stdout
    rep = json.loads(out.read_text())
    sc = load_scenario(SHORT)
    arr = make_plan(sc).to_arrays(1e-3)
    n_ssp = int(np.sum(arr["contact_r"] != arr["contact_l"]))
    assert abs(rep["single_support_ticks"] - n_ssp) <= 2
    period = sc.timing.ssp + sc.timing.dsp
    n = int(round(period / 1e-3))
    x = arr["com"][:, 0]
    plan_peak = 3.6 * np.max((x[n:] - x[:-n]) / period)
    assert abs(rep["plan_peak_speed_kmh"] - plan_peak) < 0.05 * plan_peak
    roles = {j["role"] for j in rep["joints"]}
    assert roles == {"stance", "swing", "upper body"}
    assert all(j["p95"] <= j["p99"] <= j["max"] for j in rep["joints"])
    # the IK keeps every joint within its velocity limit; the short walk never reaches one
    assert all(0.0 < j["speed_max"] < 1.0 for j in rep["joints"] if j["role"] != "upper body")
    assert all(j["at_speed_limit_pct"] == 0.0 for j in rep["joints"])
    # the legs' reach (control.leg_reach): the largest excess in swing lies where the plan has
    # that foot in the air, the one in contact where it stands
    assert [r["leg"] for r in rep["reach"]] == ["right", "left"] and "leg reach" in r.stdout
    for side, row in zip("rl", rep["reach"], strict=True):
        assert 0.6 < row["length_m"] < 0.8
        k_swing = int(round(row["swing_max_t"] / 1e-3))
        k_contact = int(round(row["contact_max_t"] / 1e-3))
        assert not arr[f"contact_{side}"][k_swing] and arr[f"contact_{side}"][k_contact]


def test_cli_torques_bad_filter_passes_is_one_line(tmp_path):
    r = heeltoe("torques", str(SHORT), "--dynamics-filter", "-1", "--json", str(tmp_path / "x"))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "--dynamics-filter" in r.stderr
    assert not (tmp_path / "x").exists()
