"""Pushes applied by the run loop: the scenario's ``[[disturbances]]`` and ``--push``.

A push is a constant world-frame force at the origin of one body of the robot over
[t, t + duration), on the ticks k with t <= k dt < t + duration (``round`` of both ends to
the 1 ms grid, so 0.1 s is 100 ticks). MuJoCo's ``xfrc_applied`` acts at the body's centre of
mass; the force at the origin is that force plus the moment (origin - CoM) x force.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from planner.errors import HeeltoeError, ScenarioError
from planner.scenario import DEFAULT_PUSH_DURATION_S, Disturbance

if TYPE_CHECKING:
    from models.description import RobotDescription

#: the help text of ``heeltoe run --push``
PUSH_FORMAT = "T,FX,FY[,FZ[,DURATION[,BODY]]]"


def parse_push(text: str) -> Disturbance:
    """A ``--push`` argument (s, N, N, N, s, body name) as a push; a one-line HeeltoeError
    naming ``--push`` otherwise. FZ defaults to 0, DURATION to 0.1 s, BODY to the robot's
    upper torso."""
    parts = [p.strip() for p in str(text).split(",")]
    if not 3 <= len(parts) <= 6:
        raise HeeltoeError(f"--push: {text!r}; allowed: {PUSH_FORMAT} (s, N, N, N, s, body)")
    try:
        nums = [float(p) for p in parts[:5]] if len(parts) > 5 else [float(p) for p in parts]
    except ValueError:
        raise HeeltoeError(
            f"--push: {text!r}: not numbers; allowed: {PUSH_FORMAT} (s, N, N, N, s, body)"
        ) from None
    if not all(np.isfinite(nums)):
        raise HeeltoeError(f"--push: {text!r}: numbers must be finite")
    t, fx, fy = nums[0], nums[1], nums[2]
    fz = nums[3] if len(nums) > 3 else 0.0
    duration = nums[4] if len(nums) > 4 else DEFAULT_PUSH_DURATION_S
    body = parts[5] if len(parts) > 5 else None
    if t < 0.0:
        raise HeeltoeError(f"--push: {text!r}: T = {t:g} s; allowed: >= 0")
    if duration <= 0.0:
        raise HeeltoeError(f"--push: {text!r}: DURATION = {duration:g} s; allowed: > 0")
    if body == "":
        raise HeeltoeError(f"--push: {text!r}: BODY is empty; give a body name or leave it out")
    return Disturbance("push", body, t, duration, (fx, fy, fz))


def upper_torso(mj_model: mujoco.MjModel, robot: RobotDescription) -> str:
    """The body that the robot's last torso joint moves (Talos: torso_2_link)."""
    j = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, robot.torso[-1])
    return mujoco.mj_id2name(mj_model, mujoco.mjtObj.mjOBJ_BODY, int(mj_model.jnt_bodyid[j]))


def robot_bodies(mj_model: mujoco.MjModel) -> list[str]:
    """Names of the robot's bodies (every body but the world)."""
    body = mujoco.mjtObj.mjOBJ_BODY
    names = (mujoco.mj_id2name(mj_model, body, b) for b in range(1, mj_model.nbody))
    return [n for n in names if n]


@dataclass(frozen=True)
class Push:
    """A push resolved on a model: ``body_id``, ticks [k_start, k_end), ``force`` (3,) N."""

    disturbance: Disturbance
    body: str
    body_id: int
    k_start: int
    k_end: int
    force: np.ndarray

    def summary(self) -> dict[str, Any]:
        """The summary entry: kind, body, t, duration, force, impulse (as applied)."""
        d = self.disturbance
        n = self.k_end - self.k_start
        return {
            "kind": d.kind,
            "body": self.body,
            "t": d.t,
            "duration": d.duration,
            "force": list(d.force),
            "ticks": n,
            "impulse_Ns": [float(f) for f in self.force * n * 1e-3],
        }


class Pushes:
    """The pushes of one run on one MuJoCo model.

    Args:
        mj_model: the model (bodies, time step).
        robot: ``models.RobotDescription`` (the default body).
        disturbances: scenario and command-line pushes.
        path: the scenario file, for errors; ``fields``: the error field of each push
            (``disturbances[i].body`` or ``--push``).

    Raises:
        ScenarioError: a body the model does not have (one line, listing the bodies).
    """

    def __init__(
        self,
        mj_model: mujoco.MjModel,
        robot: RobotDescription,
        disturbances: tuple[Disturbance, ...] | list[Disturbance],
        path: str = "<pushes>",
        fields: list[str] | None = None,
    ) -> None:
        dt = float(mj_model.opt.timestep)
        default = upper_torso(mj_model, robot)
        self.pushes: list[Push] = []
        for i, d in enumerate(disturbances):
            name = d.body or default
            b = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
            if b <= 0:
                field = fields[i] if fields else f"disturbances[{i}].body"
                allowed = ", ".join(robot_bodies(mj_model))
                raise ScenarioError(path, field, f"unknown body {name!r}; allowed: {allowed}")
            k0 = int(round(d.t / dt))
            k1 = k0 + max(int(round(d.duration / dt)), 1)
            self.pushes.append(Push(d, name, b, k0, k1, np.array(d.force, dtype=float)))
        self._active: set[int] = set()
        self.force = np.zeros(3)
        self.point = np.zeros(3)

    def apply(self, k: int, data: mujoco.MjData) -> None:
        """Set ``data.xfrc_applied`` for tick k (the pushes acting then; zero the others) and
        ``force``, ``point``: the total push force (3,) N and the origin of the first pushed
        body (3,) m, world (zeros when none acts)."""
        if not self.pushes:
            return
        now = {i for i, p in enumerate(self.pushes) if p.k_start <= k < p.k_end}
        if not now and not self._active:
            return
        xfrc = data.xfrc_applied
        for i in self._active - now:
            xfrc[self.pushes[i].body_id] = 0.0
        self.force = np.zeros(3)
        self.point = np.zeros(3)
        bodies: dict[int, np.ndarray] = {}
        for i in sorted(now):
            p = self.pushes[i]
            bodies[p.body_id] = bodies.get(p.body_id, np.zeros(3)) + p.force
            if not self.force.any():
                self.point = data.xpos[p.body_id].copy()
            self.force = self.force + p.force
        for b, f in bodies.items():
            lever = data.xpos[b] - data.xipos[b]
            xfrc[b, :3] = f
            xfrc[b, 3:] = np.cross(lever, f)
        self._active = now

    def summary(self) -> list[dict[str, Any]]:
        """One entry per push (:meth:`Push.summary`)."""
        return [p.summary() for p in self.pushes]
