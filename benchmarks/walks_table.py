"""What Talos walks: runs shipped scenarios through ``heeltoe run`` and prints a Markdown table.

    python -W ignore benchmarks/walks_table.py [NAME ...] [--workers 2] [--update README.md]
        [--no-replan] [--set NAME=VALUE ...]

Each scenario runs exactly as ``heeltoe run NAME`` runs it (:func:`sim.run.run_scenario`),
in a process of its own (``--workers`` at a time). The table has, per scenario: how the run
ended, the longest step, the peak and mean speed, the support-foot ZMP RMS error in the sole
frame and in the world, the weight RMS error, and per joint group the share of ticks with a
joint at its torque limit and the share of the torque variance above 20 Hz. ``--update FILE``
replaces the table between the ``<!-- walks-table:start -->`` and ``<!-- walks-table:end -->``
lines of FILE (the README's "What Talos walks" section), together with the command line that
made it. ``--set NAME=VALUE`` changes every scenario as a sweep's ``[set]`` does (a dotted name
and a TOML value, e.g. ``--set 'controller.accel.ff_filter_s={ arms = 0.01 }'``; each variant
is checked before anything runs).
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import scenarios

#: The README's walks, shortest first.
DEFAULT = (
    "talos_flat",
    "talos_flat_06",
    "talos_heeltoe_06",
    "talos_heeltoe",
    "talos_heeltoe_com080",
    "talos_heeltoe_reach",
    "talos_heeltoe_075",
    "talos_fast",
    "talos_fast_hold",
    "talos_fast_hold_com080",
    "talos_fast_hold_reach",
    "talos_fast_5kmh",
)
#: the joint groups of the torque columns (``sim.torque_stats``)
GROUPS = ("legs", "torso", "arms")
TORQUE_AT_LIMIT, TORQUE_HF = "torque_saturation_pct", "torque_hf_share"
START, END = "<!-- walks-table:start -->", "<!-- walks-table:end -->"


def variant(name: str, overrides: tuple[tuple[str, Any], ...]) -> str:
    """The TOML of shipped scenario ``name`` with ``overrides`` (dotted name, value) applied
    as a sweep applies them.

    Raises:
        ValueError: an override's path runs through a value that is not a table or array.
    """
    from sim.sweep.spec import apply_override
    from sim.sweep.toml_write import dumps

    doc = tomllib.loads(scenarios.path(name).read_text(encoding="utf-8"))
    for key, value in overrides:
        apply_override(doc, key, value)
    return dumps(doc)


def walk(
    name: str, replan: bool | None = None, overrides: tuple[tuple[str, Any], ...] = ()
) -> dict[str, Any]:
    """The run summary of shipped scenario ``name`` (``replan``: as ``heeltoe run --replan`` /
    ``--no-replan``; None: its default), changed by ``overrides``."""
    from planner.scenario import parse_scenario
    from sim.run import run_scenario

    sc = parse_scenario(variant(name, overrides), name) if overrides else scenarios.path(name)
    return run_scenario(sc, progress=False, replan=replan)


def parse_set(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` of ``--set``: a dotted scenario name and a TOML value."""
    name, sep, value = text.partition("=")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"] if sep and name.strip() else None
    except tomllib.TOMLDecodeError:
        parsed = None
    if parsed is None:
        raise SystemExit(
            f"--set: {text!r}; allowed: NAME=VALUE with NAME a dotted scenario name and VALUE "
            "a TOML value, e.g. 'controller.accel.ff_filter_s={ arms = 0.01 }'"
        )
    return name.strip(), parsed


def check(names: tuple[str, ...], overrides: tuple[tuple[str, Any], ...]) -> None:
    """Check every variant as a sweep checks its runs before any starts
    (:func:`sim.sweep.spec.check_stages`); the first bad one exits with its one-line error."""
    from planner.errors import ScenarioError
    from planner.scenario import parse_scenario
    from sim.sweep.spec import check_stages

    for n in names:
        try:
            text = variant(n, overrides)
        except ValueError as e:
            raise SystemExit(f"--set: {n}: {e}") from None
        try:
            check_stages(parse_scenario(text, n))
        except ScenarioError as e:  # names the scenario
            raise SystemExit(f"--set: {e}") from None


def row(name: str, s: dict[str, Any]) -> str:
    ended = "walks" if s["ended"] == "completed" else f"falls at {s['fall_time_s']:.2f} s"
    return (
        f"| `{name}` | {ended} | {s['longest_step_m']:.2f} m "
        f"| {s['peak_speed_kmh']:.2f} / {s['mean_speed_kmh']:.2f} "
        f"| {s['zmp_rms_mm']['all']:.1f} ({s['zmp_world_rms_mm']['all']:.1f}) "
        f"| {s['weight_rms']:.3f} "
        f"| {' / '.join(f'{s[TORQUE_AT_LIMIT][g]:.1f}' for g in GROUPS)} "
        f"| {' / '.join(f'{100 * s[TORQUE_HF][g]:.1f}' for g in GROUPS)} |"
    )


def table(
    names: tuple[str, ...],
    workers: int,
    replan: bool | None = None,
    overrides: tuple[tuple[str, Any], ...] = (),
) -> list[str]:
    with ProcessPoolExecutor(max_workers=workers) as pool:
        summaries = list(pool.map(walk, names, [replan] * len(names), [overrides] * len(names)))
    return [
        "| scenario | result | longest step | peak / mean km/h | ZMP RMS mm, sole (world) "
        "| weight RMS | ticks at a torque limit %, legs / torso / arms "
        "| torque variance above 20 Hz %, legs / torso / arms |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *(row(n, s) for n, s in zip(names, summaries, strict=True)),
    ]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(DEFAULT), help="shipped scenario names")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--update", metavar="FILE", help="replace the table in this Markdown file")
    ap.add_argument(
        "--no-replan",
        action="store_true",
        help="track the plans open loop (heeltoe run --no-replan)",
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change every scenario: a dotted name and a TOML value (repeatable)",
    )
    args = ap.parse_args(argv)
    names = tuple(args.names)
    for n in names:
        scenarios.path(n)  # an unknown name fails before anything runs
    overrides = tuple(parse_set(text) for text in args.set)
    check(names, overrides)
    lines = table(names, args.workers, False if args.no_replan else None, overrides)
    print("\n".join(lines))
    if args.update:
        path = Path(args.update)
        text = path.read_text(encoding="utf-8")
        if START not in text or END not in text:
            print(f"{path}: no {START} ... {END} block", file=sys.stderr)
            return 2
        head, rest = text.split(START, 1)
        _, tail = rest.split(END, 1)
        given = sys.argv[1:] if argv is None else argv
        cmd = " ".join(["python -W ignore benchmarks/walks_table.py", *given])
        block = "\n".join([START, *lines, "", f"(`{cmd}`)", END])
        path.write_text(head + block + tail, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
