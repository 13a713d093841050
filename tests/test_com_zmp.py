"""Stage 1 (Section 3.2): the planned CoM and per-foot ZMPs, checked against the physics.

The stated penalty tolerance: the bounds are quadratic penalties of weight
``ComZmpParams.penalty_weight``, so a loaded foot's ZMP may pass the optimisation bound by a
little. On these walks the measured excess is below 2e-7 m (printed by
``test_loaded_zmp_within_bounds``); the test allows PENALTY_TOL = 1e-5 m, well inside
``zmp_margin_x`` (2 mm), so the eq. (20) range itself is never left.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner.com_zmp as cz
import planner.penalised_lq as lq
from planner.com_zmp import ComZmpParams, solve_com_zmp
from planner.errors import PlannerError
from planner.footsteps import Footstep, step_lengths, straight_walk
from planner.lipm import GRAVITY, time_constant, transition
from planner.phases import make_phases
from planner.sole import make_sole

PAPER_STEPS = [0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]
SOLE = make_sole("clothoid", l_heel=0.04, l_toe=0.04, kappa_heel=180.0, kappa_toe=180.0, width=0.12)
H = 0.98
PARAMS = ComZmpParams()
PENALTY_TOL = 1e-5  # m, see the module docstring
FOOT = ("right", "left")


def _solve(fs, dsp, solver="banded", ssp=0.5, params=PARAMS):
    ph = make_phases(fs, ssp, dsp, 1.0, 1.0)
    return solve_com_zmp(fs, ph, SOLE, params, H, solver)


def _arc_walk(n_steps: int = 8, turn: float = 0.15, step: float = 0.35, spacing: float = 0.2):
    """A walk turning left on an arc: footholds rotate with the heading."""
    radius = step / turn
    fs = [Footstep("right", 0.0, -spacing / 2, 0.0), Footstep("left", 0.0, spacing / 2, 0.0)]
    th = 0.0
    for j in range(n_steps):
        if j < n_steps - 1:
            th += turn
        foot = "right" if fs[-1].foot == "left" else "left"
        side = -1.0 if foot == "right" else 1.0
        cx, cy = radius * math.sin(th), radius * (1 - math.cos(th))
        fs.append(
            Footstep(
                foot,
                cx - side * spacing / 2 * math.sin(th),
                cy + side * spacing / 2 * math.cos(th),
                th,
            )
        )
    return tuple(fs)


WALKS = {
    "fig8": lambda: _solve(straight_walk(PAPER_STEPS, 0.205, "right"), 0.05),
    "fig9b": lambda: _solve(straight_walk(PAPER_STEPS, 0.205, "right"), 0.2),
    "arc": lambda: _solve(_arc_walk(), 0.1),
}
_cache: dict[str, cz.ComZmpTrajectory] = {}


@pytest.fixture(params=sorted(WALKS))
def traj(request: pytest.FixtureRequest) -> cz.ComZmpTrajectory:
    if request.param not in _cache:
        _cache[request.param] = WALKS[request.param]()
    return _cache[request.param]


def _local(tr: cz.ComZmpTrajectory, foot: str, t: np.ndarray, zmp: np.ndarray):
    """Foot ZMP in the frame of the foothold the phases give at t: (M, 2), foothold (M,)."""
    k = np.searchsorted(tr.t_knots, t, side="right") - 1
    k = np.clip(k, 0, len(tr.phases) - 1)
    f = np.array([tr.phases[j].foothold(foot) for j in k])
    pos = np.array([[s.x, s.y] for s in tr.footsteps])[f]
    yaw = np.array([s.yaw for s in tr.footsteps])[f]
    d = zmp[:, :2] - pos
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], -1), f


def _grid(tr, n=20001):
    return np.linspace(0.0, tr.duration, n)


def _assert_loaded_zmp_in_x_range(tr: cz.ComZmpTrajectory, t: np.ndarray):
    """The eq. (20) x range holds for each loaded foot's ZMP at times ``t`` (no tolerance);
    returns, per foot, (loc, f) of :func:`_local` at the ticks the foot carries weight."""
    s = tr.evaluate(t)
    out = []
    for foot, zmp, w in (("right", s.zmp_r, s.w_r), ("left", s.zmp_l, s.w_l)):
        loaded = w > 0.0
        loc, f = _local(tr, foot, t[loaded], zmp[loaded])
        assert np.all(loc[:, 0] >= tr.bounds.zmp_x_lower[f])
        assert np.all(loc[:, 0] <= tr.bounds.zmp_x_upper[f])
        out.append((loc, f))
    return out


def test_converged(traj) -> None:
    assert traj.converged
    assert 1 <= traj.iterations < PARAMS.max_iterations
    assert traj.x.shape == (len(traj.phases) + 1, 12) and traj.u.shape == (len(traj.phases), 6)


def test_starts_and_ends_at_rest(traj) -> None:
    fs = traj.footsteps
    s0 = traj.evaluate(0.0)
    np.testing.assert_allclose(s0.com, [(fs[0].x + fs[1].x) / 2, (fs[0].y + fs[1].y) / 2, H])
    np.testing.assert_allclose(s0.com_vel, 0.0, atol=0.0)
    right0, left0 = (fs[0], fs[1]) if fs[0].foot == "right" else (fs[1], fs[0])
    np.testing.assert_allclose(s0.zmp_r, [right0.x, right0.y, 0.0])
    np.testing.assert_allclose(s0.zmp_l, [left0.x, left0.y, 0.0])
    sf = traj.evaluate(traj.duration)
    target = [(fs[-1].x + fs[-2].x) / 2, (fs[-1].y + fs[-2].y) / 2, H]
    np.testing.assert_allclose(sf.com, target, atol=1e-3)  # 1 mm
    np.testing.assert_allclose(sf.com_vel, 0.0, atol=1e-3)  # 1 mm/s
    np.testing.assert_allclose(sf.zmp[:2], target[:2], atol=1e-3)  # so it stays at rest
    np.testing.assert_allclose(sf.com_acc, 0.0, atol=2e-2)


def test_weights_and_zmp_average(traj) -> None:
    t = _grid(traj)
    s = traj.evaluate(t)
    np.testing.assert_allclose(s.w_r + s.w_l, 1.0, atol=1e-15)
    assert np.all((s.w_r >= 0.0) & (s.w_r <= 1.0))
    np.testing.assert_allclose(
        s.zmp, s.w_r[:, None] * s.zmp_r + s.w_l[:, None] * s.zmp_l, atol=1e-12
    )  # eq. (3)
    # weights are those of the phases (Fig. 3)
    w_ph = np.array([traj.phases[k].weights(ti)[0] for k, ti in zip(s.phase, t, strict=True)])
    np.testing.assert_allclose(s.w_r, w_ph, atol=1e-12)
    np.testing.assert_allclose(s.zmp[:, 2], 0.0, atol=0.0)
    np.testing.assert_allclose(s.com[:, 2], H, atol=1e-12)


def test_sampled_com_satisfies_eq1(traj) -> None:
    """Central differences of the sampled CoM against eq. (1) with the sampled ZMP."""
    t = np.linspace(1e-3, traj.duration - 1e-3, 4001)
    dt = 1e-5
    sp, sm, s = traj.evaluate(t + dt), traj.evaluate(t - dt), traj.evaluate(t)
    T = time_constant(H)
    np.testing.assert_allclose((sp.com - sm.com) / (2 * dt), s.com_vel, atol=1e-7)
    acc_fd = (sp.com_vel - sm.com_vel) / (2 * dt)
    np.testing.assert_allclose(acc_fd, (s.com - s.zmp) / T**2 - GRAVITY, atol=1e-5)


def test_trajectory_is_continuous_and_follows_the_transition(traj) -> None:
    A, B, c = transition(traj.phases, traj.T)
    x, u = traj.x, traj.u
    pred = np.einsum("kij,kj->ki", A, x[:-1]) + np.einsum("kij,kj->ki", B, u) + c
    np.testing.assert_allclose(x[1:], pred, atol=1e-9)
    # sampled just before and after every knot
    tk = traj.t_knots[1:-1]
    a, b = traj.evaluate(tk - 1e-9), traj.evaluate(tk + 1e-9)
    for name in ("com", "com_vel", "zmp", "zmp_r", "zmp_l", "w_r"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-6, err_msg=name)


def test_loaded_zmp_within_bounds(traj) -> None:
    b = traj.bounds
    half = SOLE.width / 2 - PARAMS.zmp_margin_y
    worst = 0.0
    for loc, f in _assert_loaded_zmp_in_x_range(traj, _grid(traj)):
        # the optimisation bounds (eq. (20) minus margins), up to the penalty tolerance
        over = np.maximum.reduce(
            [
                b.zmp_x_lower[f] + PARAMS.zmp_margin_x - loc[:, 0],
                loc[:, 0] - b.zmp_x_upper[f] + PARAMS.zmp_margin_x,
                np.abs(loc[:, 1]) - half,
                np.zeros(len(f)),
            ]
        )
        worst = max(worst, float(over.max()))
    print(f"largest penalty excess over the ZMP bounds: {worst:.2e} m")
    assert worst <= PENALTY_TOL


def test_landings_heel_first_liftoffs_toe_first(traj) -> None:
    """NOTES.md trap: the unloaded foot's ZMP sets its pitch at touchdown and lift-off."""
    for p in traj.phases:
        if p.kind == "D":
            continue
        foot = p.swing_foot
        i = FOOT.index(foot)
        for t, want in ((p.t_start, "liftoff"), (p.t_end, "landing")):
            s = traj.evaluate(np.array([t]))
            zmp = (s.zmp_r, s.zmp_l)[i]
            # the foothold the foot leaves (lift-off) or lands on (touchdown)
            f = p.foothold(foot) if want == "liftoff" else p.swing_to
            fs = traj.footsteps[f]
            d = math.cos(fs.yaw) * (zmp[0, 0] - fs.x) + math.sin(fs.yaw) * (zmp[0, 1] - fs.y)
            pitch = float(SOLE.phi(d))
            if want == "landing":
                assert pitch <= 0.0, f"toe-first landing on footstep {f}: {math.degrees(pitch)}"
            else:
                assert pitch >= 0.0, f"heel-first lift-off from footstep {f}"


@pytest.mark.parametrize("dsp", [0.05, 0.2])
def test_flat_walk_is_flat(dsp: float) -> None:
    fs = straight_walk([0.2, 0.3, 0.3, 0.25, 0.3, 0.0], 0.2, "left")
    tr = _solve(fs, dsp)
    assert tr.converged
    t = _grid(tr)
    s = tr.evaluate(t)
    for foot, zmp, w in (("right", s.zmp_r, s.w_r), ("left", s.zmp_l, s.w_l)):
        loaded = w > 0.0
        loc, _ = _local(tr, foot, t[loaded], zmp[loaded])
        assert np.all(SOLE.phi(loc[:, 0]) == 0.0)


def _stance_table(tr):
    """Per footstep: max and min pitch while loaded on it (dense samples), and the pitch at
    the end of its single support and at its lift-off (from the knot states)."""
    t = _grid(tr)
    s = tr.evaluate(t)
    n = len(tr.footsteps)
    top, low = np.zeros(n), np.zeros(n)
    for foot, zmp, w in (("right", s.zmp_r, s.w_r), ("left", s.zmp_l, s.w_l)):
        loaded = w > 0.0
        loc, f = _local(tr, foot, t[loaded], zmp[loaded])
        pitch = SOLE.phi(loc[:, 0])
        np.maximum.at(top, f, pitch)
        np.minimum.at(low, f, pitch)
    end_ssp, liftoff = np.zeros(n), np.zeros(n)
    for k, p in enumerate(tr.phases):
        if p.kind == "D" or k + 2 > len(tr.phases):
            continue
        support = "right" if p.kind == "R" else "left"
        j = p.foothold(support)
        zmp = tr.evaluate(np.array([p.t_end, tr.phases[k + 1].t_end]))
        z = zmp.zmp_r if support == "right" else zmp.zmp_l
        loc, _ = _local(tr, support, np.array([p.t_start] * 2), z)  # frame of footstep j
        end_ssp[j], liftoff[j] = SOLE.phi(loc[:, 0])
    return top, low, end_ssp, liftoff


@pytest.mark.parametrize("dsp", [0.05, 0.2])
def test_pitch_grows_with_step_length_within_limits(dsp: float) -> None:
    """Longer steps give more toe-off and heel strike, within the eq. (19) limits."""
    fs = straight_walk(PAPER_STEPS, 0.205, "right")
    tr = _solve(fs, dsp)
    top, low, _, _ = _stance_table(tr)
    b = tr.bounds
    assert np.all(top <= b.pitch_upper + 1e-12) and np.all(low >= b.pitch_lower - 1e-12)
    ls = step_lengths(fs)
    assert np.all(top[ls <= PARAMS.l_flat + 1e-9] == 0.0)  # eq. (19): no toe-off, short step
    assert np.all(top[ls > PARAMS.l_flat + 1e-9] > 0.0)
    lengths = np.unique(np.round(ls, 9))
    for short, long in zip(lengths[:-1], lengths[1:], strict=True):
        if long > PARAMS.l_flat + 1e-9:
            assert top[np.isclose(ls, long)].min() > top[np.isclose(ls, short)].max()
    # heel strike on every footstep reached by a step longer than l_flat
    l_prev = np.insert(ls[:-1], 0, 0.0)
    assert np.all(low[l_prev > PARAMS.l_flat + 1e-9] < 0.0)
    assert np.all(low[l_prev <= PARAMS.l_flat + 1e-9] == 0.0)


def test_gait_of_fig9a() -> None:
    """DSP 0.05 s: flat contact at the short steps, then heel-off during single support
    (the heel is already up at the end of the SSP, not first in the following DSP)."""
    fs = straight_walk(PAPER_STEPS, 0.205, "right")
    tr = _solve(fs, 0.05)
    _, _, end_ssp, liftoff = _stance_table(tr)
    ls = step_lengths(fs)
    for j in range(1, len(fs) - 2):  # footsteps that support a single-support phase
        if ls[j] <= PARAMS.l_flat + 1e-9:
            assert end_ssp[j] == 0.0 and liftoff[j] == 0.0, j
        else:
            assert end_ssp[j] > math.radians(5.0), j


@pytest.mark.parametrize("name", sorted(WALKS))
def test_banded_equals_dense(name: str) -> None:
    a = WALKS[name]()
    fs, ph = a.footsteps, a.phases
    b = solve_com_zmp(fs, ph, SOLE, PARAMS, H, "dense")
    assert a.iterations == b.iterations
    np.testing.assert_allclose(a.x, b.x, atol=1e-7)
    np.testing.assert_allclose(a.u, b.u, atol=1e-6)
    assert a.cost == pytest.approx(b.cost, rel=1e-10)


def test_banded_lq_solve_equals_dense_for_coupled_and_separable() -> None:
    """One linear solve with an arbitrary set of active penalties, straight and turning."""
    rng = np.random.default_rng(3)
    for fs in (straight_walk(PAPER_STEPS, 0.205, "left"), _arc_walk()):
        ph = make_phases(fs, 0.5, 0.1, 1.0, 1.0)
        bounds = cz.zmp_bounds(fs, ph, SOLE, PARAMS)
        prob = cz._build_problem(fs, ph, bounds, time_constant(H), PARAMS)
        active = rng.random((2, *prob.lo.shape)) < 0.3
        Q, q = lq.model(prob, active, PARAMS.penalty_weight)
        banded = lq.BandedSolver(prob)
        assert banded.separable == all(f.yaw == 0.0 for f in fs)
        Xb, Ub = banded.solve(Q, q)
        Xd, Ud = lq.solve_lq_dense(prob, Q, q)
        np.testing.assert_allclose(Xb, Xd, atol=1e-6)
        np.testing.assert_allclose(Ub, Ud, atol=1e-5)


def test_solution_is_a_minimum() -> None:
    """Random dynamically feasible perturbations never lower the penalised cost."""
    fs = straight_walk(PAPER_STEPS, 0.205, "right")
    ph = make_phases(fs, 0.5, 0.05, 1.0, 1.0)
    tr = solve_com_zmp(fs, ph, SOLE, PARAMS, H)
    prob = cz._build_problem(fs, ph, tr.bounds, tr.T, PARAMS)
    X = np.concatenate([tr.x[:, [0, 1, 3, 4, 6, 7, 9, 10]]], 1)
    U = tr.u[:, [0, 1, 3, 4]]
    c0 = lq.cost(prob, X, U)
    assert c0 == pytest.approx(tr.cost, rel=1e-12)
    rng = np.random.default_rng(11)
    for scale in (1e-6, 1e-4, 1e-2):
        for _ in range(10):
            dU = rng.normal(size=U.shape) * scale
            dX = np.zeros_like(X)
            for k in range(prob.n_phases):  # keep x_{k+1} = A x_k + B u_k
                dX[k + 1] = prob.A[k] @ dX[k] + prob.B[k] @ dU[k]
            assert lq.cost(prob, X + dX, U + dU) >= c0 * (1 - 1e-12)


def test_fifty_step_walk_structured_solve() -> None:
    """A 50-step walk (where condensing would be hopeless, NOTES.md) still meets the physics."""
    steps = [0.3] + [0.5] * 48 + [0.0]
    fs = straight_walk(steps, 0.2, "left")
    tr = _solve(fs, 0.1)
    assert tr.converged and len(tr.phases) == 2 * len(fs) - 1
    A, B, c = transition(tr.phases, tr.T)
    pred = np.einsum("kij,kj->ki", A, tr.x[:-1]) + np.einsum("kij,kj->ki", B, tr.u) + c
    np.testing.assert_allclose(tr.x[1:], pred, atol=1e-8)
    sf = tr.evaluate(tr.duration)
    np.testing.assert_allclose(sf.com[:2], [fs[-1].x, 0.0], atol=1e-3)
    np.testing.assert_allclose(sf.com_vel, 0.0, atol=1e-3)
    _assert_loaded_zmp_in_x_range(tr, _grid(tr, 50001))


def _random_walk(seed: int):
    """Random turning walk: 1-11 steps of 0-0.8 m, heading changes up to 0.3 rad per step."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    first = str(rng.choice(["right", "left"]))
    spacing = rng.uniform(0.15, 0.3)

    def place(foot: str, c: np.ndarray, th: float) -> Footstep:
        side = -1.0 if foot == "right" else 1.0
        return Footstep(
            foot,
            float(c[0] - side * spacing / 2 * math.sin(th)),
            float(c[1] + side * spacing / 2 * math.cos(th)),
            float(th),
        )

    th = rng.uniform(-np.pi, np.pi)
    c = rng.uniform(-1.0, 1.0, size=2)
    fs = [place(first, c, th), place("left" if first == "right" else "right", c, th)]
    for j in range(n):
        last = j == n - 1
        th += 0.0 if last else rng.uniform(-0.3, 0.3)
        c = c + (0.0 if last else rng.uniform(0.0, 0.4)) * np.array([math.cos(th), math.sin(th)])
        fs.append(place("right" if fs[-1].foot == "left" else "left", c, th))
    timing = rng.uniform([0.3, 0.02, 0.5, 0.5], [0.8, 0.4, 2.0, 2.0])
    return tuple(fs), make_phases(fs, *timing), rng.uniform(0.6, 1.1)


@pytest.mark.parametrize("seed", range(6))
def test_random_walks(seed: int) -> None:
    """Random footsteps (with yaw), timings and heights: the same physical checks."""
    fs, ph, h = _random_walk(seed)
    tr = solve_com_zmp(fs, ph, SOLE, PARAMS, h)
    assert tr.converged
    A, B, c = transition(ph, tr.T)
    pred = np.einsum("kij,kj->ki", A, tr.x[:-1]) + np.einsum("kij,kj->ki", B, tr.u) + c
    np.testing.assert_allclose(tr.x[1:], pred, atol=1e-9)
    sf = tr.evaluate(tr.duration)
    np.testing.assert_allclose(
        sf.com[:2], [(fs[-1].x + fs[-2].x) / 2, (fs[-1].y + fs[-2].y) / 2], atol=1e-3
    )
    np.testing.assert_allclose(sf.com_vel, 0.0, atol=1e-3)
    for loc, _f in _assert_loaded_zmp_in_x_range(tr, _grid(tr, 5001)):
        assert np.all(np.abs(loc[:, 1]) <= SOLE.width / 2 - PARAMS.zmp_margin_y + PENALTY_TOL)
    if len(ph) < 30:
        d = solve_com_zmp(fs, ph, SOLE, PARAMS, h, "dense")
        np.testing.assert_allclose(tr.x, d.x, atol=1e-7)


def test_bad_input() -> None:
    fs = straight_walk([0.3, 0.0], 0.2, "right")
    ph = make_phases(fs, 0.5, 0.1, 1.0, 1.0)
    with pytest.raises(PlannerError, match="solver"):
        solve_com_zmp(fs, ph, SOLE, PARAMS, H, "qr")
    with pytest.raises(PlannerError, match="com_height"):
        solve_com_zmp(fs, ph, SOLE, PARAMS, -1.0)
    with pytest.raises(PlannerError, match="phases"):
        solve_com_zmp(fs, ph[:-2], SOLE, PARAMS, H)
