"""Replay: the model rebuilt from the log and the logged states reproduce the logged poses;
the offscreen video has the frames asked for and shows the robot moving."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from log_fixtures import stand, talos, walk_log

from sim.log.mcap_log import LogError, McapLogger, read_log
from sim.viewer.replay import Replay


def _quat_close(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|<a, b>| per row: 1 for the same rotation (q and -q are the same rotation)."""
    return np.abs(np.sum(a * b, axis=-1))


@pytest.mark.parametrize("which", ["standing", "walking"])
def test_replayed_states_give_the_logged_body_poses(tmp_path, which):
    if which == "standing":
        path = tmp_path / "stand.mcap"
        stand(path, 120)
    else:
        path, _summary = walk_log()
    replay = Replay.open(path)
    log = replay.log
    assert replay.model.nq == log.qpos.shape[1]
    np.testing.assert_allclose(log.tf_t, log.state_t, rtol=0, atol=1e-12)
    for i, d in enumerate(replay.states()):
        np.testing.assert_allclose(d.xpos[1:], log.tf_pos[i], rtol=0, atol=2e-9)
        np.testing.assert_allclose(_quat_close(d.xquat[1:], log.tf_quat[i]), 1.0, atol=1e-9)
    if which == "walking":  # the robot really moved: the replay is not of one pose
        base = log.tf_pos[:, 0, :]
        assert base[-1, 0] - base[0, 0] > 0.1


def test_video_has_the_frames_and_shows_motion(tmp_path):
    # the MP4 encoder (ffmpeg in the imageio-ffmpeg wheel) is an optional dependency
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    path, _summary = walk_log()
    out = tmp_path / "walk.mp4"
    fps, max_s = 5.0, 3.0
    cmd = [sys.executable, "-m", "sim.cli", "replay", str(path), "--video", str(out),
           "--fps", str(fps), "--width", "192", "--height", "128",
           "--max-seconds", str(max_s)]  # fmt: skip
    env = {k: v for k, v in __import__("os").environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "MUJOCO_GL=egl" in proc.stdout
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (192, 128)
    frames = [np.frombuffer(f, np.uint8).reshape(128, 192, 3) for f in reader]
    assert len(frames) == int(max_s * fps) + 1  # t = 0, 0.2, ..., 3.0 s
    assert all(f.std() > 10 for f in frames)  # not blank
    # the camera tracks the base: the floor pattern moves under the walking robot
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 2


def test_log_without_states_or_scenario_is_a_clear_error(tmp_path):
    _robot, _sole, m, _pm = talos()
    path = tmp_path / "empty.mcap"
    with McapLogger(path, mj_model=m, scenario_text="", scenario_path="none", plan=None,
                    joint_names=[]) as log:  # fmt: skip
        log.close({"ended": "completed"})
    with pytest.raises(LogError, match="no /sim/state"):
        Replay.open(path)
    assert read_log(path).summary["ended"] == "completed"


def test_viewer_without_display_says_to_use_video(tmp_path):
    path = tmp_path / "s.mcap"
    stand(path, 20)
    env = {k: v for k, v in __import__("os").environ.items() if k != "DISPLAY"}
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "replay", str(path)],
                          capture_output=True, text=True, env=env, check=False)  # fmt: skip
    assert proc.returncode == 2
    assert "--video" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert Path(path).exists()


def test_viewer_plays_and_exits_cleanly_under_xvfb(tmp_path):
    """With a display (a virtual X server where Xvfb is installed) the viewer opens, shows
    the robot, and Ctrl-C closes it without crashing GLFW."""
    import os
    import shutil
    import signal
    import time

    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    path = tmp_path / "s.mcap"
    stand(path, 200)
    display = f":{90 + os.getpid() % 100}"
    xvfb = subprocess.Popen(["Xvfb", display, "-screen", "0", "800x600x24"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        time.sleep(1.0)
        env = {**os.environ, "DISPLAY": display}
        env.pop("MUJOCO_GL", None)
        cmd = [sys.executable, "-m", "sim.cli", "replay", str(path)]
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)  # fmt: skip
        try:
            from PIL import ImageGrab

            shot = None
            for _ in range(120):  # wait for the window to show something
                time.sleep(0.25)
                shot = np.asarray(ImageGrab.grab(xdisplay=display).convert("L"))
                if shot.std() > 20 or proc.poll() is not None:
                    break
            assert proc.poll() is None, proc.communicate()[1]
            assert shot is not None and shot.std() > 20  # the viewer drew a scene
            proc.send_signal(signal.SIGINT)
            _out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 0, err[-2000:]
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=10)
