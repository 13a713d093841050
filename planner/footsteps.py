"""Footsteps: the planner's input, and the step length of eq. (18).

A walk is a global, alternating sequence of footsteps. Footsteps 0 and 1 are the initial
stance (one per foot); footstep 2 is where the foot of footstep 0 lands first, and so on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from planner.errors import PlannerError

Foot = Literal["right", "left"]

FOOTS: tuple[Foot, Foot] = ("right", "left")
"""Foot labels; arrays indexed by foot use 0 = right, 1 = left."""


def other_foot(foot: Foot) -> Foot:
    """The other foot's label."""
    return "left" if foot == "right" else "right"


def rot_z(yaw: float | np.ndarray) -> np.ndarray:
    """Rotation about z by ``yaw`` (rad): (..., 3, 3)."""
    yaw = np.asarray(yaw, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    z, o = np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class GroundMotion:
    """A rigid motion of the ground plane: a rotation by ``yaw`` about the vertical through
    ``pivot``, then a translation by ``shift``; heights are unchanged.

    Points move as p -> pivot + shift + R_z(yaw) (p - pivot), vectors (velocities,
    displacements) as v -> R_z(yaw) v. A replan that re-anchors the reference on a measured
    foot moves the old reference by one (``planner.replan``).

    Attributes:
        shift: (3,) translation (m, z = 0).
        yaw: rotation about z (rad).
        pivot: (3,) a point on the rotation's axis (m, z = 0).
    """

    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0
    pivot: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def vector(self, v: np.ndarray) -> np.ndarray:
        """``v`` (..., 2) or (..., 3) rotated about z (a new array)."""
        v = np.array(v, dtype=float)
        if self.yaw:
            v[..., :2] = v[..., :2] @ rot_z(self.yaw)[:2, :2].T
        return v

    def point(self, p: np.ndarray) -> np.ndarray:
        """``p`` (..., 2) or (..., 3) moved (a new array)."""
        p = np.asarray(p, dtype=float)
        n = p.shape[-1]
        return self.pivot[:n] + self.shift[:n] + self.vector(p - self.pivot[:n])

    def footstep(self, f: Footstep) -> Footstep:
        """The footstep moved: its position as a point, its yaw turned."""
        x, y = self.point(np.array([f.x, f.y]))
        return replace(f, x=float(x), y=float(y), yaw=f.yaw + self.yaw)

    def then(self, other: GroundMotion) -> GroundMotion:
        """This motion followed by ``other``, as one motion (pivot at the origin)."""
        origin = np.zeros(3)
        moved = other.point(self.point(origin))
        moved[2] = 0.0
        return GroundMotion(moved, self.yaw + other.yaw, origin)


@dataclass(frozen=True)
class Footstep:
    """One foothold on level ground.

    Attributes:
        foot: ``"right"`` or ``"left"``.
        x, y: position of the footbase (sole-frame origin projected on the ground) (m).
        yaw: heading about the world z axis (rad).
    """

    foot: Foot
    x: float
    y: float
    yaw: float = 0.0

    @property
    def position(self) -> np.ndarray:
        """(3,) position on the ground, z = 0."""
        return np.array([self.x, self.y, 0.0])

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) orientation ``R_z(yaw)``."""
        return rot_z(self.yaw)


def validate_footsteps(footsteps: Sequence[Footstep]) -> tuple[Footstep, ...]:
    """Check a footstep sequence and return it as a tuple.

    Raises:
        PlannerError: fewer than 3 footsteps, an unknown foot label, one foot twice in a row,
            or a non-finite coordinate.
    """
    steps = tuple(footsteps)
    if len(steps) < 3:
        raise PlannerError(f"footsteps: need at least 3 (2 initial + 1 step), got {len(steps)}")
    for j, f in enumerate(steps):
        if f.foot not in FOOTS:
            raise PlannerError(f"footsteps[{j}].foot: {f.foot!r}; allowed: right, left")
        for name in ("x", "y", "yaw"):
            v = getattr(f, name)
            try:
                ok = math.isfinite(float(v))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise PlannerError(f"footsteps[{j}].{name}: {v!r} is not a finite number")
        if j > 0 and f.foot == steps[j - 1].foot:
            raise PlannerError(f"footsteps[{j}].foot: {f.foot} twice in a row; feet must alternate")
    return steps


def straight_walk(
    step_lengths: Sequence[float], lateral_spacing: float, first_foot: Foot = "right"
) -> tuple[Footstep, ...]:
    """Footsteps of a straight walk along +x.

    The feet start side by side at x = 0, y = -spacing/2 (right) and +spacing/2 (left).
    Footstep 0 is ``first_foot``'s initial placement (that foot moves first), footstep 1 the
    other foot's. Footstep j + 2 is placed ``step_lengths[j]`` ahead of footstep j + 1, so a
    trailing 0.0 brings the feet together.

    Args:
        step_lengths: (n_steps,) forward distances (m), one per step.
        lateral_spacing: distance between the feet across the walk (m).
        first_foot: ``"right"`` or ``"left"``.

    Returns:
        ``2 + n_steps`` footsteps, alternating feet, yaw 0.
    """
    if first_foot not in FOOTS:
        raise PlannerError(f"first_foot: {first_foot!r}; allowed: right, left")
    half = 0.5 * float(lateral_spacing)
    side = {"right": -half, "left": half}
    foot = first_foot
    steps = [
        Footstep(foot, 0.0, side[foot]),
        Footstep(other_foot(foot), 0.0, side[other_foot(foot)]),
    ]
    x = 0.0
    for length in step_lengths:
        x += float(length)
        foot = other_foot(steps[-1].foot)
        steps.append(Footstep(foot, x, side[foot]))
    return validate_footsteps(steps)


def step_lengths(footsteps: Sequence[Footstep]) -> np.ndarray:
    """Step length ``l_s`` of eq. (18) for every global footstep s.

    ``l_s`` is the forward distance from footstep s to footstep s + 1, measured along
    footstep s's heading. The last footstep has no successor: ``l_{n-1} = 0``.

    Returns:
        (n,) metres.
    """
    p = np.array([[f.x, f.y] for f in footsteps], dtype=float)
    yaw = np.array([f.yaw for f in footsteps], dtype=float)
    out = np.zeros(len(footsteps))
    dp = p[1:] - p[:-1]
    # eq. (18): l_s = [1 0 0] R_z(theta_s)^T (p_{s+1} - p_s)
    out[:-1] = np.cos(yaw[:-1]) * dp[:, 0] + np.sin(yaw[:-1]) * dp[:, 1]
    return out
