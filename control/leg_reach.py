"""Is a plan within the legs' reach? The hip-to-ankle distance a plan needs against the leg's.

A leg whose ankle lies farther from its hip than the stretched leg cannot follow the plan by
itself. The whole-body IK then meets its CoM and foot rows with the other joints: it tilts the
base and swings the arms, the lightest joints, beyond what their motors can give
(docs/controller.md, "Where the arms' and the torso's torques come from").

The estimate, per tick and leg:

    excess = | c + R_yaw h - (p_sole + R_sole a) | - L        (m; > 0: out of reach)

with c the plan's CoM, p_sole and R_sole the plan's sole pose, R_yaw the rotation about z by
the feet's mean yaw (the IK's base reference is upright at that yaw), h the hip centre's offset
from the CoM and a the ankle centre in the sole frame, both at the reference posture, and L
the largest hip-to-ankle distance over the knee's range. The hip centre is the origin of the
hip's pitch joint (of the three hip joints, the one whose axis is nearest the lateral axis at
the reference posture: all three meet at one point on TALOS, the G1's are apart), the ankle
centre the origin of the first ankle joint. The estimate holds the hip at its standing offset
from the CoM, so it does not see the CoM move within the body as the swing leg swings (a
forward swing moves the CoM ahead of the hips, which makes the swing leg's true excess
larger); it belongs to the plan and the robot's geometry alone, without IK or simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from control.kernels import halfway_yaw

if TYPE_CHECKING:
    from models.description import FootDescription

#: knee angles sampled for the stretched length (over the knee's position range)
KNEE_SAMPLES = 721


@dataclass(frozen=True)
class LegGeometry:
    """One leg's reach geometry at the reference posture (see the module docstring).

    Attributes:
        hip_from_com: (3,) hip centre minus the whole-body CoM (m), base upright, yaw 0.
        ankle_in_sole: (3,) ankle centre in the sole frame (m).
        length: largest hip-to-ankle distance over the knee's range (m).
        knee_at_length: knee angle (rad) at which that distance is reached.
    """

    hip_from_com: np.ndarray
    ankle_in_sole: np.ndarray
    length: float
    knee_at_length: float


def leg_geometry(
    model: pin.Model, q_ref: np.ndarray, leg_joints: tuple[str, ...], sole_frame: str
) -> LegGeometry:
    """Reach geometry of the leg with joints ``leg_joints`` (hip to ankle, 6: three hip, the
    knee, two ankle) and sole frame ``sole_frame`` at configuration ``q_ref`` (nq,)."""
    if len(leg_joints) != 6:
        raise ValueError(
            f"leg_reach: a leg needs 6 joints (3 hip, knee, 2 ankle), got {leg_joints}"
        )
    data = model.createData()
    ids = [model.getJointId(n) for n in leg_joints]
    for n, j in zip(leg_joints, ids, strict=True):
        if j >= model.njoints:
            raise ValueError(f"leg_reach: joint {n!r} is not in the Pinocchio model")
    knee, ankle = ids[3], ids[4]
    q = np.asarray(q_ref, dtype=float).copy()
    com = pin.centerOfMass(model, data, q)
    pin.computeJointJacobians(model, data, q)  # and the joints' placements
    pin.updateFramePlacements(model, data)
    hip = max(ids[:3], key=lambda j: abs(_world_axis(model, data, j)[1]))
    sole = data.oMf[model.getFrameId(sole_frame)]
    hip_from_com = data.oMi[hip].translation - com
    ankle_in_sole = sole.actInv(data.oMi[ankle].translation)
    iq = model.joints[knee].idx_q
    angles = np.linspace(model.lowerPositionLimit[iq], model.upperPositionLimit[iq], KNEE_SAMPLES)
    dist = np.empty(KNEE_SAMPLES)
    for k, a in enumerate(angles):
        q[iq] = a
        pin.forwardKinematics(model, data, q)
        dist[k] = np.linalg.norm(data.oMi[hip].translation - data.oMi[ankle].translation)
    best = int(np.argmax(dist))
    return LegGeometry(hip_from_com, ankle_in_sole, float(dist[best]), float(angles[best]))


def hip_to_ankle(
    geometry: LegGeometry,
    com: np.ndarray,
    sole_pos: np.ndarray,
    sole_rot: np.ndarray,
    rot_r: np.ndarray,
    rot_l: np.ndarray,
) -> np.ndarray:
    """(N, 3) the hip centre minus the ankle centre (m, world axes) over N plan samples: CoM
    ``com`` (N, 3), this leg's sole pose ``sole_pos`` (N, 3) and ``sole_rot`` (N, 3, 3), and
    both feet's rotations ``rot_r``, ``rot_l`` (N, 3, 3) for the base's yaw."""
    # the feet's mean yaw (control.kernels.mean_foot_yaw) for all samples at once
    yaw = halfway_yaw(
        np.arctan2(rot_r[:, 1, 0], rot_r[:, 0, 0]), np.arctan2(rot_l[:, 1, 0], rot_l[:, 0, 0])
    )
    c, s = np.cos(yaw), np.sin(yaw)
    hx, hy, hz = geometry.hip_from_com
    hips = np.stack((c * hx - s * hy, s * hx + c * hy, np.full_like(yaw, hz)), axis=1)
    ankles = sole_pos + np.einsum("nij,j->ni", sole_rot, geometry.ankle_in_sole)
    return np.asarray(com + hips - ankles)


def reach_excess(
    geometry: LegGeometry,
    com: np.ndarray,
    sole_pos: np.ndarray,
    sole_rot: np.ndarray,
    rot_r: np.ndarray,
    rot_l: np.ndarray,
) -> np.ndarray:
    """(N,) hip-to-ankle distance beyond the leg's length (m) over N plan samples (the
    arguments of :func:`hip_to_ankle`)."""
    r = hip_to_ankle(geometry, com, sole_pos, sole_rot, rot_r, rot_l)
    return np.linalg.norm(r, axis=1) - geometry.length


@dataclass(frozen=True)
class LegReach:
    """One leg's reach over a sampled plan.

    Attributes:
        side: "right" or "left".
        length_m: the stretched leg's hip-to-ankle distance (m).
        swing_max_m, swing_max_t: the largest excess while the foot is in the air (m) and
            its time (s); None if the foot never lifts.
        contact_max_m, contact_max_t: the same while the foot is in contact.
        out_of_reach_s: how long the excess is > 0 (s).
    """

    side: str
    length_m: float
    swing_max_m: float | None
    swing_max_t: float | None
    contact_max_m: float | None
    contact_max_t: float | None
    out_of_reach_s: float


def plan_reach(
    model: pin.Model,
    q_ref: np.ndarray,
    feet: Sequence[FootDescription],
    t: np.ndarray,
    ref: dict[str, np.ndarray],
) -> list[LegReach]:
    """Each leg's reach (right, left) over a plan sampled at the evenly spaced times ``t``
    (N,) as ``ref`` (``Plan.evaluate``'s fields ``com``, ``foot_{r,l}_pos``, ``foot_{r,l}_rot``
    and ``contact_{r,l}``)."""
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    out = []
    for side, foot in zip("rl", feet, strict=True):
        geo = leg_geometry(model, q_ref, foot.leg_joints, foot.sole_frame)
        ex = reach_excess(
            geo, ref["com"], ref[f"foot_{side}_pos"], ref[f"foot_{side}_rot"],
            ref["foot_r_rot"], ref["foot_l_rot"],
        )  # fmt: skip
        contact = np.asarray(ref[f"contact_{side}"], dtype=bool)
        swing, stance = (_peak(ex, t, mask) for mask in (~contact, contact))
        out.append(
            LegReach(foot.side, geo.length, *swing, *stance, float(np.count_nonzero(ex > 0.0)) * dt)
        )
    return out


def _peak(ex: np.ndarray, t: np.ndarray, mask: np.ndarray) -> tuple[float | None, float | None]:
    """(largest ``ex`` where ``mask``, its time), (None, None) if ``mask`` is nowhere true."""
    if not mask.any():
        return None, None
    k = int(np.argmax(np.where(mask, ex, -np.inf)))
    return float(ex[k]), float(t[k])


def _world_axis(model: pin.Model, data: pin.Data, joint: int) -> np.ndarray:
    """(3,) the rotation axis of revolute ``joint`` in the world, from the joint Jacobians in
    ``data`` (``pinocchio.computeJointJacobians``)."""
    local = pin.getJointJacobian(model, data, joint, pin.LOCAL)[3:, model.joints[joint].idx_v]
    return data.oMi[joint].rotation @ local
