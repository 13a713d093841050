"""The per-tick arrays the analyses need, read from a run's MCAP log (``/ts``, 1 kHz)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sim.summary import SUPPORT_WEIGHT

if TYPE_CHECKING:
    from planner.plan import Plan
    from sim.log.mcap_log import RunLog


@dataclass(frozen=True)
class GaitTraces:
    """(n,) times, (n, 2) contacts, pitches (rad) and forward foot positions (m), right/left."""

    t: np.ndarray
    contact: np.ndarray
    pitch: np.ndarray
    foot_x: np.ndarray


def _pair(ts: dict[str, np.ndarray], fmt: str) -> np.ndarray:
    return np.stack([ts[fmt.format(s)] for s in ("r", "l")], axis=1)


def gait_traces(log: RunLog, reference: bool = False) -> GaitTraces:
    """Measured contacts (MuJoCo) and sole pitch, or with ``reference`` the plan's; the foot
    positions are the plan's footholds either way (so both tables share step lengths)."""
    ts = log.ts
    which = "ref" if reference else "meas"
    contact = _pair(ts, "contact_{}_" + which).astype(bool)
    pitch = _pair(ts, "pitch_{}_" + which).astype(float)
    foot_x = np.stack([ts["foot_r_pos_ref"][:, 0], ts["foot_l_pos_ref"][:, 0]], axis=1)
    return GaitTraces(np.asarray(ts["t"], float), contact, pitch, foot_x)


def support_mask(log: RunLog) -> np.ndarray:
    """(n, 2) bool: the support-foot ticks of the summary's ZMP tracking (reference contact,
    reference weight >= SUPPORT_WEIGHT, measured contact)."""
    ts = log.ts
    c_ref = _pair(ts, "contact_{}_ref").astype(bool)
    w_ref = _pair(ts, "w_{}_ref").astype(float)
    c_meas = _pair(ts, "contact_{}_meas").astype(bool)
    return c_ref & (w_ref >= SUPPORT_WEIGHT) & c_meas


def zmp_error_x(log: RunLog) -> np.ndarray:
    """(n, 2) measured minus reference ZMP x, each in its sole frame (m)."""
    ts = log.ts
    meas = np.stack([ts["zmp_r_meas_foot"][:, 0], ts["zmp_l_meas_foot"][:, 0]], axis=1)
    ref = np.stack([ts["zmp_r_ref_foot"][:, 0], ts["zmp_l_ref_foot"][:, 0]], axis=1)
    return meas - ref


def knee_joint(robot_name: str, foot: str = "right") -> str:
    """The knee joint of a robot's leg: the 4th of its six leg joints (hip yaw/roll/pitch in
    some order, knee, ankle pitch, ankle roll) in ``models``' description."""
    import models

    robot = models.get_robot(robot_name)
    (f,) = [f for f in robot.feet if f.side == foot]
    if len(f.leg_joints) != 6:
        raise ValueError(f"robot {robot_name}: {len(f.leg_joints)} leg joints, expected 6")
    return f.leg_joints[3]


def knee_trace(log: RunLog, foot: str = "right") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t (n,), knee angle (n,) rad, measured contact (n,) bool) of one leg."""
    ts = log.ts
    name = knee_joint(str(log.run["robot"]), foot)
    j = list(log.run["joint_names"]).index(name)
    s = foot[0]
    return np.asarray(ts["t"], float), np.asarray(ts["q"][:, j], float), ts[f"contact_{s}_meas"]


def plan_gait_traces(plan: Plan, dt: float = 1e-3) -> GaitTraces:
    """The plan's own contacts, pitch and footholds sampled every ``dt`` over its duration
    (the whole plan, also where a simulation of it fell)."""
    t = np.arange(int(np.floor(plan.duration / dt)) + 1) * dt
    contact = np.zeros((t.size, 2), bool)
    pitch = np.zeros((t.size, 2))
    foot_x = np.zeros((t.size, 2))
    for k, tk in enumerate(t):
        s = plan.sample(float(tk))
        contact[k] = s.contact_r, s.contact_l
        pitch[k] = s.pitch_r, s.pitch_l
        foot_x[k] = s.foot_r_pos[0], s.foot_l_pos[0]
    return GaitTraces(t, contact, pitch, foot_x)
