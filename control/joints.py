"""What the controller takes from a robot's description, joint by joint.

The controller names no robot's joints: the PD gains per gain group, the joints the IK holds
at the posture and the IK's acceleration limits per joint group are the robot's constants
(``models.RobotDescription``: ``pd_gains``, ``ik_locked``, ``acc_limits``), which a scenario
may replace group by group (``ControllerParams.pd_gains``, ``IkParams.acc_limits``,
``IkParams.locked_joints``; and the IK's posture weights, ``IkParams.posture_weights``).
:func:`joint_setup` resolves them into per-joint arrays in
Pinocchio's joint order (``model.names[2:]``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from control.ik import WholeBodyIk
from control.pd import PdGains
from models.description import JointGains, RobotDescription
from planner.errors import HeeltoeError

if TYPE_CHECKING:
    from control.controller import ControllerParams


@dataclass(frozen=True)
class JointSetup:
    """Per-joint settings of the controller, arrays in Pinocchio's joint order.

    Attributes:
        names: (n,) actuated joint names.
        gain_groups: (n,) each joint's PD gain group.
        gains: the PD drive's kp, kd (n,) each.
        locked: names of the joints the IK holds at the posture.
        acc_limit: (n,) the IK's joint acceleration limits (rad/s^2, inf: none).
        ff_filter_s: (n,) time constant of each joint's feed-forward low-pass (s, 0: none;
            ``AccelerationParams.ff_filter_s``).
        posture_weight: (n,) the IK's posture weight of each joint (``IkParams.w_posture``,
            replaced by group by ``IkParams.posture_weights``).
    """

    names: tuple[str, ...]
    gain_groups: tuple[str, ...]
    gains: PdGains
    locked: tuple[str, ...]
    acc_limit: np.ndarray
    ff_filter_s: np.ndarray
    posture_weight: np.ndarray


def override_problems(robot: RobotDescription, params: ControllerParams) -> list[tuple[str, str]]:
    """(key, problem) of each override in ``params`` that does not fit ``robot``: a PD gain
    group, an acceleration-limit, posture-weight, torque-bound or feed-forward-filter joint
    group it does not have, a locked joint it does not have."""
    out = []
    ik = params.ik
    gain_groups = sorted(robot.gain_groups)
    for group, _, _ in params.pd_gains:
        if group not in robot.gain_groups:
            allowed = ", ".join(gain_groups)
            out.append((f"pd_gains.{group}", f"robot {robot.name!r} has no such gain group; "
                        f"allowed: {allowed}"))  # fmt: skip
    joint_groups = sorted(g for g, j in robot.joint_groups.items() if j)
    by_group = (
        ("ik.acc_limits", ik.acc_limits),
        ("ik.posture_weights", ik.posture_weights),
        ("qp_torque_limits", params.qp_torque_limits),
        ("accel.ff_filter_s", params.accel.ff_filter_s),
    )
    for key, table in by_group:
        for group, _ in table:
            if group not in joint_groups:
                allowed = ", ".join(joint_groups)
                out.append((f"{key}.{group}", f"robot {robot.name!r} has no such joint "
                            f"group; allowed: {allowed}"))  # fmt: skip
    for name in ik.locked_joints or ():
        if name not in robot.actuated_joints:
            out.append(("ik.locked_joints", f"robot {robot.name!r} has no joint {name!r}"))
    return out


def joint_setup(model: pin.Model, robot: RobotDescription, params: ControllerParams) -> JointSetup:
    """The robot's joint settings with ``params``' overrides, in ``model``'s joint order.

    Raises:
        HeeltoeError: an override that does not fit the robot (:func:`override_problems`), a
            gain group without gains, or a joint of the model in no joint group.
    """
    problems = override_problems(robot, params)
    if problems:
        key, problem = problems[0]
        raise HeeltoeError(f"controller.{key}: {problem}")
    gains = dict(robot.pd_gains)
    for group, kp_group, kd_group in params.pd_gains:
        gains[group] = JointGains(kp_group, kd_group)
    acc = dict(robot.acc_limits)
    acc.update(params.ik.acc_limits)
    names = tuple(model.names[2:])
    groups = tuple(robot.gain_group(n) for n in names)
    missing = sorted({g for g in groups if g not in gains})
    if missing:
        raise HeeltoeError(f"robot {robot.name!r}: no PD gains for group(s) {', '.join(missing)}")
    kp = np.array([gains[g].kp for g in groups], dtype=float)
    kd = np.array([gains[g].kd for g in groups], dtype=float)
    acc_limit = np.array([acc.get(robot.joint_group(n), np.inf) for n in names], dtype=float)
    locked = robot.ik_locked if params.ik.locked_joints is None else params.ik.locked_joints
    ff = dict(params.accel.ff_filter_s)
    ff_filter_s = np.array([ff.get(robot.joint_group(n), 0.0) for n in names], dtype=float)
    post = dict(params.ik.posture_weights)
    posture_weight = np.array(
        [post.get(robot.joint_group(n), params.ik.w_posture) for n in names], dtype=float
    )
    return JointSetup(
        names, groups, PdGains(kp, kd), tuple(locked), acc_limit, ff_filter_s, posture_weight
    )


def robot_ik(
    model: pin.Model,
    robot: RobotDescription,
    q_posture: np.ndarray,
    dt: float,
    params: ControllerParams,
) -> WholeBodyIk:
    """The loop's IK for ``robot``: its sole and base frames, locked joints and acceleration
    limits and posture weights (:func:`joint_setup`), ``params.ik``'s weights."""
    setup = joint_setup(model, robot, params)
    feet = (robot.feet[0].sole_frame, robot.feet[1].sole_frame)
    return WholeBodyIk(
        model, feet, robot.base_link, q_posture, dt, params.ik, setup.locked, setup.acc_limit,
        setup.posture_weight,
    )  # fmt: skip
