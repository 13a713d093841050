"""``heeltoe replay RUN.mcap [--video OUT.mp4]``: play a logged run.

With a display, the logged MuJoCo states play in MuJoCo's viewer at real time (``--speed``
scales it). With ``--video`` (or without a display) they are rendered offscreen to an MP4:
``MUJOCO_GL=egl`` is chosen when no display exists (Debian ``libegl1`` + ``libegl-mesa0``;
``MUJOCO_GL=osmesa`` needs ``libosmesa6``); encoding uses the ``imageio-ffmpeg`` package.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

from planner.errors import HeeltoeError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "replay",
        help="play a logged run in the MuJoCo viewer, or render it to a video",
        description="Replay the MuJoCo states of an MCAP log (no re-simulation).",
    )
    p.add_argument("log", metavar="RUN.mcap", help="log written by heeltoe run --log")
    p.add_argument("--video", metavar="OUT.mp4", help="render offscreen to this MP4 file")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate")
    p.add_argument("--width", type=int, default=640, help="video width (pixels)")
    p.add_argument("--height", type=int, default=360, help="video height (pixels)")
    p.add_argument(
        "--shadows", action="store_true", help="video: shadows and reflections (~5x slower)"
    )
    p.add_argument("--max-seconds", type=float, help="only the first N simulated seconds")
    p.add_argument("--loop", action="store_true", help="viewer: play again until closed")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.speed <= 0 or args.fps <= 0 or args.width < 16 or args.height < 16:
        raise HeeltoeError("--speed and --fps must be > 0, --width/--height at least 16")
    headless = not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY")
    if args.video and headless and not os.environ.get("MUJOCO_GL"):
        # MuJoCo picks its GL back end when first imported (already done by the CLI): render
        # in a fresh process that has MUJOCO_GL=egl from the start.
        env = {**os.environ, "MUJOCO_GL": "egl"}
        cmd = [sys.executable, "-m", "sim.cli", "replay", *replay_argv(args)]
        return subprocess.run(cmd, env=env, check=False).returncode
    from sim.viewer.replay import Replay, play_viewer, render_video

    replay = Replay.open(args.log)
    if args.video:
        n = render_video(
            replay, args.video, fps=args.fps, speed=args.speed, width=args.width,
            height=args.height, max_s=args.max_seconds, shadows=args.shadows,
        )  # fmt: skip
        print(
            f"wrote {args.video}: {n} frames at {args.fps:g} fps, {replay.duration_s:.2f} s "
            f"simulated at {args.speed:g}x (MUJOCO_GL={os.environ.get('MUJOCO_GL', 'glfw')})"
        )
        return 0
    if headless:
        raise HeeltoeError("no display for the viewer: use --video OUT.mp4 to render offscreen")
    play_viewer(replay, speed=args.speed, loop=args.loop)
    return 0


def replay_argv(args: argparse.Namespace) -> list[str]:
    """The replay options as command-line arguments (for the rendering process)."""
    out = [args.log, "--video", args.video, "--speed", repr(args.speed), "--fps", repr(args.fps)]
    out += ["--width", str(args.width), "--height", str(args.height)]
    if args.max_seconds is not None:
        out += ["--max-seconds", repr(args.max_seconds)]
    if args.shadows:
        out.append("--shadows")
    return out
