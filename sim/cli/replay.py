"""``heeltoe replay RUN.mcap [--video OUT.mp4 | --live]``: play a logged run.

With a display, the logged MuJoCo states play in MuJoCo's viewer at real time
(``--slow-motion`` slows it). With ``--video`` (or without a display) they are rendered
offscreen to an MP4: ``MUJOCO_GL=egl`` is chosen when no display exists (Debian ``libegl1`` +
``libegl-mesa0``; ``MUJOCO_GL=osmesa`` needs ``libosmesa6``); encoding uses the
``imageio-ffmpeg`` package. With ``--live`` the log's messages are served to Foxglove over
its WebSocket protocol on 127.0.0.1 (:func:`sim.viewer.live.serve_log`).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

from planner.errors import HeeltoeError

#: Smallest video side (pixels).
MIN_SIDE = 16


def register(subparsers: argparse._SubParsersAction) -> None:
    from sim.viewer.replay import CAMERAS, DEFAULT_CAMERA

    p = subparsers.add_parser(
        "replay",
        help="play a logged run in the MuJoCo viewer, render it to a video, or serve it live",
        description="Replay the MuJoCo states of an MCAP log (no re-simulation): in MuJoCo's "
        "viewer, offscreen to an MP4 (--video), or live to Foxglove (--live).",
    )
    p.add_argument("log", metavar="RUN.mcap", help="log written by heeltoe run --log")
    p.add_argument("--video", metavar="OUT.mp4", help="render offscreen to this MP4 file")
    p.add_argument(
        "--camera",
        default=DEFAULT_CAMERA,
        choices=list(CAMERAS),
        help="video and viewer camera: "
        + "; ".join(f"{name}: {view.description}" for name, view in CAMERAS.items())
        + f" (default {DEFAULT_CAMERA})",
    )
    p.add_argument("--start", metavar="S", type=float, help="from this simulated time (s)")
    p.add_argument("--end", metavar="S", type=float, help="up to this simulated time (s)")
    p.add_argument(
        "--size", metavar="WxH", default="1280x720", help="video size in pixels (default 1280x720)"
    )
    p.add_argument(
        "--slow-motion",
        metavar="FACTOR",
        type=float,
        default=1.0,
        help="play FACTOR times slower than real time (default 1; 4: a quarter of real speed, "
        "0.5: twice as fast)",
    )
    p.add_argument("--fps", type=float, default=30.0, help="video frame rate")
    p.add_argument(
        "--shadows",
        action="store_true",
        help="video: shadows and reflections (several times slower)",
    )
    p.add_argument("--loop", action="store_true", help="viewer: play again until closed")
    # live view (sim.viewer.live)
    p.add_argument(
        "--live",
        action="store_true",
        help="serve the log live to Foxglove (WebSocket on 127.0.0.1; waits for a client)",
    )
    p.add_argument(
        "--live-port",
        metavar="PORT",
        type=int,
        default=None,
        help="port of the live view (default 8765; 0: a free port)",
    )
    p.set_defaults(func=run)


def parse_size(text: str) -> tuple[int, int]:
    """``"640x360"`` -> (640, 360); a one-line HeeltoeError otherwise."""
    parts = text.lower().split("x")
    try:
        w, h = (int(v) for v in parts)
    except ValueError:
        w = h = -1
    if len(parts) != 2 or w < MIN_SIDE or h < MIN_SIDE:
        raise HeeltoeError(
            f"--size: {text!r} not allowed; allowed: WIDTHxHEIGHT with both >= {MIN_SIDE} "
            "pixels, e.g. 1280x720"
        )
    return w, h


def run(args: argparse.Namespace) -> int:
    if not args.slow_motion > 0 or not args.fps > 0:
        raise HeeltoeError("--slow-motion and --fps must be > 0")
    size = parse_size(args.size)
    if args.live:
        return serve(args)
    if args.live_port is not None:
        raise HeeltoeError("--live-port needs --live")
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
            replay, args.video, fps=args.fps, slow_motion=args.slow_motion, size=size,
            start_s=args.start, end_s=args.end, camera=args.camera, shadows=args.shadows,
        )  # fmt: skip
        a, b = replay.span(args.start, args.end)
        print(
            f"wrote {args.video}: {n} frames at {args.fps:g} fps, {size[0]}x{size[1]}, "
            f"{args.camera} camera, t = {a:.2f} .. {b:.2f} s simulated, slow motion "
            f"x{args.slow_motion:g} (MUJOCO_GL={os.environ.get('MUJOCO_GL', 'glfw')})"
        )
        return 0
    if headless:
        raise HeeltoeError("no display for the viewer: use --video OUT.mp4 to render offscreen")
    play_viewer(replay, slow_motion=args.slow_motion, loop=args.loop, start_s=args.start,
                end_s=args.end, camera=args.camera)  # fmt: skip
    return 0


def serve(args: argparse.Namespace) -> int:
    """``--live``: the log served to Foxglove, ``--slow-motion`` times slower than real time."""
    from sim.viewer.live import DEFAULT_PORT, serve_log

    for flag in ("video", "start", "end"):
        if getattr(args, flag) is not None:
            raise HeeltoeError(f"--{flag} applies to the video and the viewer, not to --live")
    port = DEFAULT_PORT if args.live_port is None else args.live_port
    serve_log(args.log, port, speed=1.0 / args.slow_motion)
    return 0


def replay_argv(args: argparse.Namespace) -> list[str]:
    """The replay options as command-line arguments (for the rendering process)."""
    out = [args.log, "--video", args.video, "--slow-motion", repr(args.slow_motion)]
    out += ["--fps", repr(args.fps), "--size", args.size, "--camera", args.camera]
    for flag in ("start", "end"):
        if getattr(args, flag) is not None:
            out += [f"--{flag}", repr(getattr(args, flag))]
    if args.shadows:
        out.append("--shadows")
    return out
