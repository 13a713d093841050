"""Robot descriptions: what heeltoe needs to know about a robot besides its URDF.

A :class:`RobotDescription` names the robot's files (found through the installed
``example-robot-data`` distribution at call time, never by absolute path), its reference
posture, joint groups, feet (sole link, sole frame, ankle force/torque body, ankle joints),
the sole geometry, the robot's default walking parameters and what the controller needs to
know about its joints: PD gains per joint group, the joints the IK holds at the posture and
acceleration limits per joint group (robot constants in the robot's own module, as in mjlab's
robot configurations). One module per robot
(``models/talos.py``, ...) builds its description; :func:`get_robot` looks them up.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from planner.errors import HeeltoeError

if TYPE_CHECKING:
    from planner.sole import SoleProfile

#: Distribution that ships the robot files, and where they sit inside it.
ERD_DISTRIBUTION = "example-robot-data"
ERD_ROBOTS_SUBDIR = ("cmeel.prefix", "share", "example-robot-data", "robots")
#: URDF mesh paths look like ``package://example-robot-data/robots/<robot>_data/meshes/...``.
ERD_PACKAGE_PREFIX = "package://example-robot-data/robots/"


class UnknownRobotError(HeeltoeError, KeyError):
    """A robot name that no description exists for; the message lists the available ones."""

    def __init__(self, name: str, available: tuple[str, ...]) -> None:
        self.name = name
        self.available = available
        super().__init__(name)

    def __str__(self) -> str:
        return f"unknown robot {self.name!r}; available robots: {', '.join(self.available)}"


class RobotFileError(HeeltoeError, FileNotFoundError):
    """A robot's URDF/SRDF (or the distribution that ships it) cannot be found."""

    def __init__(self, robot: str, what: str, path: str | Path) -> None:
        self.robot = robot
        self.what = what
        self.path = str(path)
        super().__init__(f"robot {robot!r}: {what} not found: {self.path}")

    def __str__(self) -> str:
        return f"robot {self.robot!r}: {self.what} not found: {self.path}"


def erd_robots_dir() -> Path:
    """Directory ``.../example-robot-data/robots`` of the installed distribution.

    Raises:
        RobotFileError: the distribution is not installed or has no robots directory.
    """
    try:
        dist = importlib.metadata.distribution(ERD_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotFileError("*", f"Python distribution {ERD_DISTRIBUTION!r}", "pip") from exc
    path = Path(str(dist.locate_file(Path(*ERD_ROBOTS_SUBDIR))))
    if not path.is_dir():
        raise RobotFileError("*", f"{ERD_DISTRIBUTION} robots directory", path)
    return path


#: PD gain group of the ankle joints (``FootDescription.ankle_joints``): they get their own gains
ANKLES = "ankles"


@dataclass(frozen=True)
class JointGains:
    """PD gains of one joint group: ``kp`` (N m/rad), ``kd`` (N m s/rad)."""

    kp: float
    kd: float


@dataclass(frozen=True)
class FootDescription:
    """One foot.

    Attributes:
        side: "right" or "left".
        sole_link: URDF link whose origin lies on the sole surface (z up).
        sole_frame: name of the operational frame (Pinocchio) and site (MuJoCo) at the
            planner's SOLE FRAME: origin on the sole surface at the middle of the flat
            section, x forward, z up. Placed at ``sole_offset`` in ``sole_link``.
        ankle_link: link that carries the foot and the 6-axis force/torque sensor; the
            sensor site is at this link's origin (the ankle joint centre).
        ft_site: MuJoCo site name of that sensor; sensors are ``<ft_site>_force`` and
            ``<ft_site>_torque``.
        leg_joints: the leg's joints from hip to ankle.
        ankle_joints: the ankle's joints (a subset of ``leg_joints``; PD gain group
            ``"ankles"``).
    """

    side: str
    sole_link: str
    sole_frame: str
    ankle_link: str
    ft_site: str
    leg_joints: tuple[str, ...]
    ankle_joints: tuple[str, ...]


@dataclass(frozen=True)
class RobotDescription:
    """Everything heeltoe needs about one robot (paths are resolved when it is built).

    Attributes:
        name: registry key (``get_robot(name)``).
        urdf: URDF file (absolute, resolved at :func:`get_robot` time).
        srdf: SRDF with the reference posture, or None when the robot ships none (then
            ``reference_joints`` gives the posture).
        package_dirs: directories that ``package://`` URIs are resolved against.
        package_prefix: URI prefix replaced by ``package_dirs[0]`` for MuJoCo.
        reference_posture: SRDF group_state used as the standing posture.
        base_link: floating-base link (free flyer / free joint).
        imu_link: link carrying the IMU (gyro, accelerometer, orientation).
        legs, torso, arms, head, grippers: joint groups (a partition of the actuated
            joints; ``joint_groups``).
        feet: (right, left).
        foot_length_m, foot_width_m: sole size (x extent of the sole profile, y width).
        sole_offset: (3,) position of the sole frame in ``sole_link`` (rotation identity).
        sole_thickness_m: height of the sole mesh above the sole surface.
        com_height_m: default CoM height above the ground for walking.
        lateral_spacing_m: default distance between the two feet's sole frames (y).
        sole_params: default sole-profile parameters per kind ("circular", "clothoid"),
            keyword arguments of ``planner.sole.make_sole(kind, **params)``.
        joint_armature: reflected rotor inertia per joint (kg m^2), same in both models.
        joint_damping: viscous damping per joint in MuJoCo (N m s/rad); 0 in Pinocchio.
        default_armature, default_damping: for joints not listed above.
        reference_joints: joint angles of the reference posture when there is no SRDF
            (joints not listed stay at Pinocchio's neutral value).
        pd_gains: the joint PD drive's gains per gain group (``gain_groups``: the joint
            groups, with the ankle joints in their own group ``"ankles"``); every non-empty
            gain group has an entry.
        ik_locked: joints the IK holds at the posture (v = 0).
        acc_limits: joint acceleration limit (rad/s^2) per joint group for the IK (groups
            not listed: none).
        replan_schedule: overrides of ``sim.replan.ReplanSchedule``'s defaults for this robot
            (field -> value): the deadbands must exceed how far its CoM and DCM depart from
            the reference walking unpushed.
        notes: how the defaults were chosen.
    """

    name: str
    urdf: Path
    srdf: Path | None
    package_dirs: tuple[Path, ...]
    package_prefix: str
    reference_posture: str
    base_link: str
    imu_link: str
    legs: tuple[str, ...]
    torso: tuple[str, ...]
    arms: tuple[str, ...]
    head: tuple[str, ...]
    feet: tuple[FootDescription, FootDescription]
    foot_length_m: float
    foot_width_m: float
    sole_offset: tuple[float, float, float]
    sole_thickness_m: float
    com_height_m: float
    lateral_spacing_m: float
    sole_params: dict[str, dict[str, float]] = field(default_factory=dict, hash=False)
    joint_armature: dict[str, float] = field(default_factory=dict, hash=False)
    joint_damping: dict[str, float] = field(default_factory=dict, hash=False)
    default_armature: float = 0.0
    default_damping: float = 0.0
    reference_joints: dict[str, float] = field(default_factory=dict, hash=False)
    grippers: tuple[str, ...] = ()
    pd_gains: dict[str, JointGains] = field(default_factory=dict, hash=False)
    ik_locked: tuple[str, ...] = ()
    acc_limits: dict[str, float] = field(default_factory=dict, hash=False)
    replan_schedule: dict[str, float] = field(default_factory=dict, hash=False)
    notes: str = ""

    @property
    def joint_groups(self) -> dict[str, tuple[str, ...]]:
        """{"legs", "torso", "arms", "grippers", "head"} -> joint names."""
        return {
            "legs": self.legs,
            "torso": self.torso,
            "arms": self.arms,
            "grippers": self.grippers,
            "head": self.head,
        }

    @property
    def ankle_joints(self) -> tuple[str, ...]:
        """The ankle joints of both feet (right foot's first)."""
        return tuple(j for f in self.feet for j in f.ankle_joints)

    @property
    def gain_groups(self) -> dict[str, tuple[str, ...]]:
        """PD gain groups -> joint names: the non-empty joint groups, the ankle joints taken
        out of theirs into ``"ankles"``."""
        ankles = self.ankle_joints
        out = {ANKLES: ankles} if ankles else {}
        for name, joints in self.joint_groups.items():
            rest = tuple(j for j in joints if j not in ankles)
            if rest:
                out[name] = rest
        return out

    def gain_group(self, joint: str) -> str:
        """The PD gain group of ``joint`` (see :attr:`gain_groups`)."""
        for name, joints in self.gain_groups.items():
            if joint in joints:
                return name
        raise HeeltoeError(f"robot {self.name!r}: joint {joint!r} is in no joint group")

    def joint_group(self, joint: str) -> str:
        """The joint group (:attr:`joint_groups`) of ``joint``."""
        for name, joints in self.joint_groups.items():
            if joint in joints:
                return name
        raise HeeltoeError(f"robot {self.name!r}: joint {joint!r} is in no joint group")

    @property
    def actuated_joints(self) -> tuple[str, ...]:
        """All actuated joints, grouped (legs, torso, arms, grippers, head); not the models'
        order."""
        return self.legs + self.torso + self.arms + self.grippers + self.head

    def foot(self, side: str) -> FootDescription:
        """The "right" or "left" foot."""
        for f in self.feet:
            if f.side == side:
                return f
        raise HeeltoeError(f"robot {self.name!r}: foot {side!r} unknown; allowed: right, left")

    def armature(self, joint: str) -> float:
        return float(self.joint_armature.get(joint, self.default_armature))

    def damping(self, joint: str) -> float:
        return float(self.joint_damping.get(joint, self.default_damping))

    def sole_offset_array(self) -> np.ndarray:
        """(3,) sole frame origin in the sole link."""
        return np.asarray(self.sole_offset, dtype=float)

    def default_sole(self, kind: str, **overrides: float) -> SoleProfile:
        """``planner.sole.make_sole(kind, **(sole_params[kind] | overrides))``."""
        from planner.sole import make_sole

        if kind not in self.sole_params:
            allowed = ", ".join(sorted(self.sole_params))
            raise HeeltoeError(
                f"robot {self.name!r}: sole kind {kind!r} unknown; allowed: {allowed}"
            )
        return make_sole(kind, **{**self.sole_params[kind], **overrides})

    def check_files(self) -> None:
        """Raise :class:`RobotFileError` naming the first missing file."""
        if not self.urdf.is_file():
            raise RobotFileError(self.name, "URDF", self.urdf)
        if self.srdf is not None and not self.srdf.is_file():
            raise RobotFileError(self.name, "SRDF", self.srdf)
