"""PAL Robotics TALOS, ``talos_reduced.urdf`` from example-robot-data.

Measured on this URDF: 32 actuated joints (legs 12, torso 2, arms 14 with grippers 2, head 2),
90.27 kg, CoM 0.877 m above the soles in the SRDF's ``half_sitting``. The sole links
(``left_sole_link``/``right_sole_link``) are 0.107 m below the ankle joints; the original
foot collision mesh spans x in [-0.116, 0.105] m, y in [-0.067, 0.067] m around them.

Default sole profiles (the planner's sole and the MuJoCo collision mesh), both with the
sole frame at the sole link (offset 0, the ankle straight above the middle of the flat
section), length 0.214 m (circular) / 0.220 m (clothoid) and width 0.13 m, the size of the
Talos foot (0.22 m x 0.13 m):

- circular: flat section 0.05 m either side, toe radius 0.08 m rolled 0.064 m (tip pitch
  45.8 deg), heel radius 0.10 m rolled 0.06 m (tip pitch 34.4 deg);
- clothoid: flat section 0.04 m either side, kappa_toe 300 rad/m^2 over 0.0735 m (tip pitch
  46.4 deg), kappa_heel 200 rad/m^2 over 0.0735 m (tip pitch 31.0 deg).

Toe pitch >= 45 deg covers the paper's toe limits (k_toe 120 deg/m at 0.7 m steps gives 48 deg
before the clamp at the tip) and the 16 deg of the Talos heel-to-toe study; heel >= 30 deg
covers heel strikes (k_heel 40 deg/m: 16 deg at 0.7 m).

Walking defaults: CoM height 0.88 m (``half_sitting`` is 0.877 m; the gaits are compared at one
height near 0.88 m, see issue 4), lateral spacing 0.17 m (the soles' y distance in
``half_sitting`` is 0.170 m).

Joint dynamics: armature 0.1 kg m^2 per joint = rotor inertia 1e-5 kg m^2 x gear ratio 100^2
(the SRDF's ``rotor_params``), set in both models; grippers (no rotor params) 0.001 kg m^2.
MuJoCo joint damping 0.1 N m s/rad on every joint (0.001 on the grippers), not modelled in
Pinocchio (tau = 0.1 * qd is below 0.1 N m at walking joint speeds).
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

NAME = "talos"
URDF_RELPATH = ("talos_data", "robots", "talos_reduced.urdf")
SRDF_RELPATH = ("talos_data", "srdf", "talos.srdf")

_LEG_R = tuple(f"leg_right_{i}_joint" for i in range(1, 7))
_LEG_L = tuple(f"leg_left_{i}_joint" for i in range(1, 7))
_ARMS = tuple(f"arm_left_{i}_joint" for i in range(1, 8)) + tuple(
    f"arm_right_{i}_joint" for i in range(1, 8)
)
_GRIPPERS = ("gripper_left_joint", "gripper_right_joint")
_HEAD = ("head_1_joint", "head_2_joint")

#: PD gains per gain group (N m/rad, N m s/rad). The ankles are compliant: a loaded sole
#: settles on the ground instead of pivoting on an edge.
PD_GAINS = {
    "legs": JointGains(2000.0, 20.0),
    "ankles": JointGains(300.0, 6.0),
    "torso": JointGains(600.0, 12.0),
    "arms": JointGains(150.0, 3.0),
    "grippers": JointGains(20.0, 0.5),
    "head": JointGains(20.0, 0.5),
}
#: joints the IK holds at the posture: grippers, head and the torso pitch joint (free, it
#: swung between its stops in the long steps and walks fell more often)
IK_LOCKED = _GRIPPERS + _HEAD + ("torso_2_joint",)
#: joint acceleration limits of the IK (rad/s^2): unlimited, the IK swung the arms (against
#: the yaw momentum, and into their velocity limits) with many times their torque, and the
#: saturated arms shook the trunk. 50 rad/s^2 is within what the shoulder pitch motor gives
#: at the posture (83) but not the shoulder roll (13, ``benchmarks/arm_swing.py``); 20 makes
#: the fast walks fall (docs/controller.md)
ACC_LIMITS = {"arms": 50.0}

SOLE_CIRCULAR = {
    "l_heel": 0.05,
    "l_toe": 0.05,
    "width": 0.13,
    "r_heel": 0.10,
    "r_toe": 0.08,
    "heel_arc_length": 0.06,
    "toe_arc_length": 0.064,
}
SOLE_CLOTHOID = {
    "l_heel": 0.04,
    "l_toe": 0.04,
    "width": 0.13,
    "kappa_heel": 200.0,
    "kappa_toe": 300.0,
    "heel_arc_length": 0.0735,
    "toe_arc_length": 0.0735,
}


def describe(robots_dir: str | Path | None = None) -> RobotDescription:
    """The TALOS description, with file paths resolved now.

    Args:
        robots_dir: example-robot-data ``robots`` directory (default: the installed one).
    """
    base = Path(robots_dir) if robots_dir is not None else erd_robots_dir()
    urdf = base.joinpath(*URDF_RELPATH)
    srdf = base.joinpath(*SRDF_RELPATH)
    if not urdf.is_file():
        raise RobotFileError(NAME, "URDF", urdf)
    armature = {j: 0.001 for j in _GRIPPERS}
    damping = {j: 0.001 for j in _GRIPPERS}
    return RobotDescription(
        name=NAME,
        urdf=urdf,
        srdf=srdf,
        package_dirs=(base,),
        package_prefix=ERD_PACKAGE_PREFIX,
        reference_posture="half_sitting",
        base_link="base_link",
        imu_link="imu_link",
        legs=_LEG_R + _LEG_L,
        torso=("torso_1_joint", "torso_2_joint"),
        arms=_ARMS,
        grippers=_GRIPPERS,
        head=_HEAD,
        feet=(
            FootDescription(
                side="right",
                sole_link="right_sole_link",
                sole_frame="right_sole_frame",
                ankle_link="leg_right_6_link",
                ft_site="right_ankle_ft",
                leg_joints=_LEG_R,
                ankle_joints=_LEG_R[4:],
            ),
            FootDescription(
                side="left",
                sole_link="left_sole_link",
                sole_frame="left_sole_frame",
                ankle_link="leg_left_6_link",
                ft_site="left_ankle_ft",
                leg_joints=_LEG_L,
                ankle_joints=_LEG_L[4:],
            ),
        ),
        foot_length_m=0.22,
        foot_width_m=0.13,
        sole_offset=(0.0, 0.0, 0.0),
        sole_thickness_m=0.05,
        com_height_m=0.88,
        lateral_spacing_m=0.17,
        sole_params={"circular": SOLE_CIRCULAR, "clothoid": SOLE_CLOTHOID},
        joint_armature=armature,
        joint_damping=damping,
        default_armature=0.1,
        default_damping=0.1,
        pd_gains=PD_GAINS,
        ik_locked=IK_LOCKED,
        acc_limits=ACC_LIMITS,
        notes=__doc__ or "",
    )
