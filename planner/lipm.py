"""Closed-form LIPM with per-foot ZMPs and weight ratios, eqs. (1)-(10).

On level ground with the CoM height fixed to h, eq. (1) is
``p_com'' = (p_com - p_zmp) / T^2 - g`` with ``T = sqrt(h / g)``, CoM z = h and ZMP z = 0.
Within phase k each foot's ZMP moves at constant velocity (eq. (2)) and the weights change
linearly (eq. (4)), so the ZMP is quadratic in time (eq. (5)) and the CoM has the closed form
of eq. (6) (restored in NOTES.md).

State (eq. (7)): ``x = [p_com, v_com, p_zmp_r, p_zmp_l]`` in R^12 (each a 3-vector, world
frame), input ``u = [v_zmp_r, v_zmp_l]`` in R^6. The transition of eqs. (8)-(10) is linear:
``x_{k+1} = A_k x_k + B_k u_k + c_k`` with ``A_k = kron(A~_k, I_3)``, ``B_k = kron(B~_k, I_3)``
(every axis has the same 4-state dynamics) and ``c_k`` the gravity term, nonzero on z only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planner.phases import Phase

G = 9.81
"""Gravity (m/s^2)."""

GRAVITY = np.array([0.0, 0.0, G])
"""The vector g of eq. (1) (m/s^2)."""


def time_constant(com_height: float) -> float:
    """T = sqrt(h / g) (s) of eq. (1) for CoM height h (m)."""
    return math.sqrt(com_height / G)


def phase_arrays(phases: Sequence[Phase]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-phase ``tau`` (N,), ``w_start`` (N, 2) and ``w_end`` (N, 2) ([w_r, w_l])."""
    tau = np.array([p.duration for p in phases], dtype=float)
    w0 = np.array([[p.w_r_start, p.w_l_start] for p in phases], dtype=float)
    w1 = np.array([[p.w_r_end, p.w_l_end] for p in phases], dtype=float)
    return tau, w0, w1


def axis_matrices(
    tau: np.ndarray, w_start: np.ndarray, w_end: np.ndarray, T: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis transition ``[p_com, v_com, p_r, p_l]_{k+1} = A~ [..]_k + B~ [v_r, v_l]_k``.

    Eqs. (5), (8), (9), (10) for one axis without gravity.

    Args:
        tau: (N,) phase durations (s).
        w_start, w_end: (N, 2) weights [w_r, w_l] at the start and end of each phase.
        T: LIPM time constant (s).

    Returns:
        ``A~`` (N, 4, 4) and ``B~`` (N, 4, 2).
    """
    tau = np.asarray(tau, dtype=float)
    N = tau.shape[0]
    C = np.cosh(tau / T)
    S = np.sinh(tau / T)
    dw = (w_end - w_start) / tau[:, None]  # (N, 2): (w_i,k+1 - w_i,k) / tau_k
    w0 = w_start
    # eq. (5): p_zmp = sum_i w_i p_i; v_zmp = sum_i (w_i v_i + dw_i p_i); a_zmp = sum_i 2 dw_i v_i.
    # eq. (8): p_com' = C p_com + T S v_com + (1 - C) p_zmp + (tau - T S) v_zmp
    #                   + (tau^2 / 2 + T^2 (1 - C)) a_zmp
    # eq. (9): v_com' = S / T p_com + C v_com - S / T p_zmp + (1 - C) v_zmp + (tau - T S) a_zmp
    k_p = 1.0 - C  # coefficient of p_zmp in p_com'
    k_v = tau - T * S  # of v_zmp in p_com' (and of a_zmp in v_com')
    k_a = 0.5 * tau**2 + T**2 * (1.0 - C)  # of a_zmp in p_com'
    A = np.zeros((N, 4, 4))
    B = np.zeros((N, 4, 2))
    A[:, 0, 0] = C
    A[:, 0, 1] = T * S
    A[:, 1, 0] = S / T
    A[:, 1, 1] = C
    A[:, 0, 2:] = w0 * k_p[:, None] + dw * k_v[:, None]
    A[:, 1, 2:] = -w0 * (S / T)[:, None] + dw * k_p[:, None]
    B[:, 0, :] = w0 * k_v[:, None] + 2.0 * dw * k_a[:, None]
    B[:, 1, :] = w0 * k_p[:, None] + 2.0 * dw * k_v[:, None]
    # eq. (10): p_zmp,i,k+1 = p_zmp,i,k + v_zmp,i,k tau_k
    A[:, 2, 2] = 1.0
    A[:, 3, 3] = 1.0
    B[:, 2, 0] = tau
    B[:, 3, 1] = tau
    return A, B


def transition(phases: Sequence[Phase], T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact transition of eqs. (8)-(10) over every phase, in the 12/6-dimensional form of eq. (7).

    Returns:
        ``A`` (N, 12, 12), ``B`` (N, 12, 6), ``c`` (N, 12) with
        ``x_{k+1} = A[k] x_k + B[k] u_k + c[k]``.
    """
    tau, w0, w1 = phase_arrays(phases)
    At, Bt = axis_matrices(tau, w0, w1, T)
    eye = np.eye(3)
    N = tau.shape[0]
    A = np.einsum("kij,ab->kiajb", At, eye).reshape(N, 12, 12)
    B = np.einsum("kij,ab->kiajb", Bt, eye).reshape(N, 12, 6)
    # Gravity in eqs. (8), (9): the particular solution carries (a_zmp + g) T^2.
    c = np.zeros((N, 12))
    c[:, 2] = G * T**2 * (1.0 - np.cosh(tau / T))
    c[:, 5] = -G * T * np.sinh(tau / T)
    return A, B, c


@dataclass(frozen=True)
class LipmSample:
    """LIPM quantities at sample times (world frame).

    Attributes:
        com, com_vel, com_acc: (..., 3) CoM position (m), velocity (m/s), acceleration (m/s^2).
        zmp: (..., 3) overall ZMP, eq. (5).
        zmp_r, zmp_l: (..., 3) per-foot ZMPs, eq. (2).
        w_r, w_l: (...) weight ratios, eq. (4).
    """

    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    zmp_r: np.ndarray
    zmp_l: np.ndarray
    w_r: np.ndarray
    w_l: np.ndarray


def evaluate(
    x_k: ArrayLike,
    u_k: ArrayLike,
    w_start: ArrayLike,
    w_end: ArrayLike,
    tau: ArrayLike,
    s: ArrayLike,
    T: float,
) -> LipmSample:
    """Closed-form state at time ``s`` into a phase, eqs. (2)-(6) and (1).

    Args:
        x_k: (..., 12) state at the start of the phase.
        u_k: (..., 6) input of the phase.
        w_start, w_end: (..., 2) weights [w_r, w_l] at the start and end of the phase.
        tau: (...) phase duration (s).
        s: (...) time since the start of the phase (s), normally in [0, tau].
        T: LIPM time constant (s).
    """
    x_k = np.asarray(x_k, dtype=float)
    u_k = np.asarray(u_k, dtype=float)
    w0 = np.asarray(w_start, dtype=float)
    w1 = np.asarray(w_end, dtype=float)
    tau = np.asarray(tau, dtype=float)
    s = np.asarray(s, dtype=float)
    pc, vc = x_k[..., 0:3], x_k[..., 3:6]
    pr, pl = x_k[..., 6:9], x_k[..., 9:12]
    vr, vl = u_k[..., 0:3], u_k[..., 3:6]
    dw = (w1 - w0) / tau[..., None]
    wr0, wl0 = w0[..., 0:1], w0[..., 1:2]
    dwr, dwl = dw[..., 0:1], dw[..., 1:2]
    # eq. (5)
    p_z = wr0 * pr + wl0 * pl
    v_z = wr0 * vr + wl0 * vl + dwr * pr + dwl * pl
    a_z = 2.0 * (dwr * vr + dwl * vl)
    t = s[..., None]
    zmp = p_z + v_z * t + 0.5 * a_z * t**2
    # eq. (6) with gravity: particular solution zmp(t) + (a_zmp + g) T^2
    part0 = p_z + (a_z + GRAVITY) * T**2
    ch, sh = np.cosh(t / T), np.sinh(t / T)
    com = zmp + (a_z + GRAVITY) * T**2 + (pc - part0) * ch + T * (vc - v_z) * sh
    com_vel = v_z + a_z * t + (pc - part0) * sh / T + (vc - v_z) * ch
    com_acc = (com - zmp) / T**2 - GRAVITY  # eq. (1)
    # eq. (4), clipped so that rounding in s cannot leave [0, 1]
    frac = np.clip(s / tau, 0.0, 1.0)
    w_r = np.clip((1.0 - frac) * w0[..., 0] + frac * w1[..., 0], 0.0, 1.0)
    w_l = 1.0 - w_r
    return LipmSample(com, com_vel, com_acc, zmp, pr + vr * t, pl + vl * t, w_r, w_l)
