"""Cost of MCAP logging and of the live view per control tick.

Run: ``python benchmarks/bench_log.py [--ticks 3000] [--loop-us 300] [--baseline DIR]
[--scenario talos_short]``

Ticks of a real MuJoCo run (Talos standing under PD, tests/log_fixtures.py) are made first,
then:

1. a paced loop doing ``--loop-us`` of busy work per tick (a stand-in for controller + MuJoCo
   step) runs without the logger, with it writing a file, serving the live view (no client,
   not paced) and doing both: prints the wall time, the ratio (the real-time factor kept),
   ``tick()``'s cost in the loop's process (median, p99) and the file's bytes per tick;
2. the writer child's work (message formatting, the SDK's channels, MCAP writer and
   compression) is run in this process on the same frames: its CPU time per tick, for each
   compression, is what logging would cost the loop without the child process;
3. ``/ts`` (JSON) published through the SDK's channel against the ``mcap`` library's writer,
   per message, and the two costs of formatting + publishing in the loop itself;
4. with ``--baseline DIR`` (a checkout of an earlier heeltoe, e.g. a git worktree): that
   checkout's own ``benchmarks/bench_log.py`` with the same ticks and loop, run right after
   in the same invocation, so that both are measured on the same machine load;
5. with ``--scenario NAME``: the real-time factor of ``heeltoe run NAME`` without and with
   ``--log``, and with ``--live --live-fast``.

The machine's load average is printed: the child needs a free core to keep up, and on a
loaded 2-core machine it competes with the loop.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from log_fixtures import standing_ticks, talos  # noqa: E402

import sim.log.mcap_log as ml  # noqa: E402
import sim.log.mcap_writer as mw  # noqa: E402


class _State:
    """A stand-in MjData with the three fields the logger reads at the log rate."""

    def __init__(self, t: float, qpos: np.ndarray, qvel: np.ndarray) -> None:
        self.time, self.qpos, self.qvel = t, qpos, qvel


def make_ticks(n: int):
    out = []
    for rec, d in standing_ticks(n):
        if rec is None:
            break
        out.append((rec, _State(float(d.time), d.qpos.copy(), d.qvel.copy())))
    return out


def _spin(us: float) -> None:
    """Busy work standing in for the controller and the MuJoCo step of one tick."""
    end = time.perf_counter() + us * 1e-6
    while time.perf_counter() < end:
        pass


def _joint_names() -> list[str]:
    from sim.convert import JointMap

    _robot, _sole, m, pm = talos()
    return list(JointMap(m, pm).joint_names)


def _logger(path, compression: str = "zstd", rate_hz: float = 100.0, process=None):
    _robot, _sole, m, _pm = talos()
    return ml.McapLogger(path, mj_model=m, scenario_text="", scenario_path="bench", plan=None,
                         joint_names=_joint_names(), rate_hz=rate_hz, compression=compression,
                         process=process)  # fmt: skip


def bench_paced(ticks, loop_us: float, mode: str, compression: str = "zstd") -> dict[str, float]:
    """The paced loop without and with the logger (wall time, close included); ``mode``:
    "file", "live" (the live view, no client, not paced) or "file+live"."""
    t0 = time.perf_counter()
    for _ in ticks:
        _spin(loop_us)
    bare = time.perf_counter() - t0
    per = np.empty(len(ticks))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "paced.mcap" if "file" in mode else None
        process = ml.WriterProcess(live_port=0) if "live" in mode else None
        log = _logger(path, compression, process=process)
        t0 = time.perf_counter()
        for i, (rec, data) in enumerate(ticks):
            _spin(loop_us)
            a = time.perf_counter()
            log.tick(rec, data)
            per[i] = time.perf_counter() - a
        t1 = time.perf_counter()
        log.close({"ended": "completed"})
        logged = time.perf_counter() - t0
        size = path.stat().st_size if path is not None else 0
    return {
        "bare_s": bare,
        "logged_s": logged,
        "close_s": logged - (t1 - t0),
        "rtf_ratio": bare / logged,
        "tick_median_us": float(np.median(per) * 1e6),
        "tick_p99_us": float(np.percentile(per, 99) * 1e6),
        "bytes_per_tick": size / len(ticks),
    }


class _FrameBuffer:
    """A stand-in :class:`sim.log.mcap_log.WriterProcess` that keeps the frames."""

    closed = False

    def __init__(self) -> None:
        self.buf = io.BytesIO()

    def send(self, kind: int, t_ns: int, payload: bytes, flush: bool = True) -> None:
        self.buf.write(mw._HEADER.pack(kind, len(payload), t_ns) + payload)

    def flush(self) -> None:
        pass

    def close(self, timeout_s: float = 0.0) -> int:
        self.closed = True
        return 0


def bench_writer_inprocess(ticks, compression: str) -> tuple[float, int]:
    """CPU time per tick of the writer child's work run in this process, and the file size."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.mcap"
        frames = _FrameBuffer()
        log = _logger(out, compression, process=frames)
        for rec, data in ticks:
            log.tick(rec, data)
        log.close({"ended": "completed"})
        data = io.BytesIO(frames.buf.getvalue())
        t0 = time.process_time()
        mw._writer_main(mw._Sinks(None), inp=data)
        cpu = time.process_time() - t0
        size = out.stat().st_size
    return cpu / len(ticks) * 1e6, size


def bench_ts_publishing(ticks) -> dict[str, float]:
    """/ts messages: formatting, the SDK's channel (MCAP file, zstd level 1) and the mcap
    library's writer (zstd at its default level), per message."""
    import foxglove
    from foxglove import Channel
    from foxglove.mcap import MCAPCompression, MCAPWriteOptions
    from mcap.writer import CompressionType, Writer

    fields = mw.ts_fields(len(_joint_names()))[mw.TS_TOPIC]
    fmt = mw._TopicFormatter(fields, 0)
    rows = [mw.record_row(rec) for rec, _ in ticks]
    t0 = time.perf_counter()
    texts = [fmt(r).encode() for r in rows]
    format_us = (time.perf_counter() - t0) / len(rows) * 1e6
    schema = mw.ts_message_schema(mw.TS_TOPIC, fields)
    out = {"format_us": format_us}
    with tempfile.TemporaryDirectory() as tmp:
        ctx = foxglove.Context()
        opts = MCAPWriteOptions(compression=MCAPCompression.Zstd, compression_level=mw.ZSTD_LEVEL,
                                compression_threads=0)  # fmt: skip
        w = foxglove.open_mcap(Path(tmp) / "sdk.mcap", context=ctx, writer_options=opts)
        ch = Channel(mw.TS_TOPIC, schema=schema, context=ctx)
        t0 = time.perf_counter()
        for i, text in enumerate(texts):
            ch.log(text, log_time=i * 1_000_000)
        w.close()
        out["sdk_us"] = (time.perf_counter() - t0) / len(texts) * 1e6
        with open(Path(tmp) / "mcap.mcap", "wb") as f:
            wr = Writer(f, compression=CompressionType.ZSTD, chunk_size=1 << 20)
            wr.start()
            sid = wr.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
            cid = wr.register_channel(mw.TS_TOPIC, "json", sid)
            t0 = time.perf_counter()
            for i, text in enumerate(texts):
                wr.add_message(cid, i * 1_000_000, text, i * 1_000_000, i)
            wr.finish()
            out["mcap_us"] = (time.perf_counter() - t0) / len(texts) * 1e6
    t0 = time.perf_counter()
    for rec, _ in ticks:
        mw.record_row(rec)
    out["row_us"] = (time.perf_counter() - t0) / len(ticks) * 1e6
    return out


def bench_run(scenario: str) -> None:
    """Real-time factor of ``heeltoe run`` without and with ``--log``, and with the live view."""
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (
            ("without --log", []),
            ("with --log", ["--log", str(Path(tmp) / "run.mcap")]),
            ("with --live --live-fast", ["--live", "--live-fast", "--live-port", "0"]),
        ):
            out = Path(tmp) / "summary.json"
            cmd = [sys.executable, "-m", "sim.cli", "run", scenario, "--summary", str(out),
                   "--no-progress", *extra]  # fmt: skip
            subprocess.run(cmd, check=False, capture_output=True, cwd=ROOT)
            if not out.exists():
                print(f"  {' '.join(cmd)}: no summary written")
                continue
            rtf = json.loads(out.read_text()).get("real_time_factor")
            out.unlink()
            print(f"  heeltoe run {label}: real-time factor {rtf}")


def bench_baseline(directory: Path, args: argparse.Namespace) -> None:
    """The benchmark of an earlier checkout, with its own modules, on the same ticks/loop."""
    script = directory / "benchmarks" / "bench_log.py"
    if not script.is_file():
        print(f"--baseline {directory}: no benchmarks/bench_log.py there")
        return
    env = {**os.environ, "PYTHONPATH": str(directory)}
    cmd = [sys.executable, str(script), "--ticks", str(args.ticks), "--loop-us",
           str(args.loop_us)]  # fmt: skip
    print(f"baseline: {directory} (its own benchmark and modules):", flush=True)
    proc = subprocess.run(cmd, cwd=directory, env=env, capture_output=True, text=True)
    print("\n".join("  | " + line for line in proc.stdout.splitlines()), flush=True)
    if proc.returncode != 0:
        print(proc.stderr[-2000:])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--loop-us", type=float, default=300.0, help="work per tick of the paced loop")
    ap.add_argument("--baseline", metavar="DIR", type=Path,
                    help="also run the benchmark of an earlier checkout")  # fmt: skip
    ap.add_argument("--scenario", help="also time `heeltoe run SCENARIO` without/with --log")
    args = ap.parse_args()
    print(f"making {args.ticks} ticks of a standing Talos in MuJoCo ...", flush=True)
    ticks = make_ticks(args.ticks)
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for mode in ("file", "live", "file+live"):
        p = bench_paced(ticks, args.loop_us, mode)
        print(f"[{mode}] paced loop, {args.loop_us:g} us of work per tick, {args.ticks} ticks:")
        print(
            f"  bare {p['bare_s']:.2f} s; with logger {p['logged_s']:.2f} s "
            f"(close {p['close_s']:.2f} s): real-time factor kept x {p['rtf_ratio']:.2f}"
        )
        size = f"; file {p['bytes_per_tick']:.0f} B per tick" if "file" in mode else ""
        print(
            f"  tick() in the loop's process: median {p['tick_median_us']:.1f} us, "
            f"p99 {p['tick_p99_us']:.1f} us{size}"
        )
    for comp in ("zstd", "lz4"):
        cpu, size = bench_writer_inprocess(ticks, comp)
        print(f"[{comp}] the writer child's work in this process: {cpu:.1f} us CPU per tick, "
              f"file {size / len(ticks):.0f} B per tick")  # fmt: skip
    ts = bench_ts_publishing(ticks)
    print(
        f"/ts per message: row {ts['row_us']:.1f} us, JSON formatting {ts['format_us']:.1f} us; "
        f"publishing: SDK channel {ts['sdk_us']:.1f} us, mcap writer {ts['mcap_us']:.1f} us; "
        f"in the loop without the child: {ts['row_us'] + ts['format_us'] + ts['sdk_us']:.1f} us"
    )
    print(f"load average: {os.getloadavg()[0]:.2f}", flush=True)
    if args.baseline:
        bench_baseline(args.baseline.resolve(), args)
    if args.scenario:
        bench_run(args.scenario)
    return 0


if __name__ == "__main__":
    sys.exit(main())
