"""Cost of MCAP logging per control tick.

Run: ``python benchmarks/bench_log.py [--ticks 3000] [--loop-us 300]``

Ticks of a real MuJoCo run (Talos standing under PD, tests/log_fixtures.py) are made first,
then:

1. a paced loop doing ``--loop-us`` of busy work per tick (a stand-in for controller + MuJoCo
   step) runs without and with :class:`sim.log.mcap_log.McapLogger`: prints the wall time of
   both, their ratio (the real-time factor kept with logging), and ``tick()``'s cost in the
   loop's process (median, p99);
2. the writer child's work (JSON formatting + mcap writer + compression) is run in this
   process on the same frames: its CPU time per tick is what logging would cost the loop
   without the child process (the baseline), for each compression;
3. with ``--scenario FILE`` (once ``heeltoe run`` exists): the real-time factor of
   ``heeltoe run FILE`` without and with ``--log``.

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


def bench_paced(ticks, rate_hz: float, loop_us: float, compression: str) -> dict[str, float]:
    """The paced loop without and with the logger (wall time, close included)."""
    _robot, _sole, m, _pm = talos()
    t0 = time.perf_counter()
    for _ in ticks:
        _spin(loop_us)
    bare = time.perf_counter() - t0
    per = np.empty(len(ticks))
    with tempfile.TemporaryDirectory() as tmp:
        log = ml.McapLogger(Path(tmp) / "paced.mcap", mj_model=m, scenario_text="",
                            scenario_path="bench", plan=None, joint_names=_joint_names(),
                            rate_hz=rate_hz, compression=compression)  # fmt: skip
        t0 = time.perf_counter()
        for i, (rec, data) in enumerate(ticks):
            _spin(loop_us)
            a = time.perf_counter()
            log.tick(rec, data)
            per[i] = time.perf_counter() - a
        t1 = time.perf_counter()
        log.close({"ended": "completed"})
        logged = time.perf_counter() - t0
        size = (Path(tmp) / "paced.mcap").stat().st_size
    return {
        "bare_s": bare,
        "logged_s": logged,
        "close_s": logged - (t1 - t0),
        "rtf_ratio": bare / logged,
        "tick_median_us": float(np.median(per) * 1e6),
        "tick_p99_us": float(np.percentile(per, 99) * 1e6),
        "bytes_per_tick": size / len(ticks),
    }


def _frames(ticks, rate_hz: float, compression: str) -> bytes:
    """The byte stream McapLogger sends to its child for these ticks."""
    import mujoco

    _robot, _sole, m, _pm = talos()
    buf = io.BytesIO()
    log = object.__new__(ml.McapLogger)  # a logger whose pipe is this buffer

    def send(kind: int, t_ns: int, payload: bytes) -> None:
        buf.write(ml._HEADER.pack(kind, len(payload), t_ns) + payload)

    log._send = send
    log.__dict__.update(
        _closed=False, _last_t=-1.0, n_ticks=0, rate_hz=rate_hz, _last_state_k=-1,
        _last_state_ns=-1, _mj_model=m, _kin_data=mujoco.MjData(m), path="bench",
        joint_names=_joint_names(),
    )  # fmt: skip
    log._row_len = sum(f.size for fs in ml.ts_fields(len(log.joint_names)).values() for f in fs)
    setup = {"compression": compression, "n_joints": len(log.joint_names),
             "body_names": ml.body_names(m), "nq": m.nq, "nv": m.nv, "metadata": {}}  # fmt: skip
    send(ml._SETUP, 0, json.dumps(setup).encode())
    for rec, data in ticks:
        log.tick(rec, data)
    send(ml._FINISH, 0, b"{}")
    return buf.getvalue()


def bench_writer_inprocess(ticks, rate_hz: float, compression: str) -> float:
    """CPU time per tick of the writer child's work, run in this process."""
    data = _frames(ticks, rate_hz, compression)
    with tempfile.TemporaryDirectory() as tmp:
        frames = Path(tmp) / "frames.bin"
        frames.write_bytes(data)
        fd = os.open(Path(tmp) / "out.mcap", os.O_WRONLY | os.O_CREAT)
        stdin = sys.stdin
        try:
            sys.stdin = open(frames)  # noqa: SIM115 (the writer reads sys.stdin.buffer)
            t0 = time.process_time()
            mw._writer_main(fd)
            cpu = time.process_time() - t0
        finally:
            sys.stdin.close()
            sys.stdin = stdin
    return cpu / len(ticks) * 1e6


def bench_run(scenario: str) -> None:
    """Real-time factor of ``heeltoe run`` without and with ``--log``."""
    with tempfile.TemporaryDirectory() as tmp:
        for extra in ([], ["--log", str(Path(tmp) / "run.mcap")]):
            out = Path(tmp) / "summary.json"
            cmd = ["heeltoe", "run", scenario, "--summary", str(out), *extra]
            subprocess.run(cmd, check=False, capture_output=True)
            if not out.exists():
                print(f"  {' '.join(cmd)}: no summary written")
                continue
            rtf = json.loads(out.read_text()).get("real_time_factor")
            print(f"  heeltoe run {'with' if extra else 'without'} --log: real-time factor {rtf}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--loop-us", type=float, default=300.0, help="work per tick of the paced loop")
    ap.add_argument("--scenario", help="also time `heeltoe run SCENARIO` without/with --log")
    args = ap.parse_args()
    print(f"making {args.ticks} ticks of a standing Talos in MuJoCo ...", flush=True)
    ticks = make_ticks(args.ticks)
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for comp in ("zstd", "lz4"):
        p = bench_paced(ticks, args.rate_hz, args.loop_us, comp)
        cpu = bench_writer_inprocess(ticks, args.rate_hz, comp)
        print(f"[{comp}] paced loop, {args.loop_us:g} us of work per tick, {args.ticks} ticks:")
        print(
            f"  bare {p['bare_s']:.2f} s; with logger {p['logged_s']:.2f} s "
            f"(close {p['close_s']:.2f} s): real-time factor kept x {p['rtf_ratio']:.2f}"
        )
        print(
            f"  tick() in the loop's process: median {p['tick_median_us']:.1f} us, "
            f"p99 {p['tick_p99_us']:.1f} us; file {p['bytes_per_tick']:.0f} B per tick"
        )
        print(f"  baseline (writer's work in-process): {cpu:.1f} us CPU per tick; "
              f"ratio tick() median / baseline {p['tick_median_us'] / cpu:.2f}")  # fmt: skip
    if args.scenario:
        bench_run(args.scenario)
    return 0


if __name__ == "__main__":
    sys.exit(main())
