"""Unitree G1 (29 DoF), ``g1_description/urdf/g1_29dof_rev_1_0.urdf`` from example-robot-data.

The second robot, mostly to keep the description general: no SRDF (the standing posture is
given here), no sole link (the sole frame is an offset in the ankle roll link, which is also
the force/torque body), no head joint.

Measured on this URDF: 29 actuated joints, 33.34 kg. The ankle roll link's visual mesh spans
x in [-0.066, 0.142] m, y in [-0.038, 0.038] m, with its bottom 0.0354 m below the ankle
roll joint: the sole frame is at (0.038, 0, -0.0354) in that link (the middle of the foot),
and the default soles are 0.20-0.21 m long and 0.075 m wide:

- circular: flat 0.04 m either side, toe radius 0.08 m over 0.068 m (tip pitch 48.7 deg),
  heel radius 0.10 m over 0.064 m (36.7 deg);
- clothoid: flat 0.035 m either side, kappa_toe 300 rad/m^2, kappa_heel 200 rad/m^2, both
  over 0.0735 m (46.4 deg, 31.0 deg).

Standing posture (chosen here): hips -0.2 rad, knees 0.42 rad, ankles -0.22 rad (pitch),
elbows 0.6 rad, shoulders rolled out 0.2 rad; CoM 0.688 m above the soles, 8 mm behind the
sole frames. Walking defaults: CoM height 0.69 m, lateral spacing 0.237 m (the soles' y
distance in that posture).
Armature 0.01 kg m^2 on every joint (typical reflected inertia of its actuators; not in the
URDF), damping 0.05 N m s/rad (MuJoCo only).

PD gains: Talos's per group, scaled to the G1's joint inertias (diagonal of the joint-space
inertia in the standing posture, armature included: hips 0.7-0.9, knees 0.12, ankles 0.01,
waist 0.3-0.8, shoulders 0.14-0.19 kg m^2, against Talos's 2.5, 0.54, 0.12, 2.2-2.9,
0.5-1.4), keeping about Talos's natural frequencies sqrt(kp / I) and damping ratios
kd / kp. Arm accelerations within 150 rad/s^2 in the IK: the shoulder motors' 25 N m over
their joint inertia (135-176 rad/s^2), as Talos's 50 rad/s^2 is for its shoulders.
"""

from __future__ import annotations

from pathlib import Path

from models.description import (
    ERD_PACKAGE_PREFIX,
    FootDescription,
    JointGains,
    RobotDescription,
    RobotFileError,
    erd_robots_dir,
)

NAME = "g1"
URDF_RELPATH = ("g1_description", "urdf", "g1_29dof_rev_1_0.urdf")


def _leg(side: str) -> tuple[str, ...]:
    return tuple(
        f"{side}_{j}_joint"
        for j in ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
    )


def _arm(side: str) -> tuple[str, ...]:
    return tuple(
        f"{side}_{j}_joint"
        for j in (
            "shoulder_pitch",
            "shoulder_roll",
            "shoulder_yaw",
            "elbow",
            "wrist_roll",
            "wrist_pitch",
            "wrist_yaw",
        )
    )


SOLE_CIRCULAR = {
    "l_heel": 0.04,
    "l_toe": 0.04,
    "width": 0.075,
    "r_heel": 0.10,
    "r_toe": 0.08,
    "heel_arc_length": 0.064,
    "toe_arc_length": 0.068,
}
SOLE_CLOTHOID = {
    "l_heel": 0.035,
    "l_toe": 0.035,
    "width": 0.075,
    "kappa_heel": 200.0,
    "kappa_toe": 300.0,
    "heel_arc_length": 0.0735,
    "toe_arc_length": 0.0735,
}

#: PD gains per gain group (N m/rad, N m s/rad), see the module docstring
PD_GAINS = {
    "legs": JointGains(500.0, 5.0),
    "ankles": JointGains(40.0, 0.8),
    "torso": JointGains(150.0, 3.0),
    "arms": JointGains(30.0, 0.6),
}
#: joint acceleration limits of the IK (rad/s^2), see the module docstring
ACC_LIMITS = {"arms": 150.0}
#: replanning's deadbands and DCM trigger (m): walking unpushed (the reach sweep's 0.3 m
#: heel-to-toe walk), the G1's filtered DCM error reaches 79 mm and its CoM error 60 mm
#: (``talos_fast_hold``'s: 30 and 24 mm); with Talos's 35 / 25 mm deadbands the replans move
#: the next footsteps by up to 0.32 m and that walk falls
REPLAN_SCHEDULE = {"dcm_error_m": 0.1, "dcm_deadband_m": 0.085, "com_deadband_m": 0.065}

STANDING = {
    "left_hip_pitch_joint": -0.2,
    "right_hip_pitch_joint": -0.2,
    "left_knee_joint": 0.42,
    "right_knee_joint": 0.42,
    "left_ankle_pitch_joint": -0.22,
    "right_ankle_pitch_joint": -0.22,
    "left_shoulder_roll_joint": 0.2,
    "right_shoulder_roll_joint": -0.2,
    "left_elbow_joint": 0.6,
    "right_elbow_joint": 0.6,
}


def _foot(side: str) -> FootDescription:
    return FootDescription(
        side=side,
        sole_link=f"{side}_ankle_roll_link",
        sole_frame=f"{side}_sole_frame",
        ankle_link=f"{side}_ankle_roll_link",
        ft_site=f"{side}_ankle_ft",
        leg_joints=_leg(side),
        ankle_joints=_leg(side)[4:],
    )


def describe(robots_dir: str | Path | None = None) -> RobotDescription:
    """The G1 description, with file paths resolved now."""
    base = Path(robots_dir) if robots_dir is not None else erd_robots_dir()
    urdf = base.joinpath(*URDF_RELPATH)
    if not urdf.is_file():
        raise RobotFileError(NAME, "URDF", urdf)
    return RobotDescription(
        name=NAME,
        urdf=urdf,
        srdf=None,
        package_dirs=(base,),
        package_prefix=ERD_PACKAGE_PREFIX,
        reference_posture="standing",
        base_link="pelvis",
        imu_link="imu_in_pelvis",
        legs=_leg("right") + _leg("left"),
        torso=("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint"),
        arms=_arm("left") + _arm("right"),
        head=(),
        feet=(_foot("right"), _foot("left")),
        foot_length_m=0.205,
        foot_width_m=0.075,
        sole_offset=(0.038, 0.0, -0.0354),
        sole_thickness_m=0.04,
        com_height_m=0.69,
        lateral_spacing_m=0.237,
        sole_params={"circular": SOLE_CIRCULAR, "clothoid": SOLE_CLOTHOID},
        default_armature=0.01,
        default_damping=0.05,
        reference_joints=STANDING,
        pd_gains=PD_GAINS,
        acc_limits=ACC_LIMITS,
        replan_schedule=REPLAN_SCHEDULE,
        notes=__doc__ or "",
    )
