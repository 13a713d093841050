"""``heeltoe plot RUN.mcap [--out DIR]``: PNG figures of a logged run (:mod:`sim.viewer.plots`)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plot",
        help="PNG figures of a logged run (Fig. 8a, 9, 11 style, joint torques)",
        description="Write PNG figures of an MCAP log: CoM and ZMP over the footprints "
        "(Fig. 8a), foot pitch with contact periods (Fig. 9), weight ratio and support-foot "
        "ZMP x (Fig. 11), and joint torques against their limits.",
    )
    p.add_argument("log", metavar="RUN.mcap", help="log written by heeltoe run --log")
    p.add_argument("--out", metavar="DIR", help="output directory (default: <log>_plots)")
    p.add_argument("--dpi", type=int, default=110, help="resolution of the PNGs")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from sim.viewer.plots import write_plots

    out = args.out or str(Path(args.log).with_suffix("")) + "_plots"
    for path in write_plots(args.log, out, dpi=args.dpi):
        print(f"wrote {path}")
    return 0
