"""Joint torques a planned motion needs in single support: is a plan within the motors' limits?

In single support the stance sole's contact wrench is fixed by the motion. The equations of
motion M(q) a + h(q, v) = [0; tau] + J_s^T w have six unactuated floating-base rows, so

    J_s,b^T w = (M a + h)_b          (6 equations, 6 unknowns: the stance wrench w)
    tau = (M a + h - J_s^T w)_joints  (the joint torques the motion needs)

with M a + h from RNEA. Applied to the IK's kinematic replay of a plan
(:func:`control.dynamics_filter.replay`), this gives the torques that walking the plan exactly
would take, independently of any controller: where they exceed the motors' limits the plan is
not feasible for the robot, whatever the controller does. In double support the split of the
load between the feet is free, so only single-support ticks are evaluated.

The accelerations are finite differences of the IK's velocity averaged over ``smooth_s``: the
IK's velocity steps by up to ~1 rad/s in the tick where a joint limit becomes active, which
unsmoothed reads as ~1000 rad/s^2 for one tick.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.ndimage import uniform_filter1d

from control.dynamics_filter import ReplayResult
from control.ik import frame_chain


@dataclass(frozen=True)
class TorqueDemand:
    """Torques of the single-support ticks of a replayed plan.

    Attributes:
        t: (N,) times (s) of the single-support ticks evaluated.
        stance: (N,) index of the stance foot (0: first foot frame given, 1: second).
        tau: (N, n_joints) joint torques (N m), Pinocchio joint order.
        wrench: (N, 6) stance-sole wrench [force; moment] in world axes, moment about the
            sole frame's origin (N, N m).
        joint_names: (n_joints,) names, Pinocchio order.
        limits: (n_joints,) motor effort limits (N m).
        legs: per foot frame, (6,) joint indices (into ``tau`` columns) of the leg carrying it,
            from the hip to the ankle.
        sole_origin: (N, 3) world position of the stance sole frame's origin (m).
        speed: (N, n_joints) |joint velocity| of the replay (rad/s).
        speed_limits: (n_joints,) the joints' velocity limits (rad/s), which the IK keeps to.
    """

    t: np.ndarray
    stance: np.ndarray
    tau: np.ndarray
    wrench: np.ndarray
    joint_names: tuple[str, ...]
    limits: np.ndarray
    legs: tuple[np.ndarray, np.ndarray]
    sole_origin: np.ndarray
    speed: np.ndarray
    speed_limits: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """(N, n_joints) |tau| / effort limit."""
        return np.abs(self.tau) / self.limits

    @property
    def speed_ratio(self) -> np.ndarray:
        """(N, n_joints) |joint velocity| / velocity limit (1 where the IK is at the limit)."""
        lim = self.speed_limits
        return np.divide(self.speed, lim, out=np.zeros_like(self.speed), where=lim > 0.0)

    def leg_ratio(self, role: str, ratio: np.ndarray | None = None) -> np.ndarray:
        """(N, 6) of the stance or the swing leg's joints, hip to ankle: |tau| / limit, or the
        columns of ``ratio`` (N, n_joints), e.g. :attr:`speed_ratio`."""
        if role not in ("stance", "swing"):
            raise ValueError(f"role {role!r}; allowed: 'stance', 'swing'")
        r = self.ratio if ratio is None else ratio
        side = self.stance if role == "stance" else 1 - self.stance
        legs = np.stack(self.legs)  # (2, 6)
        return r[np.arange(len(side))[:, None], legs[side]]


def single_support_torques(
    model: pin.Model,
    replay: ReplayResult,
    contacts: Callable[[float], tuple[bool, bool]],
    foot_frames: tuple[str, str],
    smooth_s: float = 0.01,
    stride: int = 1,
) -> TorqueDemand:
    """Joint torques of the single-support ticks of ``replay`` (see the module docstring).

    Args:
        model: the Pinocchio model the replay ran on (free-flyer base).
        replay: the IK's kinematic replay of the plan on its grid.
        contacts: callable ``t -> (contact of foot 0, contact of foot 1)`` (the plan's).
        foot_frames: the two sole frames, in the order of ``contacts``.
        smooth_s: averaging window (s) of the finite-difference accelerations.
        stride: evaluate every ``stride``-th tick.
    """
    dt = float(replay.t[1] - replay.t[0])
    width = max(int(round(smooth_s / dt)), 1)
    acc = uniform_filter1d(np.gradient(replay.v, dt, axis=0), width, axis=0, mode="nearest")
    data = model.createData()
    fids = tuple(model.getFrameId(f) for f in foot_frames)
    legs = [
        np.array([model.joints[j].idx_v - 6 for j in frame_chain(model, f)], dtype=int)
        for f in fids
    ]
    ts, st, taus, ws, origins, speeds = [], [], [], [], [], []
    for k in range(0, len(replay.t), stride):
        c = contacts(float(replay.t[k]))
        if bool(c[0]) == bool(c[1]):
            continue
        s = 0 if c[0] else 1
        q, v = replay.q[k], replay.v[k]
        rhs = pin.rnea(model, data, q, v, acc[k]).copy()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fids[s], pin.LOCAL_WORLD_ALIGNED)
        w = np.linalg.solve(J[:, :6].T, rhs[:6])
        ts.append(replay.t[k])
        st.append(s)
        taus.append((rhs - J.T @ w)[6:])
        ws.append(w)
        origins.append(data.oMf[fids[s]].translation.copy())
        speeds.append(np.abs(v[6:]))
    n_j = model.nv - 6
    return TorqueDemand(
        t=np.array(ts),
        stance=np.array(st, dtype=int),
        tau=np.array(taus).reshape(-1, n_j),
        wrench=np.array(ws).reshape(-1, 6),
        joint_names=tuple(model.names[2:]),
        limits=np.asarray(model.effortLimit, dtype=float)[6:].copy(),
        legs=(legs[0], legs[1]),
        sole_origin=np.array(origins).reshape(-1, 3),
        speed=np.array(speeds).reshape(-1, n_j),
        speed_limits=np.asarray(model.velocityLimit, dtype=float)[6:].copy(),
    )
