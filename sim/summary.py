"""Run summary: walking speed and tracking metrics (fields as in docs/architecture.md).

Definitions:

- ``duration_s``: the simulated time. A completed run simulates the plan and then
  ``RunOptions.settle_s`` (0.5 s) more, standing on the plan's last sample so that the robot
  comes to rest: its ``duration_s`` is the plan's duration + settle_s + one tick.
- The walking direction: the direction in which the midpoint of the two REFERENCE feet moves,
  averaged over one stride (two step periods of ssp + dsp; the record is extended by its end
  values), so it follows a walk that turns. A body's distance walked sums each tick's
  displacement projected on that direction (:func:`walked_distance`): the lateral sway does
  not count, and on a straight walk along x it is the x displacement while the feet walk.
- ``distance_m``: the base's distance walked from the start to the end.
- ``mean_speed_kmh``: the base's distance walked from the first lift-off to the last
  touch-down of the PLAN (reference contacts), over that time (up to the fall if the robot
  fell).
- ``peak_speed_kmh``: the highest CoM speed along the walk averaged over one step period T:
  max over t of (s(t + T) - s(t)) / T, s the measured CoM's distance walked; after a fall
  only windows that end at least one step period before the fall count.
- ZMP tracking (``zmp_rms_mm``, ``zmp_peak_mm``): a foot is a SUPPORT foot at a tick when its
  reference contact is on, its reference weight is at least ``SUPPORT_WEIGHT`` and it is
  measured in contact; the error is the x-y distance between its measured ZMP expressed in
  the MEASURED (actual) sole frame and its reference ZMP expressed in the REFERENCE sole
  frame (mm): the ZMP "in the local coordinate of the support foot" of the paper's Fig. 11,
  so a foot that landed off its planned foothold is not counted as ZMP error. ``all`` pools
  both feet. ``zmp_world_rms_mm``: same ticks, the horizontal distance between measured and
  reference ZMP in world coordinates (includes the foot placement error).
- Weight tracking: |w_r,meas - w_r,ref| over all ticks (w_l = 1 - w_r whenever a foot is
  loaded, so one foot suffices).
"""

from __future__ import annotations

import math
import types
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from sim.log.mcap_log import RunLog

#: Reference weight from which a foot in contact counts as a support foot for ZMP tracking.
SUPPORT_WEIGHT = 0.25
KMH_PER_MPS = 3.6


class ReferenceTick(Protocol):
    """What :meth:`RunTrace.add` reads of a tick's reference (a ``planner.plan.PlanSample``)."""

    @property
    def contact_r(self) -> bool: ...
    @property
    def contact_l(self) -> bool: ...
    @property
    def w_r(self) -> float: ...
    @property
    def w_l(self) -> float: ...
    @property
    def foot_r_pos(self) -> np.ndarray: ...
    @property
    def foot_l_pos(self) -> np.ndarray: ...


#: A point (3,): a tuple of floats or an array.
Point = Sequence[float] | np.ndarray


@dataclass
class RunTrace:
    """Per-tick arrays that the summary needs (preallocated, filled by the run loop)."""

    t: np.ndarray
    base: np.ndarray  # (n, 3)
    com: np.ndarray  # (n, 3)
    feet_mid: np.ndarray  # (n, 2) midpoint of the reference sole frames, x-y
    contact_ref: np.ndarray  # (n, 2) bool, right, left
    w_ref: np.ndarray  # (n, 2)
    w_meas: np.ndarray  # (n, 2)
    contact_meas: np.ndarray  # (n, 2) bool
    zmp_err_mm: np.ndarray  # (n, 2) horizontal error in the foot frame, NaN if not support
    zmp_world_err_mm: np.ndarray  # (n, 2) horizontal error in world coordinates, same ticks
    qp_failed: np.ndarray  # (n,) bool

    @classmethod
    def allocate(cls, n: int) -> RunTrace:
        return cls(
            t=np.zeros(n),
            base=np.zeros((n, 3)),
            com=np.zeros((n, 3)),
            feet_mid=np.zeros((n, 2)),
            contact_ref=np.zeros((n, 2), bool),
            w_ref=np.zeros((n, 2)),
            w_meas=np.zeros((n, 2)),
            contact_meas=np.zeros((n, 2), bool),
            zmp_err_mm=np.full((n, 2), np.nan),
            zmp_world_err_mm=np.full((n, 2), np.nan),
            qp_failed=np.zeros(n, bool),
        )

    def add(
        self,
        k: int,
        t: float,
        s: ReferenceTick,
        base: np.ndarray,
        com: np.ndarray,
        zr_f: Point,
        zl_f: Point,
        zr_ref: Point,
        zl_ref: Point,
        w_r: float,
        w_l: float,
        c_r: bool,
        c_l: bool,
        qp_failed: bool,
        world: tuple[Point, Point, Point, Point] | None = None,
    ) -> None:
        """Store tick k (foot-frame ZMPs (3,) measured and reference; ``world``: optional
        world-frame ZMPs (3,) (right measured, left measured, right reference, left
        reference))."""
        self.t[k] = t
        self.base[k] = base
        self.com[k] = com
        fr, fl = s.foot_r_pos, s.foot_l_pos
        self.feet_mid[k, 0], self.feet_mid[k, 1] = 0.5 * (fr[0] + fl[0]), 0.5 * (fr[1] + fl[1])
        cr_ref, cl_ref, wr_ref, wl_ref = s.contact_r, s.contact_l, s.w_r, s.w_l
        cref, wref, wmeas, cmeas = self.contact_ref, self.w_ref, self.w_meas, self.contact_meas
        cref[k, 0], cref[k, 1] = cr_ref, cl_ref
        wref[k, 0], wref[k, 1] = wr_ref, wl_ref
        wmeas[k, 0], wmeas[k, 1] = w_r, w_l
        cmeas[k, 0], cmeas[k, 1] = c_r, c_l
        err, werr = self.zmp_err_mm, self.zmp_world_err_mm
        if cr_ref and c_r and wr_ref >= SUPPORT_WEIGHT:
            err[k, 0] = 1e3 * math.hypot(zr_f[0] - zr_ref[0], zr_f[1] - zr_ref[1])
            if world is not None:
                werr[k, 0] = 1e3 * math.hypot(world[0][0] - world[2][0], world[0][1] - world[2][1])
        else:
            err[k, 0] = werr[k, 0] = np.nan
        if cl_ref and c_l and wl_ref >= SUPPORT_WEIGHT:
            err[k, 1] = 1e3 * math.hypot(zl_f[0] - zl_ref[0], zl_f[1] - zl_ref[1])
            if world is not None:
                werr[k, 1] = 1e3 * math.hypot(world[1][0] - world[3][0], world[1][1] - world[3][1])
        else:
            err[k, 1] = werr[k, 1] = np.nan
        self.qp_failed[k] = qp_failed


def _rms(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else None


def _peak(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.max(np.abs(x))) if x.size else None


def walking_window(contact_ref: np.ndarray) -> tuple[int | None, int | None]:
    """(first lift-off tick, last touch-down tick) of the reference contacts (n, 2)."""
    both = contact_ref.all(axis=1)
    off = np.flatnonzero(~both)
    if off.size == 0:
        return None, None
    first = int(off[0])
    last = int(off[-1]) + 1
    return first, min(last, contact_ref.shape[0] - 1)


def walked_path(xy: np.ndarray, window: int) -> np.ndarray:
    """The horizontal positions ``xy`` (n, 2) averaged over ``window`` samples centred on each
    sample, the record extended by its first and last values (n, 2)."""
    if window < 2 or xy.shape[0] < 2:
        return xy.copy()
    half = window // 2
    padded = np.concatenate([np.repeat(xy[:1], half, 0), xy, np.repeat(xy[-1:], half, 0)])
    c = np.concatenate([np.zeros((1, 2)), np.cumsum(padded, axis=0)])
    w = 2 * half + 1
    return (c[w:] - c[:-w]) / w


def walk_direction(feet_mid: np.ndarray, window: int) -> np.ndarray:
    """The walking direction at each sample (n, 2), unit vectors: the direction in which the
    midpoint of the reference feet ``feet_mid`` (n, 2), averaged over ``window`` samples
    (:func:`walked_path`), moves; zero while it does not move (standing)."""
    tangent = (
        np.gradient(walked_path(feet_mid, window), axis=0)
        if feet_mid.shape[0] > 1
        else (np.zeros_like(feet_mid))
    )
    norm = np.hypot(tangent[:, 0], tangent[:, 1])
    return tangent / np.where(norm > 1e-12, norm, np.inf)[:, None]


def walked_distance(xy: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """How far each sample of ``xy`` (n, 2) has walked from the first (n,) m: the sum of the
    displacements between samples projected on the walking ``direction`` (n, 2) there
    (:func:`walk_direction`). The sway, across the walk, does not count; on a straight walk
    along x this is x - x[0] while the feet walk."""
    if xy.shape[0] < 2:
        return np.zeros(xy.shape[0])
    step = np.sum(np.diff(xy, axis=0) * 0.5 * (direction[1:] + direction[:-1]), axis=1)
    return np.concatenate([[0.0], np.cumsum(step)])


def peak_window_speed(
    t: np.ndarray, xy: np.ndarray, feet_mid: np.ndarray, step_period_s: float
) -> float:
    """The highest speed of ``xy`` (n, 2) along the walk averaged over one step period T
    (m/s): max over t of (s(t + T) - s(t)) / T, s its distance walked in the direction of the
    reference feet's midpoint ``feet_mid`` (n, 2); 0 when the record is shorter than T."""
    if t.size < 2 or step_period_s <= 0.0:
        return 0.0
    dt = float(t[1] - t[0])
    n = int(round(step_period_s / dt))
    if n < 1 or n >= xy.shape[0]:
        return 0.0
    s = walked_distance(xy, walk_direction(feet_mid, 2 * n))
    return float(np.max((s[n:] - s[:-n]) / (n * dt)))


def summarize(
    trace: RunTrace,
    n: int,
    dt: float,
    wall_s: float,
    *,
    ended: str,
    fell: bool,
    fall_time_s: float | None,
    fall_reason: str,
    qp_failures: int,
    step_period_s: float | None,
) -> dict[str, Any]:
    """Summary of the first ``n`` ticks of ``trace`` (the caller adds scenario, robot, qp
    back end and the longest step)."""
    n = max(int(n), 1)
    t = trace.t[:n]
    base = trace.base[:n]
    com = trace.com[:n]
    stride = int(round(2.0 * step_period_s / dt)) if step_period_s else 1
    direction = walk_direction(trace.feet_mid[:n], stride)
    walked = walked_distance(base[:, :2], direction)
    first, last = walking_window(trace.contact_ref[:n])
    if first is not None and last is not None and last > first:
        mean_speed = (walked[last] - walked[first]) / (t[last] - t[first])
    else:
        mean_speed = 0.0
    n_peak = n
    if fell and step_period_s:
        # a falling body speeds up: only windows that end one step period before the fall
        n_peak = max(int(n - round(step_period_s / dt)), 1)
    peak = peak_window_speed(
        t[:n_peak], com[:n_peak, :2], trace.feet_mid[:n_peak], step_period_s or 0.0
    )
    err = trace.zmp_err_mm[:n]
    werr_zmp = trace.zmp_world_err_mm[:n]
    werr = trace.w_meas[:n, 0] - trace.w_ref[:n, 0]
    return {
        "ended": ended,
        "fell": bool(fell),
        "fall_time_s": fall_time_s,
        "fall_reason": fall_reason,
        "duration_s": float(n * dt),
        "distance_m": float(walked[-1]),
        "mean_speed_kmh": float(KMH_PER_MPS * mean_speed),
        "peak_speed_kmh": float(KMH_PER_MPS * peak),
        "zmp_rms_mm": {"right": _rms(err[:, 0]), "left": _rms(err[:, 1]), "all": _rms(err.ravel())},
        "zmp_peak_mm": {
            "right": _peak(err[:, 0]),
            "left": _peak(err[:, 1]),
            "all": _peak(err.ravel()),
        },
        "zmp_world_rms_mm": {
            "right": _rms(werr_zmp[:, 0]),
            "left": _rms(werr_zmp[:, 1]),
            "all": _rms(werr_zmp.ravel()),
        },
        "weight_rms": _rms(werr),
        "weight_peak": _peak(werr),
        "qp_failures": int(qp_failures),
        "real_time_factor": float(n * dt / wall_s) if wall_s > 0 else None,
    }


def summary_from_log(log: RunLog, step_period_s: float | None = None) -> dict[str, Any]:
    """The run summary's measured fields recomputed from the ``/ts`` series (sim.summary)."""
    ts = log.ts
    n = len(ts["t"])
    trace = RunTrace.allocate(max(n, 1))
    for k in range(n):
        s = types.SimpleNamespace(
            contact_r=bool(ts["contact_r_ref"][k]), contact_l=bool(ts["contact_l_ref"][k]),
            w_r=float(ts["w_r_ref"][k]), w_l=float(ts["w_l_ref"][k]),
            foot_r_pos=ts["foot_r_pos_ref"][k], foot_l_pos=ts["foot_l_pos_ref"][k],
        )  # fmt: skip
        trace.add(
            k, ts["t"][k], s, ts["base_pos"][k], ts["com_meas"][k],
            ts["zmp_r_meas_foot"][k], ts["zmp_l_meas_foot"][k],
            ts["zmp_r_ref_foot"][k], ts["zmp_l_ref_foot"][k],
            ts["w_r_meas"][k], ts["w_l_meas"][k],
            bool(ts["contact_r_meas"][k]), bool(ts["contact_l_meas"][k]),
            ts["qp_status"][k] != "solved",
            world=(ts["zmp_r_meas"][k], ts["zmp_l_meas"][k],
                   ts["zmp_r_ref"][k], ts["zmp_l_ref"][k]),
        )  # fmt: skip
    dt = float(log.run.get("timestep_s", 1e-3))
    out = summarize(
        trace, n, dt, 0.0, ended=log.summary.get("ended", "?"), fell=bool(log.summary.get("fell")),
        fall_time_s=log.summary.get("fall_time_s"), fall_reason=log.summary.get("fall_reason", ""),
        qp_failures=int(np.sum(ts["qp_status"] != "solved")), step_period_s=step_period_s,
    )  # fmt: skip
    out.pop("real_time_factor")
    return out
