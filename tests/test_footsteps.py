"""Footsteps: the straight-walk generator and the step length of eq. (18)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import PlannerError
from planner.footsteps import (
    Footstep,
    GroundMotion,
    rot_z,
    step_lengths,
    straight_walk,
    validate_footsteps,
    wrap_angle,
)

PAPER_STEPS = [0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]


@pytest.mark.parametrize("first", ["right", "left"])
def test_paper_walk_layout(first: str) -> None:
    fs = straight_walk(PAPER_STEPS, 0.205, first)
    assert len(fs) == 12
    assert fs[0].foot == first
    assert all(a.foot != b.foot for a, b in zip(fs[:-1], fs[1:], strict=True))
    # initial stance side by side at x = 0, right foot at -spacing/2
    assert fs[0].x == fs[1].x == 0.0
    for f in fs:
        assert f.y == pytest.approx(-0.1025 if f.foot == "right" else 0.1025)
        assert f.yaw == 0.0
    # strides per foot, from each foot's own sequence of placements
    x_first = [f.x for f in fs if f.foot == first]
    x_other = [f.x for f in fs if f.foot != first]
    assert np.diff(x_first)[0] == pytest.approx(0.3)
    assert np.diff(x_other)[0] == pytest.approx(0.7)
    # the last 0.0 brings the feet together; total advance is the sum of the steps
    assert fs[-1].x == pytest.approx(fs[-2].x)
    assert fs[-1].x == pytest.approx(sum(PAPER_STEPS))


def test_step_length_is_forward_distance_in_heading() -> None:
    fs = straight_walk(PAPER_STEPS, 0.205, "right")
    ls = step_lengths(fs)
    assert ls.shape == (12,)
    np.testing.assert_allclose(ls[:-1], np.diff([f.x for f in fs]), atol=1e-15)
    assert ls[-1] == 0.0  # no successor
    # rotating the whole walk about the origin leaves eq. (18) unchanged
    th = 0.7
    c, s = math.cos(th), math.sin(th)
    rot = [Footstep(f.foot, c * f.x - s * f.y, s * f.x + c * f.y, f.yaw + th) for f in fs]
    np.testing.assert_allclose(step_lengths(rot), ls, atol=1e-12)
    # a purely sideways next footstep (in the heading frame) has zero step length
    side = [Footstep("right", 1.0, 0.0, math.pi / 2), Footstep("left", 0.8, 0.0, 0.0)]
    assert step_lengths(side)[0] == pytest.approx(0.0, abs=1e-15)
    back = [Footstep("right", 0.0, 0.0, math.pi), Footstep("left", 0.5, 0.0, 0.0)]
    assert step_lengths(back)[0] == pytest.approx(-0.5)


def test_footstep_pose() -> None:
    f = Footstep("left", 1.0, 2.0, math.pi / 2)
    np.testing.assert_allclose(f.position, [1.0, 2.0, 0.0])
    np.testing.assert_allclose(f.rotation @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)


@pytest.mark.parametrize(
    ("steps", "needle"),
    [
        ([Footstep("right", 0, 0), Footstep("left", 0, 0)], "at least 3"),
        (
            [Footstep("right", 0, 0), Footstep("right", 0, 0), Footstep("left", 0, 0)],
            "footsteps[1].foot",
        ),
        (
            [Footstep("right", 0, 0), Footstep("left", math.nan, 0), Footstep("right", 0, 0)],
            "footsteps[1].x",
        ),
        (
            [Footstep("right", 0, 0), Footstep("middle", 0, 0), Footstep("right", 0, 0)],
            "footsteps[1].foot",
        ),
    ],
)
def test_bad_footsteps(steps: list[Footstep], needle: str) -> None:
    with pytest.raises(PlannerError, match=None) as e:
        validate_footsteps(steps)
    assert needle in str(e.value)


def test_bad_first_foot() -> None:
    with pytest.raises(PlannerError, match="first_foot"):
        straight_walk([0.3], 0.2, "both")


def test_ground_motion_is_a_rigid_motion_about_its_pivot() -> None:
    """Points turn about the pivot's vertical and shift, vectors only turn, heights stay;
    distances between points are kept; ``then`` is the two motions one after the other."""
    rng = np.random.default_rng(3)
    a = GroundMotion(np.array([0.2, -0.1, 0.0]), 0.4, np.array([1.0, 0.5, 0.0]))
    b = GroundMotion(np.array([-0.05, 0.3, 0.0]), -1.1, np.array([-0.2, 0.7, 0.0]))
    p = rng.normal(size=(5, 3))
    np.testing.assert_allclose(a.point(a.pivot), a.pivot + a.shift, atol=1e-15)
    R = rot_z(0.4)
    np.testing.assert_allclose(a.point(p), a.pivot + a.shift + (p - a.pivot) @ R.T, atol=1e-12)
    np.testing.assert_allclose(a.vector(p), p @ R.T, atol=1e-12)
    np.testing.assert_allclose(a.point(p)[:, 2], p[:, 2])
    np.testing.assert_allclose(a.point(p[:, :2]), a.point(p)[:, :2], atol=1e-12)
    d0 = np.linalg.norm(p[1:] - p[:-1], axis=1)
    np.testing.assert_allclose(np.linalg.norm(np.diff(a.point(p), axis=0), axis=1), d0)
    ab = a.then(b)
    np.testing.assert_allclose(ab.point(p), b.point(a.point(p)), atol=1e-12)
    np.testing.assert_allclose(ab.vector(p), b.vector(a.vector(p)), atol=1e-12)
    f = a.footstep(Footstep("left", 0.3, 0.1, 0.2))
    np.testing.assert_allclose((f.x, f.y), a.point(np.array([0.3, 0.1])))
    assert f.yaw == pytest.approx(0.6) and f.foot == "left"
    np.testing.assert_array_equal(GroundMotion().point(p), p)


def test_wrap_angle() -> None:
    for angle, wrapped in ((0.1, 0.1), (math.pi + 0.1, -math.pi + 0.1), (-7.0, -7.0 + 2 * math.pi)):
        assert wrap_angle(angle) == pytest.approx(wrapped)
