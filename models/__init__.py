"""Robot descriptions and the Pinocchio model builder.

``get_robot(name)`` returns a :class:`RobotDescription` (files resolved through the installed
example-robot-data at call time); ``build_pinocchio(robot)`` the free-flyer Pinocchio model
with the sole frames; ``reference_configuration(robot, model)`` the standing posture.
Add a robot: write ``models/<name>.py`` with ``describe() -> RobotDescription`` and list it
in ``_ROBOTS``.
"""

from __future__ import annotations

import importlib

from models.description import (
    FootDescription,
    RobotDescription,
    RobotFileError,
    UnknownRobotError,
    erd_robots_dir,
)
from models.pinocchio_model import actuated_joint_names, build_pinocchio, reference_configuration

#: robot name -> module under models/ that defines ``describe()``.
_ROBOTS: dict[str, str] = {"g1": "models.g1", "talos": "models.talos"}


def list_robots() -> tuple[str, ...]:
    """Names accepted by :func:`get_robot`, sorted."""
    return tuple(sorted(_ROBOTS))


def get_robot(name: str) -> RobotDescription:
    """The description of robot ``name``.

    Raises:
        UnknownRobotError: no such robot (the message lists the available ones).
        RobotFileError: its URDF is not where the description expects it.
    """
    if name not in _ROBOTS:
        raise UnknownRobotError(name, list_robots())
    return importlib.import_module(_ROBOTS[name]).describe()


__all__ = [
    "FootDescription",
    "RobotDescription",
    "RobotFileError",
    "UnknownRobotError",
    "actuated_joint_names",
    "build_pinocchio",
    "erd_robots_dir",
    "get_robot",
    "list_robots",
    "reference_configuration",
]
