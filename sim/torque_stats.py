"""Torque figures of a run per joint group: saturation, peak demand, high-frequency share.

Summary fields (each a table ``{"legs": ..., "torso": ..., "arms": ...}``; the legs include
the ankles, the arms the grippers), over the ticks from ``SKIP_S`` on (the standing start
excluded):

- ``torque_saturation_pct``: share of ticks (%) in which some joint of the group applies its
  motor limit (the ID QP's torque bound at the limit, or the PD drive's clip).
- ``torque_clip_pct``: share of ticks (%) in which the PD drive's clip acts on some joint of
  the group: the ID QP's torque plus the PD feedback exceeds the limit.
- ``torque_demand_peak``: the largest |tau_des| / limit over the group's joints and ticks,
  tau_des the ID QP's torque (before the PD feedback).
- ``torque_hf_share``: the share of the applied torques' variance above ``HF_CUT_HZ``: per
  joint the power spectrum of its mean-removed torque (numpy FFT of the whole record), the
  group's power above the cut over its total, pooled over its joints (Parseval: the total is
  the variance times the record length).

and, not per group, ``ik_bounded_pct``: the share of ticks (%) in which the IK's joint bounds
changed the velocity it commands (``control.ik.WholeBodyIk.bounded``): where a plan asks a
joint for more than its limits, and where most of the high-frequency torque comes from
(``benchmarks/torque_hf.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: the groups reported, and the description's joint groups each pools
GROUPS: dict[str, tuple[str, ...]] = {
    "legs": ("legs",),
    "torso": ("torso",),
    "arms": ("arms", "grippers"),
}
#: start of the evaluated ticks (s): the standing start settles in the first half second
SKIP_S = 0.5
#: frequency above which a torque's variance counts as high-frequency (Hz)
HF_CUT_HZ = 20.0


def group_columns(
    joint_groups: dict[str, tuple[str, ...]], joint_names: tuple[str, ...]
) -> dict[str, np.ndarray]:
    """Column indices (into per-joint arrays ordered as ``joint_names``) of each reported
    group, from a robot's ``joint_groups`` (``models.RobotDescription.joint_groups``); groups
    without joints are left out."""
    out = {}
    for name, parts in GROUPS.items():
        members = {j for p in parts for j in joint_groups.get(p, ())}
        cols = np.array([i for i, n in enumerate(joint_names) if n in members], dtype=int)
        if cols.size:
            out[name] = cols
    return out


def at_limit(tau: np.ndarray, limit: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """(n,) the rows of ``tau`` (n, n_joints) in which some joint of ``cols`` is at its
    ``limit`` (n_joints,) (within 1e-9 relative)."""
    return np.any(np.abs(tau[:, cols]) >= limit[cols] * (1.0 - 1e-9), axis=1)


def saturation_pct(tau: np.ndarray, limit: np.ndarray, cols: np.ndarray) -> float:
    """% of the rows of ``tau`` (n, n_joints) in which some joint of ``cols`` is at its
    ``limit`` (n_joints,) (:func:`at_limit`)."""
    if tau.shape[0] == 0:
        return 0.0
    return float(100.0 * np.mean(at_limit(tau, limit, cols)))


def clip_pct(tau_des: np.ndarray, tau_pd: np.ndarray, limit: np.ndarray, cols: np.ndarray) -> float:
    """% of the rows in which some joint of ``cols`` has |tau_des + tau_pd| above its
    ``limit`` (n_joints,) (1e-9 relative): where the drive's clip changes the torque;
    ``tau_des``, ``tau_pd`` (n, n_joints)."""
    if tau_des.shape[0] == 0:
        return 0.0
    over = np.abs(tau_des[:, cols] + tau_pd[:, cols]) > limit[cols] * (1.0 + 1e-9)
    return float(100.0 * np.mean(np.any(over, axis=1)))


def demand_peak(tau_des: np.ndarray, limit: np.ndarray, cols: np.ndarray) -> float:
    """max |tau_des| / limit over the rows of ``tau_des`` (n, n_joints) and the joints
    ``cols``."""
    if tau_des.shape[0] == 0:
        return 0.0
    return float(np.max(np.abs(tau_des[:, cols]) / limit[cols]))


def hf_share(tau: np.ndarray, dt: float, cols: np.ndarray, cut_hz: float = HF_CUT_HZ) -> float:
    """Share (0..1) of the variance of the torques ``tau[:, cols]`` (n, n_joints; period
    ``dt`` s) at frequencies above ``cut_hz``, pooled over the joints; 0 for constant
    torques."""
    return band_share(tau, dt, cols, cut_hz, np.inf)


def band_share(tau: np.ndarray, dt: float, cols: np.ndarray, lo_hz: float, hi_hz: float) -> float:
    """Share (0..1) of the variance of the torques ``tau[:, cols]`` (n, n_joints; period
    ``dt`` s) at frequencies above ``lo_hz`` up to ``hi_hz``, pooled over the joints (numpy
    FFT of the whole record; Parseval: the total is the variance times the record length);
    0 for constant torques."""
    x = tau[:, cols]
    if x.shape[0] < 2:
        return 0.0
    x = x - x.mean(axis=0)
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    f = np.fft.rfftfreq(x.shape[0], dt)
    # one-sided spectrum: the bins other than 0 and Nyquist stand for two
    weight = np.full(f.shape, 2.0)
    weight[0] = 1.0
    if x.shape[0] % 2 == 0:
        weight[-1] = 1.0
    total = float(np.sum(weight[:, None] * power))
    if total <= 0.0:
        return 0.0
    return float(np.sum((weight[:, None] * power)[(f > lo_hz) & (f <= hi_hz)]) / total)


def highpass(x: np.ndarray, dt: float, cut_hz: float = HF_CUT_HZ) -> np.ndarray:
    """(n, m) the part of each column of ``x`` (n, m; period ``dt`` s), mean removed, above
    ``cut_hz``: numpy's FFT of the whole record with the bins at or below the cut zeroed.
    Its energy over that of the mean-removed ``x`` is :func:`hf_share` (Parseval)."""
    x = x - x.mean(axis=0)
    spectrum = np.fft.rfft(x, axis=0)
    spectrum[np.fft.rfftfreq(x.shape[0], dt) <= cut_hz] = 0.0
    return np.fft.irfft(spectrum, n=x.shape[0], axis=0)


def hf_energy_share(
    tau: np.ndarray, dt: float, cols: np.ndarray, ticks: np.ndarray, cut_hz: float = HF_CUT_HZ
) -> float:
    """Share (0..1) of the energy of the torques ``tau[:, cols]`` above ``cut_hz``
    (:func:`highpass`, summed over the joints) that falls in the rows where ``ticks`` (n,)
    is True: where in time the high-frequency torque is; 0 when there is none."""
    energy = np.sum(highpass(tau[:, cols], dt, cut_hz) ** 2, axis=1)
    total = float(energy.sum())
    return float(energy[ticks].sum() / total) if total > 0.0 else 0.0


@dataclass
class TorqueTrace:
    """Per-tick joint torques of a run (preallocated, filled by the run loop): ``tau_des``
    (the ID QP's), ``tau_applied`` (what the motors applied) and ``tau_pd`` (the PD
    feedback added to ``tau_des`` before the clip), (n, n_joints) each; ``ik_bounded`` (n,)
    whether the IK's bounds acted."""

    tau_des: np.ndarray
    tau_applied: np.ndarray
    tau_pd: np.ndarray
    ik_bounded: np.ndarray

    @classmethod
    def allocate(cls, n: int, n_joints: int) -> TorqueTrace:
        return cls(
            np.zeros((n, n_joints)), np.zeros((n, n_joints)), np.zeros((n, n_joints)),
            np.zeros(n, dtype=bool),
        )  # fmt: skip

    def add(
        self,
        k: int,
        tau_des: np.ndarray,
        tau_applied: np.ndarray,
        tau_pd: np.ndarray,
        ik_bounded: bool = False,
    ) -> None:
        self.tau_des[k] = tau_des
        self.tau_applied[k] = tau_applied
        self.tau_pd[k] = tau_pd
        self.ik_bounded[k] = ik_bounded

    def summary(
        self, n: int, dt: float, limit: np.ndarray, columns: dict[str, np.ndarray]
    ) -> dict[str, Any]:
        """The summary fields (module docstring) of the first ``n`` ticks; ``limit``
        (n_joints,) the motor limits (N m), ``columns`` from :func:`group_columns`."""
        k0 = min(int(round(SKIP_S / dt)), n)
        des, app, pd = self.tau_des[k0:n], self.tau_applied[k0:n], self.tau_pd[k0:n]
        bounded = self.ik_bounded[k0:n]
        return {
            "torque_saturation_pct": {g: saturation_pct(app, limit, c) for g, c in columns.items()},
            "torque_demand_peak": {g: demand_peak(des, limit, c) for g, c in columns.items()},
            "torque_hf_share": {g: hf_share(app, dt, c) for g, c in columns.items()},
            "torque_clip_pct": {g: clip_pct(des, pd, limit, c) for g, c in columns.items()},
            "ik_bounded_pct": float(100.0 * bounded.mean()) if bounded.size else 0.0,
        }
