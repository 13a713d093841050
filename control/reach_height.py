"""The CoM lowered where the plan takes a leg beyond its reach.

The planner's pendulum keeps one CoM height (eq. (1)). In long steps that height can put an
ankle farther from its hip than the stretched leg reaches (:mod:`control.leg_reach`). The IK
then meets the plan's CoM with the trunk and the arms instead of the legs: it swings the arms
beyond their motors, and with the arms held the trunk tilts by up to 25 deg
(docs/controller.md, "Where the arms' and the torso's torques come from"). People lower their
CoM in long strides instead. :func:`reach_height_offset` does that to a plan before the loop
runs it.

Per tick and leg, with r the hip-to-ankle vector of the plan (:func:`control.leg_reach.
hip_to_ankle`, the hip at its standing offset from the CoM) and L the stretched leg's length,
lowering the CoM by delta lowers the hip by as much, and the hip is within ``margin_m`` of the
leg's length when

    (r_z - delta)^2 + r_x^2 + r_y^2 <= (L - margin)^2,
    delta >= r_z - sqrt((L - margin)^2 - r_x^2 - r_y^2).

The drop is the largest such delta over both legs, clipped to [0, ``max_drop_m``] (0 where
the plan is within reach), widened by a running maximum over 1.5 ``smooth_s`` either side and
then averaged three times over ``smooth_s`` (a box filter each time): the result is at least
the drop at every tick, its acceleration continuous, and it returns to zero where the plan
is within reach for long enough. The drop goes into the plan's CoM as the
vertical part of a :class:`planner.plan.ComOffset` (position, velocity and acceleration);
the dynamics filter (:func:`control.dynamics_filter.filter_plan`) then corrects the
horizontal CoM for the whole-body motion at that height. The planner's pendulum, its ZMPs
and feet are unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from scipy.ndimage import maximum_filter1d, uniform_filter1d

from control.leg_reach import hip_to_ankle, leg_geometry
from planner.plan import ComOffset, Plan

if TYPE_CHECKING:
    from models.description import FootDescription


@dataclass(frozen=True)
class ReachHeightParams:
    """Settings of :func:`reach_height_offset` (the module docstring).

    Attributes:
        max_drop_m: the largest drop of the CoM (m); 0: off, the plan keeps its height.
        margin_m: the hip is kept this much within the stretched leg's length (m).
        smooth_s: width of each of the three box filters (s): the drop starts up to 1.5
            times this before a leg would be beyond its reach, and its vertical acceleration
            stays below about ``max_drop_m`` / ``smooth_s``^2.
    """

    max_drop_m: float = 0.0
    margin_m: float = 0.02
    smooth_s: float = 0.5


def reach_drop(
    model: pin.Model,
    q_ref: np.ndarray,
    feet: Sequence[FootDescription],
    ref: dict[str, np.ndarray],
    dt: float,
    params: ReachHeightParams,
) -> np.ndarray:
    """(N,) the drop of the CoM (m, >= 0) over a plan sampled every ``dt`` as ``ref``
    (``Plan.evaluate``'s ``com``, ``foot_{r,l}_pos`` and ``foot_{r,l}_rot``), for the robot
    ``model`` at its reference configuration ``q_ref`` with legs ``feet`` (right, left)."""
    n = len(ref["com"])
    raw = np.zeros(n)
    for side, foot in zip("rl", feet, strict=True):
        geo = leg_geometry(model, q_ref, foot.leg_joints, foot.sole_frame)
        r = hip_to_ankle(
            geo, ref["com"], ref[f"foot_{side}_pos"], ref[f"foot_{side}_rot"],
            ref["foot_r_rot"], ref["foot_l_rot"],
        )  # fmt: skip
        reach = geo.length - params.margin_m
        horizontal = r[:, 0] ** 2 + r[:, 1] ** 2
        raw = np.maximum(raw, r[:, 2] - np.sqrt(np.maximum(reach**2 - horizontal, 0.0)))
    raw = np.clip(raw, 0.0, params.max_drop_m)
    w = max(int(round(params.smooth_s / dt)), 1)
    drop = maximum_filter1d(raw, 2 * ((3 * w) // 2) + 1, mode="nearest")
    for _ in range(3):
        drop = uniform_filter1d(drop, w, mode="nearest")
    return np.asarray(np.maximum(drop, raw))


def reach_height_offset(
    model: pin.Model,
    q_ref: np.ndarray,
    feet: Sequence[FootDescription],
    plan: Plan,
    dt: float,
    params: ReachHeightParams,
) -> ComOffset | None:
    """The plan's CoM offset with the CoM lowered by :func:`reach_drop` (its own offset, if
    any, plus the drop), a :class:`planner.plan.ComOffset` on the grid of step ``dt`` from 0 to
    the plan's end, for :meth:`planner.plan.Plan.with_com_offset`; None when
    ``params.max_drop_m`` is 0 or the plan is within reach everywhere."""
    if params.max_drop_m <= 0.0:
        return None
    n = int(round(plan.duration / dt)) + 1
    t = np.arange(n) * dt
    drop = reach_drop(model, q_ref, feet, plan.evaluate(t), dt, params)
    if not drop.any():
        return None
    dz = np.zeros((n, 3))
    dz[:, 2] = -drop
    dz_vel = np.asarray(np.gradient(dz, dt, axis=0))
    dz_acc = np.asarray(np.gradient(dz_vel, dt, axis=0))
    if plan.com_offset is None:
        return ComOffset(dt, dz, dz_vel, dz_acc)
    pos, vel, acc = plan.com_offset.at(t)
    return ComOffset(dt, pos + dz, vel + dz_vel, acc + dz_acc)
