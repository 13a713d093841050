"""Multibody dynamics filter of the plan's CoM (our addition to the paper's Section 4).

The planner's CoM and ZMP obey the LIPM, eq. (1): c'' = omega^2 (c - p), with the whole
robot lumped at its CoM and no centroidal angular momentum. The whole-body motion that the IK
makes of the plan does not: at long, fast steps the swinging leg carries a pitch angular
momentum of about 20 kg m^2/s (TALOS, 0.7 m steps), and the ZMP of that motion,

    p_x = c_x - (c_z - p_z) c''_x / (c''_z + g) - L'_y / (m (c''_z + g))
    p_y = c_y - (c_z - p_z) c''_y / (c''_z + g) + L'_x / (m (c''_z + g))

(c: CoM, L: centroidal angular momentum, from ``pinocchio.computeCentroidalMomentum``),
departs from the plan's ZMP by about 0.1 m RMS. The controller then has to choose between the
planned wrenches and the planned motion, and the measured ZMP tracks neither.

The filter replays the plan through the IK kinematically (no dynamics, as the IK does in the
loop), measures that multibody ZMP error e(t) = p_mb(t) - p_ref(t), and moves the CoM by the
LIPM response dc that cancels it to first order: dc - dc'' / omega^2 = -e, the bounded
solution of which is the two-sided convolution

    dc(t) = -(omega / 2) * integral exp(-omega |t - s|) e(s) ds.

Iterating (replay with the corrected CoM, re-measure, add) converges in a few passes where the
plan is within the robot's reach; where it is not (steps of 0.7-0.8 m at TALOS's CoM 0.86 m,
``control.leg_reach``) the IK's replay is no longer smooth in the plan and the passes can
diverge. A filter whose last replay errs more than the uncorrected plan's has diverged: it
returns the pass of the smallest error instead (the uncorrected plan when that is the first).
Only the
horizontal CoM changes; the ZMP, the per-foot ZMPs and weights and the feet stay as planned,
so the ZMP that the controller tracks is still the planner's. This is the dynamics-filter idea
of Kajita et al. / Takenaka et al., in the offline form the continuous-time plan allows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.ndimage import uniform_filter1d
from scipy.signal import lfilter

from control.ik import WholeBodyIk
from control.wrench import GRAVITY
from planner.plan import ComOffset, Plan


@dataclass(frozen=True)
class DynamicsFilterParams:
    """Settings of :func:`filter_plan`.

    Attributes:
        iterations: replay-and-correct passes (0: no filter).
        smooth_s: width of the moving average applied to the multibody ZMP error before the
            correction (s): removes the 1 ms spikes of the IK's velocity-limit clipping.
        ik_converge_iterations: IK iterations on the first sample before the replay.
    """

    iterations: int = 3
    smooth_s: float = 0.02
    ik_converge_iterations: int = 300


def multibody_zmp(
    com: np.ndarray,
    com_acc: np.ndarray,
    ang_mom_rate: np.ndarray,
    mass: float,
    ground_z: np.ndarray | float = 0.0,
) -> np.ndarray:
    """(..., 2) ZMP on the plane z = ``ground_z`` of a whole-body motion (formula above).

    Args:
        com: (..., 3) CoM position (m).
        com_acc: (..., 3) CoM acceleration (m/s^2).
        ang_mom_rate: (..., 3) rate of the centroidal angular momentum L' (N m).
        mass: total mass (kg).
        ground_z: height of the plane (m), scalar or (...,).
    """
    com, com_acc, ld = (np.asarray(a, dtype=float) for a in (com, com_acc, ang_mom_rate))
    fz = mass * (com_acc[..., 2] - GRAVITY[2])
    h = com[..., 2] - ground_z
    out = np.empty(com.shape[:-1] + (2,))
    out[..., 0] = com[..., 0] - h * mass * com_acc[..., 0] / fz - ld[..., 1] / fz
    out[..., 1] = com[..., 1] - h * mass * com_acc[..., 1] / fz + ld[..., 0] / fz
    return out


def lipm_offset(e: np.ndarray, omega: float, dt: float) -> np.ndarray:
    """(N, k) bounded solution x of x - x'' / omega^2 = e on a uniform grid (e = 0 outside).

    Discrete two-sided convolution with (omega / 2) exp(-omega |t|): one causal and one
    anti-causal first-order recursion (``scipy.signal.lfilter``), O(N).

    Args:
        e: (N, k) right-hand side sampled every ``dt`` (s).
        omega: LIPM natural frequency sqrt(g / h) (1/s).
    """
    e = np.asarray(e, dtype=float)
    a = float(np.exp(-omega * dt))
    fwd = lfilter([1.0], [1.0, -a], e, axis=0)  # sum_{j <= k} a^(k-j) e_j
    bwd = lfilter([1.0], [1.0, -a], e[::-1], axis=0)[::-1]  # sum_{j >= k} a^(j-k) e_j
    # the j = k term is in both sums; the kernel's discrete weight is (1 - a) / (1 + a)
    # per unit sum so that a constant e gives x = e exactly
    scale = (1.0 - a) / (1.0 + a)
    return scale * (fwd + bwd - e)


@dataclass(frozen=True)
class ReplayResult:
    """The IK's kinematic replay of a plan on a grid of N ticks.

    Attributes:
        t: (N,) times (s).
        com: (N, 3) CoM of the IK's configuration (m).
        zmp_ref: (N, 3) the plan's ZMP (m).
        zmp_mb: (N, 2) multibody ZMP of the replayed motion (m, :func:`multibody_zmp`).
        q: (N, nq) IK configurations; v: (N, nv) IK velocities.
    """

    t: np.ndarray
    com: np.ndarray
    zmp_ref: np.ndarray
    zmp_mb: np.ndarray
    q: np.ndarray
    v: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """(N, 2) multibody ZMP minus the plan's ZMP (m)."""
        return self.zmp_mb - self.zmp_ref[:, :2]


def replay(ik: WholeBodyIk, plan: Plan, dt: float, converge_iterations: int = 300) -> ReplayResult:
    """Run ``ik`` on ``plan`` every ``dt`` from 0 to the end (kinematics only).

    The centroidal momentum h_g(q_k, v_k) of each tick is differentiated by central
    differences (``numpy.gradient``) into c'' and L'."""
    model = ik.model
    data = model.createData()
    mass = float(pin.computeTotalMass(model))
    n = int(round(plan.duration / dt)) + 1
    qs = np.empty((n, model.nq))
    vs = np.empty((n, model.nv))
    com = np.empty((n, 3))
    lin = np.empty((n, 3))
    ang = np.empty((n, 3))
    zmp = np.empty((n, 3))
    ik.reset(ik.q)
    ik.converge(plan.sample(0.0), converge_iterations)
    for k in range(n):
        s = plan.sample(k * dt)
        q, v, _ = ik.step(s)
        pin.computeCentroidalMomentum(model, data, q, v)
        qs[k], vs[k] = q, v
        com[k] = data.com[0]
        lin[k] = data.hg.linear
        ang[k] = data.hg.angular
        zmp[k] = s.zmp
    com_acc = np.asarray(np.gradient(lin / mass, dt, axis=0))
    ang_rate = np.asarray(np.gradient(ang, dt, axis=0))
    zmp_mb = multibody_zmp(com, com_acc, ang_rate, mass, zmp[:, 2])
    return ReplayResult(np.arange(n) * dt, com, zmp, zmp_mb, qs, vs)


def filter_plan(
    plan: Plan,
    make_ik: Callable[[], WholeBodyIk],
    params: DynamicsFilterParams | None = None,
    dt: float = 1e-3,
) -> tuple[Plan, list[float]]:
    """The plan with its CoM corrected so that the IK's whole-body motion has the plan's ZMP.

    Args:
        plan: the planner's ``Plan``.
        make_ik: callable returning a fresh ``WholeBodyIk`` with the loop's IK settings
            (e.g. ``controller.ik.fresh``).
        params: iterations and smoothing.
        dt: grid step (s), the control period.

    Returns:
        (the plan with a ``planner.plan.ComOffset``, or ``plan`` itself when
        ``params.iterations`` is 0; list of the smoothed multibody ZMP error RMS (m) of each
        replay: before any correction first, after the last correction last). When the last
        error exceeds the first (the passes diverged), the plan returned is the one of the
        smallest error.
    """
    p = params or DynamicsFilterParams()
    rms: list[float] = []
    if p.iterations <= 0:
        return plan, rms
    s0 = plan.sample(0.0)
    omega = float(np.sqrt(-GRAVITY[2] / (s0.com[2] - s0.zmp[2])))
    n = int(round(plan.duration / dt)) + 1
    dc = np.zeros((n, 3))
    if plan.com_offset is not None:  # kept (control.reach_height); the passes add to it
        dc[:] = plan.com_offset.at(np.arange(n) * dt)[0]
    width = max(int(round(p.smooth_s / dt)), 1)
    current = plan
    passes = []
    for it in range(p.iterations + 1):
        res = replay(make_ik(), current, dt, p.ik_converge_iterations)
        e = uniform_filter1d(res.error, width, axis=0, mode="nearest")
        rms.append(float(np.sqrt(np.mean(np.sum(e**2, axis=1)))))
        passes.append(current)
        if it == p.iterations:
            break
        dc[:, :2] -= lipm_offset(e, omega, dt)
        dc_vel = np.asarray(np.gradient(dc, dt, axis=0))
        dc_acc = np.asarray(np.gradient(dc_vel, dt, axis=0))
        current = plan.with_com_offset(ComOffset(dt, dc.copy(), dc_vel, dc_acc))
    if rms[-1] > rms[0]:  # diverged: the pass of the smallest error
        current = passes[int(np.argmin(rms))]
    return current, rms
