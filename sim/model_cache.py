"""Per-process cache of the MuJoCo and Pinocchio models, for processes that run many walks.

A sweep worker runs one walk after another with the same robot and sole; building the MuJoCo
model (URDF -> MjSpec -> compile, ~0.1-0.3 s) and the Pinocchio model for each of them repeats
the same work. After :func:`enable`, :class:`sim.runner.Simulation` takes its models from
here: built once per (robot, sole) and process, then shared read-only (nothing in the run
loop writes to either model; each Simulation makes its own ``MjData`` and Pinocchio ``Data``).
Off by default, so a single ``heeltoe run`` builds its models as before.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco
    import pinocchio as pin

    from models.description import RobotDescription
    from planner.sole import SoleProfile

_enabled = False
_models: dict[tuple[RobotDescription, SoleProfile], tuple[pin.Model, mujoco.MjModel]] = {}
#: number of (Pinocchio, MuJoCo) model pairs this process has built through :func:`models`
builds = 0


def enable(on: bool = True) -> None:
    """Turn the cache on (or off, which also empties it)."""
    global _enabled
    _enabled = on
    if not on:
        _models.clear()


def enabled() -> bool:
    return _enabled


def models(robot: RobotDescription, sole: SoleProfile) -> tuple[pin.Model, mujoco.MjModel]:
    """(Pinocchio model, MuJoCo model) of ``robot`` (``models.RobotDescription``) with ``sole``
    (``planner.sole.SoleProfile``); cached per process when :func:`enable` was called."""
    global builds
    key = (robot, sole)
    if _enabled and key in _models:
        return _models[key]
    import models as robot_models
    from sim.mjmodel import build_mujoco_model

    pair = (robot_models.build_pinocchio(robot), build_mujoco_model(robot, sole))
    builds += 1
    if _enabled:
        _models[key] = pair
    return pair
