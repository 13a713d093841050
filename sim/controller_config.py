"""The scenario's ``[controller]`` table: overrides of :class:`control.ControllerParams`.

The planner carries the table untouched (``Scenario.controller``); this module checks it
against the parameter dataclasses and applies it. Keys are the field names of
``ControllerParams``; its parameter sets are sub-tables, one per stage of the loop
(``[controller.ik]``, ``[controller.accel]``, ``[controller.com]``, ``[controller.balance]``,
``[controller.contact]``, ``[controller.qp]``). Values by field type:

- numbers (TOML int or float, finite, >= 0) for float fields, ``true``/``false`` for bool fields,
  strings for str fields;
- a table of numbers by joint group for ``ik.acc_limits`` (``acc_limits = { arms = 50.0 }``),
  ``ik.posture_weights`` (``posture_weights = { arms = 1.0 }``), ``accel.ff_filter_s``
  (``ff_filter_s = { arms = 0.01 }``) and ``qp_torque_limits``
  (``qp_torque_limits = { legs = 1.0, arms = 1.0 }``);
- a table of [kp, kd] by PD gain group for ``pd_gains`` (``pd_gains = { arms = [150, 3] }``);
- a list of joint names for ``ik.locked_joints``.

The groups and joints are the robot's (``models.RobotDescription``): with a known
``[robot] name`` the table is checked against that robot too. Every mistake is a one-line
:class:`planner.errors.ScenarioError` naming the file, the key (``controller.ik.w_am``) and
what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

import models
from control.controller import ControllerParams
from control.joints import override_problems
from planner.errors import ScenarioError

if TYPE_CHECKING:
    from planner.scenario import Scenario

#: annotation of the group -> number fields (``IkParams.acc_limits``,
#: ``IkParams.posture_weights``,
#: ``AccelerationParams.ff_filter_s``, ``ControllerParams.qp_torque_limits``)
_GROUP_MAP = "tuple[tuple[str, float], ...]"
#: annotation of the group -> (kp, kd) fields (``ControllerParams.pd_gains``)
_GAIN_MAP = "tuple[tuple[str, float, float], ...]"
#: annotation of the joint-name lists (``IkParams.locked_joints``)
_NAMES = "tuple[str, ...] | None"


def scenario_controller(sc: Scenario, base: ControllerParams | None = None) -> ControllerParams:
    """``base`` (default: the defaults) with the overrides of scenario ``sc``'s
    ``[controller]`` table (see the module docstring)."""
    params = _apply(base or ControllerParams(), sc.controller, "controller", sc.path)
    name = sc.robot.get("name") if isinstance(sc.robot, dict) else None
    if isinstance(name, str) and name in models.list_robots():
        robot = models.get_robot(name)
        problems = override_problems(robot, params)
        if problems:
            key, problem = problems[0]
            raise ScenarioError(sc.path, f"controller.{key}", problem)
    return params


def _apply(params: Any, table: dict[str, Any], name: str, path: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(params)}
    changes: dict[str, Any] = {}
    for key, value in table.items():
        field_name = f"{name}.{key}"
        if key not in fields:
            allowed = ", ".join(sorted(fields))
            raise ScenarioError(path, field_name, f"unknown key; allowed: {allowed}")
        current = getattr(params, key)
        kind = str(fields[key].type)
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise ScenarioError(path, field_name, f"must be a table [{field_name}]")
            changes[key] = _apply(current, value, field_name, path)
        else:
            changes[key] = _value(value, kind, current, field_name, path)
    return dataclasses.replace(params, **changes)


def _number(value: Any, field_name: str, path: str) -> float:
    """Gains, weights, limits and times of the controller: finite and >= 0."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (math.isfinite(value) and value >= 0.0)
    ):
        raise ScenarioError(path, field_name, f"must be a finite number >= 0, got {value!r}")
    return float(value)


def _value(value: Any, kind: str, current: Any, field_name: str, path: str) -> Any:
    if kind == _GROUP_MAP:
        if not isinstance(value, dict):
            raise ScenarioError(
                path, field_name, f"must be a table of numbers by joint group, "
                f"e.g. {{ arms = 50.0 }}, got {value!r}",
            )  # fmt: skip
        return tuple((str(k), _number(v, f"{field_name}.{k}", path)) for k, v in value.items())
    if kind == _GAIN_MAP:
        if not isinstance(value, dict):
            raise ScenarioError(
                path, field_name, f"must be a table of [kp, kd] by gain group, "
                f"e.g. {{ arms = [150.0, 3.0] }}, got {value!r}",
            )  # fmt: skip
        out = []
        for k, v in value.items():
            if not isinstance(v, list) or len(v) != 2:
                raise ScenarioError(path, f"{field_name}.{k}", f"must be [kp, kd], got {v!r}")
            kp, kd = (_number(x, f"{field_name}.{k}", path) for x in v)
            out.append((str(k), kp, kd))
        return tuple(out)
    if kind == _NAMES:
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise ScenarioError(path, field_name, f"must be a list of joint names, got {value!r}")
        return tuple(value)
    if isinstance(current, bool):
        if not isinstance(value, bool):
            raise ScenarioError(path, field_name, f"must be true or false, got {value!r}")
        return value
    if isinstance(current, str):
        if not isinstance(value, str):
            raise ScenarioError(path, field_name, f"must be a string, got {value!r}")
        return value
    return _number(value, field_name, path)
