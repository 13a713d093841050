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
last hip joint (the joint before the knee), the ankle centre the origin of the first ankle
joint. The estimate holds the hip at its standing offset from the CoM, so it does not see the
CoM move within the body as the swing leg swings (a forward swing moves the CoM ahead of the
hips, which makes the swing leg's true excess larger); it belongs to the plan and the robot's
geometry alone, without IK or simulation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from control.kernels import mean_foot_yaw, yaw_rotation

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
    hip, knee, ankle = ids[2], ids[3], ids[4]
    q = np.asarray(q_ref, dtype=float).copy()
    com = pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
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


def reach_excess(
    geometry: LegGeometry,
    com: np.ndarray,
    sole_pos: np.ndarray,
    sole_rot: np.ndarray,
    rot_r: np.ndarray,
    rot_l: np.ndarray,
) -> np.ndarray:
    """(N,) hip-to-ankle distance beyond the leg's length (m) over N plan samples: CoM
    ``com`` (N, 3), this leg's sole pose ``sole_pos`` (N, 3) and ``sole_rot`` (N, 3, 3), and
    both feet's rotations ``rot_r``, ``rot_l`` (N, 3, 3) for the base's yaw."""
    hips = np.array(
        [
            yaw_rotation(mean_foot_yaw(a, b)) @ geometry.hip_from_com
            for a, b in zip(rot_r, rot_l, strict=True)
        ]
    )
    ankles = sole_pos + np.einsum("nij,j->ni", sole_rot, geometry.ankle_in_sole)
    return np.linalg.norm(com + hips - ankles, axis=1) - geometry.length
