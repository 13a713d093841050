"""The swing foot's velocity where its pitch crosses zero, with and without the pivot's blend.

For each scenario: the planned feet sampled every 0.1 ms with ``[planner]
swing_pivot_blend_s`` = 0 (the pivot switches from the toe end to the heel end of the flat
section at once) and with the scenario's value; per swing whose pitch crosses zero, the time,
the pitch rate there and the largest change of the sole frame's vertical velocity between two
samples within 5 ms of it (a step with 0, an acceleration with the blend); and, with the
blend, the deepest the lowest sole point goes below the footbase (``planner.feet``).

    python -W ignore benchmarks/swing_pivot.py [NAME ...]   (default: talos_heeltoe talos_fast_hold)
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import scenarios
from planner.plan import plan
from planner.scenario import load_scenario

DT = 1e-4


def crossings(feet, t: np.ndarray) -> list[tuple[float, int, float]]:
    """(t_c, foot, pitch rate) where a swing's pitch goes from > 0 to <= 0."""
    s = feet.evaluate(t)
    out = []
    for i in range(2):
        sw = ~s.contact[:, i]
        down = np.nonzero(sw[:-1] & sw[1:] & (s.pitch[:-1, i] > 0.0) & (s.pitch[1:, i] <= 0.0))
        out += [(float(t[k]), i, float(s.pitch_rate[k, i])) for k in down[0]]
    return sorted(out)


def largest_dv(feet, tc: float, i: int) -> float:
    t = np.arange(tc - 5e-3, tc + 5e-3, DT)
    return float(np.abs(np.diff(feet.evaluate(t).vel[:, i, 2])).max())


def deepest_below_footbase(feet, t: np.ndarray) -> float:
    s = feet.evaluate(t)
    ol = feet.sole.outline(64)
    pts = np.stack([ol[:, 0], np.zeros(len(ol)), ol[:, 1]], -1)
    worst = 0.0
    for i in range(2):
        sw = ~s.contact[:, i]
        low = (s.pos[sw, i, None, :] + pts @ np.swapaxes(s.rot[sw, i], -1, -2))[..., 2].min(-1)
        worst = max(worst, float((s.footbase[sw, i, 2] - low).max(initial=0.0)))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=["talos_heeltoe", "talos_fast_hold"])
    for name in ap.parse_args().names:
        sc = load_scenario(scenarios.resolve(name))
        sharp_sc = replace(sc, planner=replace(sc.planner, swing_pivot_blend_s=0.0))
        blended, sharp = plan(sc).feet, plan(sharp_sc).feet
        t = np.arange(0.0, sharp.duration, DT)
        w = sc.planner.swing_pivot_blend_s
        print(f"{name}: swing_pivot_blend_s {w:g} s")
        print("  t_c (s)  foot   pitch rate (rad/s)   |dv_z| per 0.1 ms (m/s): 0 s / blended")
        for tc, i, rate in crossings(sharp, t):
            a, b = largest_dv(sharp, tc, i), largest_dv(blended, tc, i)
            print(f"  {tc:7.3f}  {'RL'[i]}      {rate:7.2f}              {a:.4f} / {b:.4f}")
        deepest = 1e3 * deepest_below_footbase(blended, t)
        print(f"  lowest sole point below the footbase: {deepest:.2f} mm at most")


if __name__ == "__main__":
    main()
