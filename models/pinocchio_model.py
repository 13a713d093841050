"""Pinocchio model of a robot description: free-flyer root, sole frames, reference posture."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from models.description import RobotDescription
from planner.errors import HeeltoeError


def build_pinocchio(robot: RobotDescription) -> pin.Model:
    """Pinocchio model from the robot's URDF with a free-flyer root joint.

    The free flyer's configuration is ``[x, y, z, qx, qy, qz, qw]`` (base position in the world,
    base orientation) and its velocity ``[v, w]`` is in the BASE frame. Each foot gets an
    operational frame ``foot.sole_frame`` at ``robot.sole_offset`` in ``foot.sole_link``
    (the planner's sole frame). ``model.armature`` is set from the description so that
    ``pin.rnea``/``pin.crba`` match MuJoCo's joint armature.
    """
    robot.check_files()
    model = pin.buildModelFromUrdf(str(robot.urdf), pin.JointModelFreeFlyer())
    offset = pin.SE3(np.eye(3), robot.sole_offset_array())
    for foot in robot.feet:
        if not model.existFrame(foot.sole_link):
            raise HeeltoeError(f"{robot.urdf}: link {foot.sole_link!r} not in the URDF")
        parent = model.frames[model.getFrameId(foot.sole_link)]
        frame = pin.Frame(
            foot.sole_frame,
            parent.parentJoint,
            model.getFrameId(foot.sole_link),
            parent.placement * offset,
            pin.FrameType.OP_FRAME,
        )
        model.addFrame(frame, False)
    for jid in range(2, model.njoints):
        j = model.joints[jid]
        model.armature[j.idx_v : j.idx_v + j.nv] = robot.armature(model.names[jid])
    return model


def reference_configuration(robot: RobotDescription, model: pin.Model) -> np.ndarray:
    """The reference posture with the base lowered so the lower sole is at z = 0.

    From the SRDF's ``robot.reference_posture`` group_state, or, for a robot without SRDF,
    from ``robot.reference_joints`` (base upright at x = y = 0).

    Returns:
        (nq,) configuration; base x, y and orientation as in the SRDF.
    """
    if robot.srdf is not None:
        pin.loadReferenceConfigurations(model, str(robot.srdf), False)
        if robot.reference_posture not in model.referenceConfigurations:
            raise HeeltoeError(
                f"{robot.srdf}: group_state {robot.reference_posture!r} not found; available: "
                + ", ".join(model.referenceConfigurations.keys())
            )
        q = np.array(model.referenceConfigurations[robot.reference_posture], dtype=float)
    else:
        q = pin.neutral(model)
        for name, value in robot.reference_joints.items():
            if not model.existJointName(name):
                raise HeeltoeError(
                    f"robot {robot.name!r}: reference joint {name!r} not in the URDF"
                )
            q[model.joints[model.getJointId(name)].idx_q] = value
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    z = min(data.oMf[model.getFrameId(f.sole_frame)].translation[2] for f in robot.feet)
    q[2] -= z
    return q


def actuated_joint_names(model: pin.Model) -> tuple[str, ...]:
    """Names of the 1-DoF joints after the free flyer, in Pinocchio's order."""
    return tuple(model.names[j] for j in range(2, model.njoints))
