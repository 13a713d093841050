"""Both stages together on the paper scenarios: geometry of the sampled feet, gaits, npz.

Independent checks: the sole outline transformed by the sampled pose (lowest point,
ground contact), finite differences of sampled poses, eq. (19) recomputed here from the
footstep coordinates, scipy's rotation conversions.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner import load_scenario, parse_scenario, plan
from planner.feet import cycloid
from planner.plan import NPZ_KEYS, PlanSample

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NAMES = ("paper_fig8", "paper_fig9b", "paper_circular")


@pytest.fixture(scope="module", params=NAMES)
def paper_plan(request):
    return plan(load_scenario(SCENARIOS / f"{request.param}.toml"))


@pytest.fixture(scope="module", params=NAMES)
def exact_plan(request):
    """The paper plans with support_blend_s = 0: eq. (17) exactly."""
    return exact(request.param)


def exact(name):
    path = SCENARIOS / f"{name}.toml"
    text = path.read_text()
    assert "support_blend_s = 0.01 " in text
    return plan(parse_scenario(text.replace("support_blend_s = 0.01 ", "support_blend_s = 0.0 "),
                               str(path)))  # fmt: skip


@pytest.fixture(scope="module")
def fig8():
    return plan(load_scenario(SCENARIOS / "paper_fig8.toml"))


def outline(sole, n=2000):
    ol = sole.outline(n)
    flat = np.stack([np.linspace(-sole.l_heel, sole.l_toe, n), np.zeros(n)], -1)
    pts = np.concatenate([ol, flat])
    return np.stack([pts[:, 0], np.zeros(len(pts)), pts[:, 1]], -1)  # (M, 3) sole frame


def lowest_points(pos, rot, pts, chunk=200):
    """World lowest outline point (S, 3) for poses pos (S, 3), rot (S, 3, 3)."""
    out = np.empty_like(pos)
    for a in range(0, len(pos), chunk):
        w = pos[a : a + chunk, None, :] + np.einsum("sij,mj->smi", rot[a : a + chunk], pts)
        out[a : a + chunk] = w[np.arange(len(w)), np.argmin(w[..., 2], axis=1)]
    return out


def eq19_limits(p):
    """(lower, upper) pitch limits (rad) per footstep, recomputed from the coordinates."""
    sc = p.scenario.planner
    xy = np.array([[f.x, f.y] for f in p.footsteps])
    yaw = np.array([f.yaw for f in p.footsteps])
    ls = np.zeros(len(xy))
    d = xy[1:] - xy[:-1]
    ls[:-1] = np.cos(yaw[:-1]) * d[:, 0] + np.sin(yaw[:-1]) * d[:, 1]
    l_prev = np.concatenate([[0.0], ls[:-1]])
    lower = -math.radians(sc.k_heel_deg_per_m) * np.maximum(0.0, l_prev - sc.l_flat)
    upper = math.radians(sc.k_toe_deg_per_m) * np.maximum(0.0, ls - sc.l_flat)
    return ls, lower, upper


def test_public_imports():
    import planner

    for name in ("load_scenario", "plan", "Plan", "PlanSample", "Scenario", "ScenarioError"):
        assert hasattr(planner, name)


def test_support_foot_rolls_on_its_zmp(exact_plan):
    p = exact_plan
    t = np.arange(0.0, p.duration, 4e-3)
    e = p.evaluate(t)
    pts = outline(p.sole)
    tol_x = 3 * p.sole.length / 2000
    n_rolling = 0
    for s in "rl":
        c = e[f"contact_{s}"]
        low = lowest_points(e[f"foot_{s}_pos"][c], e[f"foot_{s}_rot"][c], pts)
        zmp = e[f"zmp_{s}"][c]
        pitch = e[f"pitch_{s}"][c]
        assert np.all(low[:, 2] > -1e-9), "support sole below the ground"
        assert np.all(low[:, 2] < 1e-6), "support sole off the ground"
        # pitch from the sampled rotation equals the profile's pitch at the ZMP's x, eq. (17)
        R = e[f"foot_{s}_rot"][c]
        pitch_R = np.arctan2(-R[:, 2, 0], R[:, 0, 0])
        base = e[f"foot_{s}_pos"][c] - np.einsum(
            "sij,j->si", R, [0, 0, 0]
        )  # sole-frame origin; its foothold is found from the footsteps
        steps = np.array([[f.x, f.y, f.yaw] for f in p.footsteps])
        j = np.argmin(np.linalg.norm(steps[None, :, :2] - base[:, None, :2], axis=-1), axis=1)
        fx, fy, fyaw = steps[j].T
        d = (zmp[:, 0] - fx) * np.cos(fyaw) + (zmp[:, 1] - fy) * np.sin(fyaw)
        np.testing.assert_allclose(pitch_R, p.sole.phi(d), atol=1e-9)
        np.testing.assert_allclose(pitch, pitch_R, atol=1e-12)
        # on an arc the single lowest point is under the ZMP (rolling without slip)
        arc = np.abs(pitch) > 1e-3
        n_rolling += int(arc.sum())
        np.testing.assert_allclose(low[arc, 0], zmp[arc, 0], atol=tol_x)
        np.testing.assert_allclose(low[arc, 1], zmp[arc, 1], atol=1e-6 + p.sole.width / 2)
        # flat: the ZMP is under the flat section of that footprint
        flat = pitch == 0.0
        assert np.all((d[flat] >= -p.sole.l_heel - 1e-9) & (d[flat] <= p.sole.l_toe + 1e-9))
    assert n_rolling > 200


def test_feet_continuous_and_velocities_are_derivatives(paper_plan):
    p = paper_plan
    knots = p.com_zmp.t_knots
    rng = np.random.default_rng(3)
    t = rng.uniform(0.0, p.duration, 500)
    h = 1e-6
    t = t[np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > 10 * h]
    e, ep, em = p.evaluate(t), p.evaluate(t + h), p.evaluate(t - h)
    for s in "rl":
        fd = (ep[f"foot_{s}_pos"] - em[f"foot_{s}_pos"]) / (2 * h)
        np.testing.assert_allclose(e[f"foot_{s}_vel"], fd, atol=2e-6)
        R = e[f"foot_{s}_rot"]
        W = (ep[f"foot_{s}_rot"] - em[f"foot_{s}_rot"]) / (2 * h) @ np.swapaxes(R, -1, -2)
        omega = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], -1)
        np.testing.assert_allclose(e[f"foot_{s}_angvel"], omega, atol=2e-5)
    # no jump in position anywhere: steps of a fine grid bounded by the speed
    tt = np.arange(0.0, p.duration, 2e-4)
    f = p.evaluate(tt)
    for s in "rl":
        step = np.linalg.norm(np.diff(f[f"foot_{s}_pos"], axis=0), axis=-1)
        vmax = np.linalg.norm(f[f"foot_{s}_vel"], axis=-1).max()
        assert step.max() <= 2e-4 * vmax * 1.02 + 1e-12
    # at every phase boundary position and velocity are continuous (lift-off, touchdown: the
    # footbase at rest and the pitch rate matched; inside a support: the C1 blend)
    eps = 1e-10  # angular accelerations reach ~1e3 rad/s^2 in the blends
    a, b = p.evaluate(knots[1:-1] - eps), p.evaluate(knots[1:-1] + eps)
    for s in "rl":
        for key, tol in (("pos", 1e-8), ("vel", 1e-6), ("angvel", 1e-6)):
            np.testing.assert_allclose(a[f"foot_{s}_{key}"], b[f"foot_{s}_{key}"], atol=tol)


def test_blended_support_stays_within_a_millimetre_of_its_zmp(paper_plan):
    p = paper_plan
    t = np.arange(0.0, p.duration, 1e-3)
    e, x = p.evaluate(t), exact(p.scenario.name).evaluate(t)
    for s in "rl":
        c = e[f"contact_{s}"]
        dev = np.abs(e[f"d_{s}"] - x[f"d_{s}"])[c]
        assert dev.max() < 1e-3
        assert np.mean(dev == 0.0) > 0.9  # eq. (17) exactly outside the short blend windows


def test_swing_lifts_to_h_lift_and_never_penetrates(paper_plan):
    p = paper_plan
    h_lift = p.scenario.planner.h_lift
    pts = outline(p.sole)
    t = np.arange(0.0, p.duration, 1e-2)
    e = p.evaluate(t)
    for s in "rl":
        low = lowest_points(e[f"foot_{s}_pos"], e[f"foot_{s}_rot"], pts)
        assert low[:, 2].min() > -1e-9
    for ph in p.phases:
        if ph.swing_foot is None:
            continue
        s = ph.swing_foot[0]
        ts = np.linspace(ph.t_start, ph.t_end, 41)
        f = p.evaluate(ts)
        low = lowest_points(f[f"foot_{s}_pos"], f[f"foot_{s}_rot"], pts)
        _, c_v, _, _ = cycloid(np.linspace(0.0, 1.0, 41))
        # on the footbase (eq. (15)), but where the swing's pivot blends from the toe end to
        # the heel end (planner.feet): below it by at most |pitch| (l_toe + l_heel)
        below = c_v * h_lift - low[:, 2]
        reach = np.abs(f[f"pitch_{s}"]) * (p.sole.l_toe + p.sole.l_heel)
        assert np.all(below > -2e-6) and np.all(below < reach + 2e-6)
        assert np.mean(np.abs(below) < 2e-6) > 0.8
        assert low[20, 2] == pytest.approx(h_lift, abs=2e-6)
        assert np.all(np.degrees(np.abs(f[f"pitch_{s}"])) < 60.0)  # stays on the sole


def test_landing_heel_first_lift_off_toe_first(paper_plan):
    p = paper_plan
    for ph in p.phases:
        if ph.swing_foot is None:
            continue
        s = ph.swing_foot[0]
        e = p.evaluate(np.array([ph.t_start, ph.t_end]))
        assert e[f"pitch_{s}"][0] >= -1e-12, f"lift-off heel first at t = {ph.t_start}"
        assert e[f"pitch_{s}"][1] <= 1e-12, f"toe-first landing at t = {ph.t_end}"


def test_pitch_follows_step_length_within_eq19(paper_plan):
    p = paper_plan
    ls, lower, upper = eq19_limits(p)
    t = np.arange(0.0, p.duration, 1e-3)
    e = p.evaluate(t)
    tol = math.radians(0.5)  # bounds are penalties (ComZmpParams.zmp_margin_x keeps them in)
    toe, heel = {}, {}
    for j, foot, land, leave in p.supports():
        s = foot[0]
        inside = (t >= land) & (t <= leave)
        pitch = e[f"pitch_{s}"][inside]
        assert pitch.max() <= upper[j] + tol and pitch.min() >= lower[j] - tol
        if upper[j] == 0.0:
            assert pitch.max() <= 0.0  # exactly: the toe side stays flat
        else:
            assert pitch.max() > 0.0  # heel-off happens
        if lower[j] == 0.0:
            assert pitch.min() >= 0.0
        else:
            assert pitch.min() < 0.0  # heel strike
        toe[j], heel[j] = pitch.max(), pitch.min()
    # larger steps give larger toe-off and heel-strike pitch
    long = [j for j in toe if ls[j] > p.scenario.planner.l_flat + 1e-9]
    for a in long:
        for b in long:
            if ls[a] < ls[b] - 1e-9:
                assert toe[a] < toe[b]
    landed = [j for j in heel if ls[j - 1] > p.scenario.planner.l_flat + 1e-9]
    for a in landed:
        for b in landed:
            if ls[a - 1] < ls[b - 1] - 1e-9:
                assert heel[a] > heel[b]


def test_short_steps_walk_flat_exactly():
    text = (SCENARIOS / "paper_fig8.toml").read_text()
    text = text.replace(
        "[0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]", "[0.2, 0.3, 0.3, 0.25, 0.3, 0.0]"
    )
    p = plan(parse_scenario(text, "flat.toml"))
    a = p.to_arrays()
    assert np.all(a["pitch_r"] == 0.0) and np.all(a["pitch_l"] == 0.0)
    # the sole stays parallel to the ground: the quaternion is a pure yaw (here identity)
    np.testing.assert_array_equal(a["foot_r_quat"][:, 1:3], 0.0)


def test_fig8_gait_flat_then_heel_off_in_single_support(fig8):
    rows = fig8.gait_table()
    for r in rows:
        if r.step_length <= fig8.scenario.planner.l_flat + 1e-9:
            assert r.heel_off == "flat"
        else:
            assert r.heel_off == "SSP"


def test_npz_arrays_match_sample(fig8):
    a = fig8.to_arrays(1e-3)
    assert tuple(a) == NPZ_KEYS
    n = len(a["t"])
    assert n == int(round(fig8.duration / 1e-3)) + 1
    shapes = {
        "t": (n,), "com": (n, 3), "com_vel": (n, 3), "zmp": (n, 3), "zmp_r": (n, 3),
        "zmp_l": (n, 3), "w_r": (n,), "w_l": (n,), "foot_r_pos": (n, 3), "foot_l_pos": (n, 3),
        "foot_r_quat": (n, 4), "foot_l_quat": (n, 4), "pitch_r": (n,), "pitch_l": (n,),
        "contact_r": (n,), "contact_l": (n,), "phase": (n,), "com_height": (),
    }  # fmt: skip
    for k, shape in shapes.items():
        assert a[k].shape == shape, k
    assert a["contact_r"].dtype == bool and a["contact_l"].dtype == bool
    assert a["phase"].dtype.kind == "U" and set(np.unique(a["phase"])) == {"D", "R", "L"}
    assert float(a["com_height"]) == 0.98
    np.testing.assert_allclose(np.diff(a["t"]), 1e-3, atol=1e-12)
    # quaternions (w x y z) describe the sampled rotations
    rng = np.random.default_rng(5)
    for i in rng.integers(0, n, 40):
        s = fig8.sample(a["t"][i])
        assert isinstance(s, PlanSample)
        for k in NPZ_KEYS[1:-1]:
            np.testing.assert_array_equal(getattr(s, k), a[k][i], err_msg=k)
        for side in "rl":
            q = getattr(s, f"foot_{side}_quat")
            R = Rotation.from_quat(q, scalar_first=True).as_matrix()
            np.testing.assert_allclose(R, getattr(s, f"foot_{side}_rot"), atol=1e-12)
        assert s.contact_r == (s.phase != "L") and s.contact_l == (s.phase != "R")


def test_sample_off_grid_is_exact(fig8):
    for t in (0.0, 1.2345678, 3.3, 5.0000004, fig8.duration):
        s = fig8.sample(t)
        e = fig8.evaluate(np.array([t]))
        for k in ("com", "foot_r_pos", "foot_l_vel", "foot_r_angvel", "zmp_l"):
            np.testing.assert_allclose(getattr(s, k), e[k][0], atol=1e-7 if t == 3.3 else 1e-12)
        assert s.t == t and s.phase == str(e["phase"][0])
    # the ends: CoM at rest, feet flat and together
    end = fig8.sample(fig8.duration)
    np.testing.assert_allclose(end.com_vel, 0.0, atol=1e-3)  # stage 1: terminal cost
    assert end.pitch_r == 0.0 and end.pitch_l == 0.0


def test_sample_clips_and_ends_off_the_grid():
    text = (
        (SCENARIOS / "paper_fig8.toml").read_text().replace("final_dsp = 1.0", "final_dsp = 1.0337")
    )
    p = plan(parse_scenario(text, "odd.toml"))
    assert abs(p.duration / 1e-3 - round(p.duration / 1e-3)) > 0.1  # the end is off the grid
    end = p.evaluate(np.array([p.duration]))
    start = p.evaluate(np.array([0.0]))
    for t, ref in ((p.duration, end), (p.duration + 5.0, end), (-1.0, start), (0.0, start)):
        s = p.sample(t)
        assert s.t == t
        for k in ("com", "foot_r_pos", "foot_l_quat", "zmp", "foot_r_vel"):
            np.testing.assert_allclose(getattr(s, k), ref[k][0], atol=1e-12)
    # a time just before the end, off the grid, is evaluated exactly (not snapped to the end)
    t = p.duration - 4e-4
    np.testing.assert_allclose(p.sample(t).com, p.evaluate(np.array([t]))["com"][0], atol=1e-12)
