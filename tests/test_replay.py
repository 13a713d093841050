"""Replay: the model rebuilt from the log and the logged states reproduce the logged poses;
the offscreen video has the frames asked for and shows the robot moving."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from log_fixtures import stand, stand_old_format, talos, walk_log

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


def _render(path, out, *extra):
    """``heeltoe replay PATH --video OUT ...`` without a display (EGL); the frames read back."""
    import os

    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")  # the MP4 encoder (ffmpeg)
    cmd = [sys.executable, "-m", "sim.cli", "replay", str(path), "--video", str(out), *extra]
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "MUJOCO_GL=egl" in proc.stdout
    reader = imageio_ffmpeg.read_frames(str(out))
    w, h = next(reader)["size"]
    return [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader], proc.stdout


def test_video_window_size_slow_motion_and_cameras(tmp_path):
    """--start/--end and --slow-motion set the frames (one per 1 / (fps x slow) simulated
    seconds), --size the pixels; the default side view and the quarter view show the
    walking robot differently, and the side view follows it (the frames are not blank and
    the floor moves under it)."""
    path, _summary = walk_log()
    fps, slow = 5.0, 2.0
    side, out = _render(path, tmp_path / "side.mp4", "--fps", str(fps), "--size", "160x96",
                        "--start", "1.0", "--end", "2.5", "--slow-motion", str(slow))  # fmt: skip
    assert side[0].shape == (96, 160, 3)
    assert len(side) == int(1.5 * fps * slow) + 1  # t = 1.0, 1.1, ..., 2.5 s
    assert "side camera, t = 1.00 .. 2.50 s simulated, slow motion x2" in out
    assert all(f.std() > 10 for f in side)  # not blank
    assert np.abs(side[0].astype(int) - side[-1].astype(int)).mean() > 2  # the robot walked
    quarter, _ = _render(path, tmp_path / "quarter.mp4", "--fps", str(fps), "--size",
                         "160x96", "--start", "1.0", "--end", "2.5", "--slow-motion",
                         str(slow), "--camera", "quarter")  # fmt: skip
    assert len(quarter) == len(side)
    assert np.abs(side[0].astype(int) - quarter[0].astype(int)).mean() > 10  # another view


def test_video_frame_times_follow_the_window():
    from sim.viewer.replay import Replay

    replay = Replay.open(walk_log()[0])
    times = replay.frame_times(10.0, 4.0, 0.5, 1.0)
    np.testing.assert_allclose(times, 0.5 + np.arange(21) * 0.025)
    assert len(replay.frame_times(30.0)) == int(replay.duration_s * 30 + 1e-9) + 1
    with pytest.raises(LogError, match="--start 9 s"):
        replay.frame_times(30.0, 1.0, 9.0)


def test_bad_video_options_are_one_line_errors(tmp_path, capsys):
    from sim.cli import main

    path = tmp_path / "s.mcap"
    stand(path, 20)
    for extra, msg in [
        (["--size", "640"], "--size: '640' not allowed"),
        (["--size", "8x8"], "--size: '8x8' not allowed"),
        (["--slow-motion", "0"], "--slow-motion and --fps must be > 0"),
        (["--live", "--start", "1"], "--start applies to the video and the viewer"),
        (["--live-port", "1"], "--live-port needs --live"),
    ]:
        assert main(["replay", str(path), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert msg in err and len(err.splitlines()) == 1, err


def test_old_logs_replay(tmp_path):
    """A log in the layout written before the SDK replays: the model rebuilt from its
    scenario, its states (``t``) giving its JSON /tf poses."""
    path = tmp_path / "old.mcap"
    stand_old_format(path, 60)
    replay = Replay.open(path)
    assert len(replay.log.state_t) == 7
    for i, d in enumerate(replay.states()):
        np.testing.assert_allclose(d.xpos[1:], replay.log.tf_pos[i], rtol=0, atol=1e-12)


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
    import select
    import shutil
    import signal
    import time

    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    path = tmp_path / "s.mcap"
    stand(path, 200)
    # Xvfb picks a free display itself and writes its number to the pipe once it accepts
    # clients, so the viewer never starts before the server (or on a display in use).
    read_fd, write_fd = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "800x600x24"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            pass_fds=(write_fd,))  # fmt: skip
    os.close(write_fd)
    try:
        with os.fdopen(read_fd) as ready:
            readable, _, _ = select.select([ready], [], [], 60.0)
            number = ready.readline().strip() if readable else ""
        if not number.isdigit():  # no X server here to test the viewer on
            pytest.skip(f"Xvfb gave no display within 60 s (exit status {xvfb.poll()})")
        display = f":{number}"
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
