"""Replay a logged run: the MuJoCo model rebuilt from the log, its states, viewer and video.

The log stores the scenario text; the robot (``[robot] name``) and the sole (``[sole]``) of
that scenario rebuild the same MuJoCo model the run used (``sim.mjmodel``), checked against
the log (qpos/qvel sizes and body names). The ``/sim/state`` states (``qpos``, ``qvel``,
``time``) are then put into an ``MjData`` and ``mj_forward`` gives every body's pose without
re-simulating.

Offscreen video needs an OpenGL back end without a display: EGL (Debian packages
``libegl1`` and ``libegl-mesa0``, present on this machine) is used when ``DISPLAY`` is unset;
``MUJOCO_GL=osmesa`` (package ``libosmesa6``) also works. ``MUJOCO_GL`` must be set before
``mujoco`` is first imported, so the ``replay`` command renders in a fresh process with
``MUJOCO_GL=egl`` when it is unset and there is no display. The MP4 encoder is the ffmpeg
binary shipped in the ``imageio-ffmpeg`` wheel (PyPI).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from sim.log.mcap_log import LogError, RunLog, deferred_sigint, read_log

if TYPE_CHECKING:  # mujoco is imported late: MUJOCO_GL must be set before its first import
    import mujoco


def model_from_log(log: RunLog) -> mujoco.MjModel:
    """The MuJoCo model of the logged run, rebuilt from its scenario (raises LogError)."""
    import models
    from planner.scenario import parse_scenario
    from sim.mjmodel import build_mujoco_model

    if not log.scenario_text:
        raise LogError(f"{log.path}: the log has no scenario text to rebuild the model from")
    sc = parse_scenario(log.scenario_text, log.scenario_path or str(log.path))
    name = str(sc.robot.get("name", log.run.get("robot", "talos")))
    model = build_mujoco_model(models.get_robot(name), sc.sole)
    want = (log.run.get("nq"), log.run.get("nv"), log.run.get("body_names"))
    got = (model.nq, model.nv, [model.body(i).name for i in range(1, model.nbody)])
    if want[0] is not None and want != got:
        raise LogError(
            f"{log.path}: the model rebuilt from the scenario ({name}) does not match the log "
            f"(nq {got[0]} vs {want[0]}, nv {got[1]} vs {want[1]}, or body names differ)"
        )
    return model


@dataclass
class Replay:
    """A log and its model; :meth:`states` sets each logged state into ``data``."""

    log: RunLog
    model: mujoco.MjModel
    data: mujoco.MjData

    @classmethod
    def open(cls, path: str | Path) -> Replay:
        import mujoco

        log = read_log(path)
        if len(log.state_t) == 0:
            raise LogError(f"{path}: the log has no /sim/state messages to replay")
        model = model_from_log(log)
        return cls(log, model, mujoco.MjData(model))

    @property
    def duration_s(self) -> float:
        return float(self.log.state_t[-1] - self.log.state_t[0])

    def set_state(self, i: int) -> mujoco.MjData:
        """Put logged state ``i`` into ``data`` and run ``mj_forward``; returns ``data``."""
        import mujoco

        d = self.data
        d.qpos[:] = self.log.qpos[i]
        d.qvel[:] = self.log.qvel[i]
        d.time = float(self.log.state_t[i])
        mujoco.mj_forward(self.model, d)
        return d

    def states(self) -> Iterator[mujoco.MjData]:
        for i in range(len(self.log.state_t)):
            yield self.set_state(i)

    def index_at(self, t: np.ndarray) -> np.ndarray:
        """Index of the last logged state at or before each time ``t`` (s)."""
        i = np.searchsorted(self.log.state_t, np.asarray(t) + 1e-9, side="right") - 1
        return np.clip(i, 0, len(self.log.state_t) - 1)

    def span(self, start_s: float | None = None, end_s: float | None = None) -> tuple[float, float]:
        """(start, end) simulated times (s) within the log; a one-line LogError when the
        window is empty or outside the logged states."""
        t0, t1 = float(self.log.state_t[0]), float(self.log.state_t[-1])
        a = t0 if start_s is None else float(start_s)
        b = t1 if end_s is None else min(float(end_s), t1)
        if not t0 <= a < b:
            raise LogError(
                f"--start {a:g} s / --end {b:g} s: not a window of the logged states; "
                f"allowed: {t0:g} <= start < end, start < {t1:g} s"
            )
        return a, b

    def frame_times(
        self,
        fps: float,
        slow_motion: float = 1.0,
        start_s: float | None = None,
        end_s: float | None = None,
    ) -> np.ndarray:
        """Simulated times of the video frames from ``start_s`` to ``end_s``: one frame per
        ``1 / (fps * slow_motion)`` simulated seconds (``slow_motion`` 4: a quarter of real
        speed)."""
        a, b = self.span(start_s, end_s)
        step = 1.0 / (fps * slow_motion)
        n = int(np.floor((b - a) / step + 1e-9)) + 1
        return a + np.arange(n) * step


@dataclass(frozen=True)
class CameraView:
    """A replay camera: MuJoCo's tracking camera on the base (``track``), or a free camera
    whose look-at point follows the base's x and y at the height ``lookat_z_m``.

    ``azimuth_deg`` 90 looks along +y (from the robot's right side at a walk along +x);
    ``elevation_deg`` < 0 looks down.
    """

    description: str
    distance_m: float
    azimuth_deg: float
    elevation_deg: float
    lookat_z_m: float = 0.8
    track: bool = False


#: The cameras of ``--camera``; the first is the default.
CAMERAS = {
    "side": CameraView("tracking side view of the whole robot", 3.3, 90.0, -5.0, 0.85),
    "feet": CameraView(
        "close side view of the legs and feet (heel strike, toe-off)", 1.5, 90.0, -8.0, 0.28
    ),  # fmt: skip
    "quarter": CameraView(
        "three-quarter front view, tracking the base", 3.2, 120.0, -12.0, 0.8, track=True
    ),  # fmt: skip
}
DEFAULT_CAMERA = "side"


def camera_view(name: str) -> CameraView:
    """The camera called ``name``; a one-line LogError listing the choices otherwise."""
    try:
        return CAMERAS[name]
    except KeyError:
        raise LogError(f"--camera: {name!r} not allowed; allowed: " + ", ".join(CAMERAS)) from None


def _camera(view: CameraView) -> mujoco.MjvCamera:
    import mujoco

    cam = mujoco.MjvCamera()
    if view.track:
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = 1  # the floating base
    else:
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = view.distance_m
    cam.azimuth = view.azimuth_deg
    cam.elevation = view.elevation_deg
    cam.lookat[:] = (0.0, 0.0, view.lookat_z_m)
    return cam


def _follow(cam: mujoco.MjvCamera, view: CameraView, data: mujoco.MjData) -> None:
    """A free camera's look-at point follows the base (body 1) in x and y."""
    if not view.track:
        cam.lookat[:] = (data.xpos[1, 0], data.xpos[1, 1], view.lookat_z_m)


def render_video(
    replay: Replay,
    out: str | Path,
    *,
    fps: float = 30.0,
    slow_motion: float = 1.0,
    size: tuple[int, int] = (1280, 720),
    start_s: float | None = None,
    end_s: float | None = None,
    camera: str = DEFAULT_CAMERA,
    shadows: bool = False,
) -> int:
    """Render the replay offscreen to an MP4 (H.264); returns the number of frames.

    ``size``: (width, height) pixels; ``camera``: a name of :data:`CAMERAS`; frames from
    ``start_s`` to ``end_s`` (simulated s), ``slow_motion`` times slower than real time.

    Shadows and reflections are off by default: with software OpenGL (Mesa llvmpipe through
    EGL) they make a frame several times slower.
    """
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        raise LogError(
            "--video needs the imageio-ffmpeg package (pip install imageio-ffmpeg)"
        ) from exc
    import mujoco

    out = Path(out)
    if not out.parent.is_dir():
        raise LogError(f"--video {out}: directory {out.parent} does not exist")
    view = camera_view(camera)
    times = replay.frame_times(fps, slow_motion, start_s, end_s)
    m = replay.model
    width, height = size
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), width)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), height)
    try:
        renderer = mujoco.Renderer(m, height=height, width=width)
    except Exception as exc:  # no GL context (no display and no EGL/OSMesa)
        raise LogError(
            f"cannot render offscreen with MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}: {exc}; "
            "install libegl1 libegl-mesa0 (MUJOCO_GL=egl) or libosmesa6 (MUJOCO_GL=osmesa)"
        ) from exc
    cam = _camera(view)
    writer = imageio_ffmpeg.write_frames(
        str(out), (width, height), fps=fps, codec="libx264", pix_fmt_out="yuv420p",
        macro_block_size=1, output_params=["-loglevel", "error"],
    )  # fmt: skip
    writer.send(None)
    n = 0
    try:
        for i in replay.index_at(times):
            d = replay.set_state(int(i))
            _follow(cam, view, d)
            renderer.update_scene(d, camera=cam)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = shadows
            writer.send(np.ascontiguousarray(renderer.render()))
            n += 1
    finally:
        writer.close()
        renderer.close()
    return n


def play_viewer(
    replay: Replay,
    slow_motion: float = 1.0,
    loop: bool = False,
    start_s: float | None = None,
    end_s: float | None = None,
    camera: str = DEFAULT_CAMERA,
) -> None:
    """Play the states from ``start_s`` to ``end_s`` in MuJoCo's interactive viewer,
    ``slow_motion`` times slower than real time, with the ``camera`` view to begin with.

    Without ``loop`` the last state stays on screen until the window is closed. The viewer
    runs in its own thread: it is closed and waited for before returning (leaving while it
    still runs crashes GLFW at interpreter exit).
    """
    import threading

    import mujoco.viewer

    before = set(threading.enumerate())
    deferred = deferred_sigint()  # Ctrl-C while the viewer starts would orphan its UI thread
    deferred.__enter__()
    try:
        viewer = mujoco.viewer.launch_passive(replay.model, replay.data)
    except BaseException:
        deferred.__exit__(None, None, None)
        raise
    ui_threads = set(threading.enumerate()) - before
    view = camera_view(camera)
    a, b = replay.span(start_s, end_s)
    first, last = (int(i) for i in replay.index_at(np.array([a, b])))
    t0 = float(replay.log.state_t[first])
    try:
        deferred.__exit__(None, None, None)  # a Ctrl-C during the start is raised here
        with viewer.lock():  # follow the robot, as the video does
            cam = _camera(view)
            viewer.cam.type, viewer.cam.trackbodyid = cam.type, cam.trackbodyid
            viewer.cam.distance, viewer.cam.azimuth, viewer.cam.elevation = (
                cam.distance, cam.azimuth, cam.elevation,
            )  # fmt: skip
            viewer.cam.lookat[:] = cam.lookat
        while viewer.is_running():
            start = time.perf_counter()
            for i in range(first, last + 1):
                if not viewer.is_running():
                    break
                with viewer.lock():
                    d = replay.set_state(i)
                    _follow(viewer.cam, view, d)
                viewer.sync()
                lag = (replay.log.state_t[i] - t0) * slow_motion - (time.perf_counter() - start)
                if lag > 0:
                    time.sleep(lag)
            while not loop and viewer.is_running():
                time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
        for thread in ui_threads:  # the viewer's UI thread must end before GLFW terminates
            thread.join(timeout=5.0)
