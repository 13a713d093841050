"""The per-process model cache: one build per (robot, sole) when enabled, none kept when not."""

from __future__ import annotations

import mujoco
import pytest

import models
import scenarios
from planner.scenario import load_scenario
from sim import model_cache


@pytest.fixture()
def cache_on():
    model_cache.enable()
    yield
    model_cache.enable(False)


def test_enabled_builds_once_per_robot_and_sole(cache_on):
    robot = models.get_robot("talos")
    clothoid = load_scenario(scenarios.path("talos_short")).sole
    circular = load_scenario(scenarios.path("talos_short_circular")).sole
    n = model_cache.builds
    a = model_cache.models(robot, clothoid)
    b = model_cache.models(robot, load_scenario(scenarios.path("talos_short")).sole)  # equal sole
    assert a[0] is b[0] and a[1] is b[1] and model_cache.builds == n + 1
    c = model_cache.models(robot, circular)
    assert c[1] is not a[1] and model_cache.builds == n + 2
    # the two soles are different meshes in MuJoCo
    assert c[1].nmeshvert != a[1].nmeshvert or (c[1].mesh_vert != a[1].mesh_vert).any()
    assert isinstance(a[1], mujoco.MjModel) and a[0].nq == 39


def test_disabled_builds_every_time():
    assert not model_cache.enabled()
    robot = models.get_robot("talos")
    sole = load_scenario(scenarios.path("talos_short")).sole
    a, b = model_cache.models(robot, sole), model_cache.models(robot, sole)
    assert a[1] is not b[1] and a[0] is not b[0]
