"""Replanning (planner.replan) on the planner alone: consistency, continuity, footsteps.

Stated tolerances (``pytest tests/test_replan.py -s`` prints the measured values):

- replanning at a phase boundary or inside a single support from the plan's own state
  reproduces the remaining plan within 0.25 mm (CoM), 0.5 mm (each loaded foot's ZMP times
  its weight), 0.2 mm (sole positions) and 2 mrad (pitch) on ``talos_flat`` and
  ``talos_heeltoe`` (measured: 0.11, 0.15-0.17, 0.001-0.03 mm, 0.4 mrad). Inside a phase the
  cut phase's ZMP velocities are re-optimised over what is left of it, the free footsteps
  move by a fraction of a millimetre and the replan weighs its terminal state 10 times more
  (``terminal_factor``): the remaining plan follows from those;
- without free footsteps and with the offline terminal weight a replan at a knot is the plan
  to 1e-6 m.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from planner import load_scenario, plan
from planner.com_zmp import FootstepFreedom, reach_violation
from planner.errors import PlannerError
from planner.footsteps import rot_z
from planner.lipm import G
from planner.replan import ReplanParams, cut_phases, footbase, plan_state, replan
from planner.scenario import com_zmp_params

SCENARIOS = ("talos_flat", "talos_heeltoe")
_plans: dict[str, object] = {}


def _plan(name: str):
    if name not in _plans:
        _plans[name] = plan(load_scenario(f"scenarios/{name}.toml"))
    return _plans[name]


def _compare(p0, p1, t0: float) -> dict[str, float]:
    """Largest differences (m, rad) between two plans from t0 to the end."""
    tt = np.arange(t0, p0.duration, 1e-3)
    a, b = p0.evaluate(tt), p1.evaluate(tt)
    return {
        "com": float(np.abs(a["com"] - b["com"]).max()),
        "zmp_loaded": max(
            float(np.max(a[f"w_{s}"][:, None] * np.abs(a[f"zmp_{s}"] - b[f"zmp_{s}"])))
            for s in "rl"
        ),
        "foot": max(float(np.abs(a[f"foot_{s}_pos"] - b[f"foot_{s}_pos"]).max()) for s in "rl"),
        "pitch": max(float(np.abs(a[f"pitch_{s}"] - b[f"pitch_{s}"]).max()) for s in "rl"),
    }


def _times(p0) -> list[float]:
    """Every knot but the last two, and the middle of every single support."""
    knots = p0.com_zmp.t_knots
    mids = [0.5 * (ph.t_start + ph.t_end) for ph in p0.phases if ph.kind != "D"]
    return [float(t) for t in knots[1:-2]] + mids


@pytest.mark.parametrize("name", SCENARIOS)
def test_replan_from_the_plans_own_state_reproduces_it(name: str) -> None:
    p0 = _plan(name)
    worst: dict[str, float] = {}
    for t0 in _times(p0):
        r = replan(p0, plan_state(p0, t0))
        assert r.converged
        assert np.allclose(r.shift, 0.0, atol=1e-9)
        for k, v in _compare(p0, r.plan, t0).items():
            worst[k] = max(worst.get(k, 0.0), v)
    print(name, {k: round(1e3 * v, 3) for k, v in worst.items()})
    assert worst["com"] < 2.5e-4
    assert worst["zmp_loaded"] < 5e-4
    assert worst["foot"] < 2e-4
    assert worst["pitch"] < 2e-3


def test_replan_without_free_footsteps_at_a_knot_is_the_plan() -> None:
    """No free footsteps, the offline terminal weight: the same problem over the same knots."""
    p0 = _plan("talos_heeltoe")
    for t0 in (0.0, 0.9, 2.2, 3.7):
        r = replan(p0, plan_state(p0, t0), ReplanParams(adjust_steps=0, terminal_factor=1.0))
        d = _compare(p0, r.plan, t0)
        assert d["com"] < 1e-6 and d["zmp_loaded"] < 1e-6, (t0, d)
        assert r.free == () and r.moved == ()


def _pushed(p0, t0: float, dv, sole_shift=(0.0, 0.0, 0.0)):
    """The plan's state with the CoM's velocity changed by dv (3,) (m/s): its DCM moves by
    dv / omega; and the support feet measured ``sole_shift`` (3,) away."""
    st = plan_state(p0, t0)
    omega = math.sqrt(G / p0.com_height)
    pos = st.sole_pos + np.asarray(sole_shift)
    return replace(st, dcm_error=np.asarray(dv)[:2] / omega, sole_pos=pos)


FIELDS = ("com", "zmp", "zmp_r", "zmp_l", "foot_r_pos", "foot_l_pos", "pitch_r", "pitch_l")
RATES = {"com": "com_vel", "foot_r_pos": "foot_r_vel", "foot_l_pos": "foot_l_vel",
         "pitch_r": "pitch_rate_r", "pitch_l": "pitch_rate_l"}  # fmt: skip


@pytest.mark.parametrize("t0", [1.55, 2.25, 2.9, 3.0])  # mid SSP, SSP start, touchdown
def test_references_are_continuous_across_a_replan(t0: float) -> None:
    """Finite differences over the switch: the old plan up to t0, the new one (in the frame
    translated by ``shift``) after it. A push of 0.3 m/s and a support foot measured 12 mm
    away from the plan make the new plan differ from the old one."""
    p0 = _plan("talos_heeltoe")
    r = replan(p0, _pushed(p0, t0, (0.3, -0.1, 0.0), (0.012, -0.008, 0.0)))
    assert r.anchor is not None and np.linalg.norm(r.shift) > 0.01
    old = p0.evaluate(np.array([t0 - 1e-6, t0]))
    new = r.plan.evaluate(np.array([t0, t0 + 1e-6]))
    later = r.plan.evaluate(np.array([t0 + 0.2]))
    for key in FIELDS:
        shift = r.shift if old[key].ndim == 2 else 0.0
        jump = np.max(np.abs(new[key][0] - (old[key][1] + shift)))
        assert jump < 1e-9, (key, jump)
        rate = RATES.get(key)
        if rate is None:
            continue
        # the rate: equal on both sides, and the positions' finite difference over the switch
        assert np.max(np.abs(new[rate][0] - old[rate][1])) < 1e-6, key
        fd = (new[key][1] - (old[key][0] + shift)) / 2e-6
        assert np.max(np.abs(fd - old[rate][1])) < 1e-3, (key, fd, old[rate][1])
    # ... and the new plan is not the old one
    assert np.max(np.abs(later["com"][0] - p0.evaluate(np.array([t0 + 0.2]))["com"][0])) > 1e-3


TURN = ReplanParams(anchor_turn=True)


def _turned(p0, t0: float, yaw: float):
    """The plan's state with both soles measured turned by ``yaw`` (rad) and 12 mm away."""
    st = _pushed(p0, t0, (0.0, 0.0, 0.0), (0.012, -0.008, 0.0))
    return replace(st, sole_rot=np.einsum("ij,fjk->fik", rot_z(yaw), st.sole_rot))


@pytest.mark.parametrize("t0", [1.0, 1.55])  # single support, double support (feet flat)
def test_a_turned_anchor_foot_turns_the_reference_continuously(t0: float) -> None:
    """Both feet measured turned by 0.1 rad (and the anchor 12 mm away): the replan moves
    the old reference by the anchor's footstep turned and shifted onto the measured foot,
    its footsteps with it; at the switch every position is the old one moved as a point,
    every rate the old one turned (finite differences over the switch as above), and the new
    pendulum starts at the old one's CoM and velocity moved so, without a CoM join."""
    p0 = _plan("talos_heeltoe")
    st = _turned(p0, t0, 0.1)
    r = replan(p0, st, TURN)
    m = r.motion
    assert r.anchor is not None and abs(m.yaw - 0.1) < 1e-9
    j = r.plan.phases[0].foothold(r.anchor)
    pivot = np.array([p0.footsteps[j].x, p0.footsteps[j].y])
    np.testing.assert_allclose(m.pivot[:2], pivot)
    np.testing.assert_allclose(m.point(pivot), pivot + m.shift[:2])
    # the footsteps are the old ones moved (no push: the free ones and those that follow
    # them within a millimetre)
    for k, (f, f0) in enumerate(zip(r.plan.footsteps, p0.footsteps, strict=True)):
        moved = m.footstep(f0)
        tol = 1e-3 if r.free and k >= min(r.free) else 1e-9
        assert math.hypot(f.x - moved.x, f.y - moved.y) < tol, k
        assert f.yaw == pytest.approx(f0.yaw + 0.1, abs=1e-12)
    old = p0.evaluate(np.array([t0 - 1e-6, t0]))
    new = r.plan.evaluate(np.array([t0, t0 + 1e-6]))
    for key in FIELDS:
        at = (lambda x: m.point(x)) if old[key].ndim == 2 else (lambda x: x)
        jump = np.max(np.abs(new[key][0] - at(old[key][1])))
        assert jump < 1e-9, (key, jump)
        rate = RATES.get(key)
        if rate is None:
            continue
        turned = m.vector(old[rate][1]) if old[rate].ndim == 2 else old[rate][1]
        assert np.max(np.abs(new[rate][0] - turned)) < 1e-6, key
        fd = (new[key][1] - at(old[key][0])) / 2e-6
        assert np.max(np.abs(fd - turned)) < 1e-3, (key, fd, turned)
    for side in "rl":
        rot = rot_z(0.1) @ old[f"foot_{side}_rot"][1]
        assert np.max(np.abs(new[f"foot_{side}_rot"][0] - rot)) < 1e-9
    # the new pendulum starts at the old one's state moved by the same motion (no CoM error
    # was measured): the CoM's join has nothing to correct
    assert r.plan.com_blend is not None
    assert np.max(np.abs(r.plan.com_blend.dpos)) < 1e-6, r.plan.com_blend.dpos
    assert np.max(np.abs(r.plan.com_blend.dvel)) < 1e-6, r.plan.com_blend.dvel
    # off (the default), or a smaller turn than turn_min_deg: the same state only translates
    for params in (ReplanParams(), replace(TURN, turn_min_deg=6.0)):
        r = replan(p0, st, params)
        assert r.motion.yaw == 0.0 and r.plan.footsteps[j].yaw == p0.footsteps[j].yaw
        assert np.linalg.norm(r.shift) > 0.01


def test_an_anchor_on_its_toe_does_not_turn_the_reference() -> None:
    """The stance foot of talos_heeltoe at 2.9 s is planned on its toe (pitch 0.22 rad):
    its measured yaw is not a foothold's, and the reference is only translated."""
    p0 = _plan("talos_heeltoe")
    assert abs(p0.sample(2.9).pitch_l) > 0.1
    r = replan(p0, _turned(p0, 2.9, 0.1), TURN)
    assert r.anchor == "left" and r.motion.yaw == 0.0
    assert np.linalg.norm(r.shift) > 0.01


@pytest.mark.parametrize(("name", "index"), [("talos_flat", 2), ("talos_heeltoe", 3)])
def test_an_early_touchdown_starts_the_double_support_now(name: str, index: int) -> None:
    """``replan(touchdown=True)`` 45 ms before a planned touchdown: the double support that
    followed starts now and ends as much earlier, the later phases and the walk's end come
    0.045 s earlier, the landed footstep is the measured foot's footbase, the landing foot
    starts unloaded, and the CoM, the ZMP and the stance foot are continuous across the
    switch; the landing foot's reference drops by the height it still had (about 2 mm)."""
    p0 = _plan(name)
    ssp = [q for q in p0.phases if q.kind != "D"][index]
    k = p0.phases.index(ssp)
    t0, lead = ssp.t_end - 0.045, 0.045
    st = plan_state(p0, t0)
    r = replan(p0, st, touchdown=True)
    assert r.time_shift == pytest.approx(lead, abs=1e-9)
    first = r.plan.phases[0]
    assert first.kind == "D" and first.t_start == pytest.approx(t0, abs=1e-9)
    assert first.t_end == pytest.approx(p0.phases[k + 1].t_end - lead, abs=1e-9)
    for q, q0 in zip(r.plan.phases[1:], p0.phases[k + 2 :], strict=True):
        assert q.t_start == pytest.approx(q0.t_start - lead, abs=1e-9)
    assert r.plan.duration == pytest.approx(p0.duration - lead, abs=1e-9)
    i = 0 if ssp.swing_foot == "right" else 1
    swing, stance = "rl"[i], "rl"[1 - i]
    fb = footbase(p0.sole, st.sole_pos[i], st.sole_rot[i])
    f = r.plan.footsteps[ssp.swing_to]
    np.testing.assert_allclose((f.x, f.y), fb[:2], atol=1e-9)
    old = p0.evaluate(np.array([t0 - 1e-6, t0]))
    new = r.plan.evaluate(np.array([t0, t0 + 1e-6]))
    for key, tol in (("com", 1e-9), ("com_vel", 1e-6), ("zmp", 1e-9), (f"foot_{stance}_pos", 1e-9)):
        assert np.max(np.abs(new[key][0] - old[key][1])) < tol, key
    assert new[f"contact_{swing}"][0] and new[f"w_{swing}"][0] == 0.0
    drop = np.max(np.abs(new[f"foot_{swing}_pos"][0] - old[f"foot_{swing}_pos"][1]))
    assert drop < 3e-3, drop


def test_pushing_the_com_forward_moves_the_next_footstep_forward() -> None:
    p0 = _plan("talos_flat")
    t0 = 2.55  # mid single support (left support, right foot swinging to footstep 4)
    nominal = p0.footsteps
    for dv, axis, sign in (
        ((0.2, 0.0, 0.0), 0, 1),
        ((-0.2, 0.0, 0.0), 0, -1),
        ((0.0, -0.2, 0.0), 1, -1),  # to the swing foot's side: it steps out
    ):
        r = replan(p0, _pushed(p0, t0, dv))
        j = r.plan.phases[0].swing_to
        step = r.plan.footsteps[j]
        d = (step.x - nominal[j].x, step.y - nominal[j].y)
        assert sign * d[axis] > 0.05, (dv, d)
        assert abs(d[1 - axis]) < 1e-3, (dv, d)
        assert step.yaw == nominal[j].yaw
    # no push: the footsteps stay within a millimetre
    r = replan(p0, plan_state(p0, t0))
    assert all(math.hypot(dx, dy) < 1e-3 for _, dx, dy in r.moved)


@pytest.mark.parametrize("follow", [True, False])
def test_a_walk_pushed_back_goes_on_from_its_moved_footstep(follow: bool) -> None:
    """``talos_flat`` pushed back by 0.25 m/s in mid single support: the landing footstep
    moves back by more than 0.1 m. With ``follow_moves`` the next step keeps its length
    (within 30 mm) and every later footstep its nominal step from the one before (the walk
    ends as far back, its terminal CoM too); without it the next footstep returns to its
    nominal position, more than 0.1 m longer a step than planned, and the later ones stay."""
    p0 = _plan("talos_flat")
    ph = [q for q in p0.phases if q.kind != "D"][3]
    t0 = ph.t_start + 0.5 * ph.duration
    params = ReplanParams(follow_moves=follow)
    r = replan(p0, _pushed(p0, t0, (-0.25, 0.0, 0.0)), params)
    steps, nominal = r.plan.footsteps, p0.footsteps
    j = ph.swing_to
    assert r.free == (j, j + 1)
    back = steps[j].x - nominal[j].x
    assert back < -0.1, back
    longer = (steps[j + 1].x - steps[j].x) - (nominal[j + 1].x - nominal[j].x)
    later = range(j + 2, len(steps))
    step = [(steps[i].x - steps[i - 1].x, steps[i].y - steps[i - 1].y) for i in later]
    step0 = [(nominal[i].x - nominal[i - 1].x, nominal[i].y - nominal[i - 1].y) for i in later]
    if follow:
        assert abs(longer) < 0.03, longer
        np.testing.assert_allclose(step, step0, atol=1e-6)
        assert steps[-1].x - nominal[-1].x < -0.1
        end = r.plan.evaluate(np.array([r.plan.duration]))["com"][0, 0]
        end0 = p0.evaluate(np.array([p0.duration]))["com"][0, 0]
        assert end - end0 < -0.1, (end, end0)
    else:
        assert longer > 0.1, longer
        for i in later:
            assert (steps[i].x, steps[i].y) == (nominal[i].x, nominal[i].y)
    # no push: the footsteps stay within a millimetre of the plan's
    r = replan(p0, plan_state(p0, t0), params)
    pairs = zip(r.plan.footsteps, nominal, strict=True)
    assert max(math.hypot(a.x - b.x, a.y - b.y) for a, b in pairs) < 1e-3


@pytest.mark.parametrize("seed", range(6))
def test_adjusted_footsteps_stay_within_their_bounds(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p0 = _plan("talos_flat" if seed % 2 else "talos_heeltoe")
    params = ReplanParams(adjust_steps=3, max_step_length=0.55, max_width=0.32)
    ph = [q for q in p0.phases if q.kind != "D"][2 + seed % 3]
    t0 = ph.t_start + rng.uniform(0.05, 0.4) * ph.duration
    r = replan(p0, _pushed(p0, t0, (*rng.uniform(-0.6, 0.6, 2), 0.0)), params)
    freedom = FootstepFreedom(
        r.free, params.step_weight, params.max_step_length, params.max_back_step,
        params.min_width, params.max_width, params.reach_scale,
    )  # fmt: skip
    steps = r.plan.footsteps
    assert reach_violation(steps, r.free, freedom) <= 1e-4
    for j in r.free:
        f, prev = steps[j], steps[j - 1]
        fwd, lat = f.x - prev.x, f.y - prev.y  # straight walks: yaw 0
        out = lat if f.foot == "left" else -lat
        assert -params.max_back_step - 1e-4 <= fwd <= params.max_step_length + 1e-4
        assert params.min_width - 1e-4 <= out <= params.max_width + 1e-4  # no crossing
        assert f.yaw == p0.footsteps[j].yaw
    # the swing in progress moved at most swing_speed x its remaining swing time
    j = r.plan.phases[0].swing_to
    if j in r.free:
        half = params.swing_speed * max(ph.t_end - t0 - params.freeze_s, 0.0)
        f, f0 = steps[j], p0.footsteps[j]
        assert max(abs(f.x - f0.x), abs(f.y - f0.y)) <= half + 1e-4


def test_a_longer_step_becomes_heel_to_toe() -> None:
    """Eq. (19) follows the adjusted step lengths: pushed forward in its first single support
    (a 0.3 m step, l_flat 0.3 m: flat), the stance foot's toe-off limit grows with the longer
    step and the plan rolls it onto its toe."""
    p0 = _plan("talos_heeltoe")
    ph = next(q for q in p0.phases if q.kind != "D")
    t0 = ph.t_start + 0.3 * ph.duration
    stance = ph.foothold("left" if ph.kind == "L" else "right")
    assert p0.com_zmp.bounds.pitch_upper[stance] == 0.0
    r = replan(p0, _pushed(p0, t0, (0.25, 0.0, 0.0)))
    b = r.plan.com_zmp.bounds
    assert b.step_length[stance] > 0.35
    assert b.pitch_upper[stance] > math.radians(3.0)
    tt = np.arange(t0, ph.t_end, 1e-3)
    s = "l" if ph.kind == "L" else "r"
    assert r.plan.evaluate(tt)[f"pitch_{s}"].max() > math.radians(1.0)


def test_mid_swing_replan_lands_on_the_new_footstep_at_rest() -> None:
    p0 = _plan("talos_heeltoe")
    ph = [q for q in p0.phases if q.kind != "D"][3]
    t0 = ph.t_start + 0.4 * ph.duration
    r = replan(p0, _pushed(p0, t0, (0.25, 0.1, 0.0)))
    j = ph.swing_to
    s = ph.swing_foot[0]
    f = r.plan.footsteps[j]
    assert (f.x, f.y) != (p0.footsteps[j].x, p0.footsteps[j].y)
    land = r.plan.evaluate(np.array([ph.t_end - 1e-9, ph.t_end]))
    base = r.plan.feet.evaluate(np.array([ph.t_end])).footbase[0, "rl".index(s)]
    np.testing.assert_allclose(base[:2], (f.x, f.y), atol=1e-9)
    assert np.max(np.abs(land[f"foot_{s}_vel"][0, :2])) < 1e-6
    # the touchdown pitch is the next support's (heel strike at its ZMP)
    assert abs(land[f"pitch_{s}"][0] - land[f"pitch_{s}"][1]) < 1e-6


@pytest.mark.parametrize("lead,lift,clearance", [(0.3, 0.3, 0.02), (0.0, 0.0, None)])
def test_a_late_footstep_move_is_made_above_the_ground(lead, lift, clearance) -> None:
    """``talos_flat`` pushed forward by 0.25 m/s 0.2 s before a touchdown: the landing
    footstep moves more than 0.1 m. With ``move_lead`` and ``move_lift_per_m`` the move is
    made ``move_lead`` of the swing time left before touchdown (what is then left to the
    footstep is what the unpushed swing has left), and the footbase is 20 mm or more above
    the ground wherever it is 20 mm or more away from the footstep; with neither, it skims
    the ground on its way (under 5 mm)."""
    p0 = _plan("talos_flat")
    t0 = 2.7
    ph = next(q for q in p0.phases if q.t_start <= t0 < q.t_end)
    params = ReplanParams(move_lead=lead, move_lift_per_m=lift)
    r = replan(p0, _pushed(p0, t0, (0.25, 0.0, 0.0)), params)
    f = r.plan.footsteps[ph.swing_to]
    assert f.x - p0.footsteps[ph.swing_to].x > 0.1
    tt = np.arange(t0, ph.t_end + 5e-4, 1e-3)
    base = r.plan.feet.evaluate(tt).footbase[:, "rl".index(ph.swing_foot[0])]
    dist = np.hypot(base[:, 0] - f.x, base[:, 1] - f.y)
    # from move_lead before touchdown on, only the swing's own progress is left to make
    f0 = p0.footsteps[ph.swing_to]
    base0 = p0.feet.evaluate(tt).footbase[:, "rl".index(ph.swing_foot[0])]
    left0 = np.hypot(base0[:, 0] - f0.x, base0[:, 1] - f0.y)
    there = tt >= ph.t_end - lead * (ph.t_end - t0) + 1e-3
    assert np.all(dist[there] <= left0[there] + 1e-6)
    assert dist[tt < ph.t_end - 0.1].min() > 0.02
    if clearance is None:
        assert base[dist > 0.02, 2].min() < 0.005
    else:
        assert base[dist > 0.02, 2].min() > clearance


def test_a_support_foot_pitches_at_most_its_slack_beyond_eq19() -> None:
    """Pushed forward by 0.5 m/s in mid single support, stage 1 of ``talos_flat`` (flat
    feet: eq. (19) limits 0) puts the ZMP beyond the flat sections. The feet then pitch by at
    most ``pitch_slack_deg`` (10 deg); with a slack beyond the sole's tips they roll up to
    the toe's tip pitch minus ``pitch_margin_deg``."""
    p0 = _plan("talos_flat")
    t0 = 2.55
    tt = np.arange(t0, t0 + 1.0, 1e-3)
    worst = {}
    for slack in (10.0, 90.0):
        # the landing footstep's box kept small (swing_speed, freeze_s), so that stage 1
        # cannot absorb the push by the step
        params = ReplanParams(pitch_slack_deg=slack, swing_speed=1.5, freeze_s=0.1)
        r = replan(p0, _pushed(p0, t0, (0.5, 0.0, 0.0)), params)
        e = r.plan.evaluate(tt)
        worst[slack] = max(float(np.abs(e[f"pitch_{s}"]).max()) for s in "rl")
    assert worst[10.0] <= math.radians(10.0) + 1e-9
    assert worst[10.0] > math.radians(9.0)  # the slack is used
    tip = p0.sole.max_pitch_toe - math.radians(com_zmp_params(p0.scenario.planner).pitch_margin_deg)
    assert worst[90.0] == pytest.approx(tip, abs=1e-6)


def test_footbase_inverts_eq14() -> None:
    p0 = _plan("talos_heeltoe")
    for t in np.linspace(1.0, 6.0, 41):
        ev = p0.evaluate(np.array([t]))
        for i, s in enumerate("rl"):
            if not ev[f"contact_{s}"][0]:
                continue
            k = p0.phases[int(ev["phase_index"][0])].foothold("right" if i == 0 else "left")
            fb = footbase(p0.sole, ev[f"foot_{s}_pos"][0], ev[f"foot_{s}_rot"][0])
            f = p0.footsteps[k]
            np.testing.assert_allclose(fb, (f.x, f.y, f.yaw), atol=1e-9)


def test_cut_phases_keep_weights_and_timing() -> None:
    p0 = _plan("talos_flat")
    for t0 in (0.3, 0.85, 1.2, 1.5):
        phases, k0 = cut_phases(p0.phases, t0)
        assert phases[0].t_start == pytest.approx(t0)
        assert phases[-1].t_end == pytest.approx(p0.duration)
        w = p0.evaluate(np.array([t0]))["w_r"][0]
        assert phases[0].w_r_start == pytest.approx(w, abs=1e-12)
        assert phases[0].w_r_end == p0.phases[k0].w_r_end
    with pytest.raises(PlannerError, match="not inside a phase"):
        cut_phases(p0.phases, p0.duration)
