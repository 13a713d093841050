"""Where the torques' variance above 20 Hz comes from: in time, and in frequency.

For each scenario (or MCAP log of a run) it takes the applied torques of every tick from
0.5 s on (the log's ``/ts``), high-passes them at 20 Hz (:func:`sim.torque_stats.highpass`)
and prints per joint group (legs, torso, arms):

- the share of the variance above 20 Hz (the summary's ``torque_hf_share``);
- the share of that high-frequency energy in the ticks in which some arm joint applies its
  motor limit, beside the share of ticks those are;
- the same for the ticks within 40 ms after a foot's measured touchdown;
- the same for the ticks in which the IK's joint bounds (velocity, position, acceleration
  limits) change the velocity it commands (the log's ``ik_bounded``; "n/a" in logs without
  it);
- how the energy above 20 Hz divides into the bands 20-40, 40-80, 80-160 and above 160 Hz.

    python -W ignore benchmarks/torque_hf.py [NAME_OR_LOG ...]   (default: talos_heeltoe
        talos_fast_hold; a NAME or a scenario file is run first, as heeltoe run --log does)
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import models
import scenarios
from sim.log.mcap_log import read_log
from sim.torque_stats import (
    HF_CUT_HZ,
    SKIP_S,
    at_limit,
    band_share,
    group_columns,
    hf_energy_share,
    hf_share,
)

AFTER_TOUCHDOWN_S = 0.04
BANDS_HZ = ((20.0, 40.0), (40.0, 80.0), (80.0, 160.0), (160.0, np.inf))


def load(name: str, tmp: Path):
    """The log of ``name``: an MCAP file as it is, else the scenario (a shipped name or a
    file, as ``heeltoe run`` takes it) run now."""
    if name.endswith(".mcap"):
        return read_log(name)
    from sim.run import run_scenario

    path = tmp / f"{Path(name).stem}.mcap"
    run_scenario(scenarios.resolve(name), log=str(path), progress=False)
    return read_log(path)


def report(name: str, log) -> None:
    run = log.metadata["run"]
    names = tuple(run["joint_names"])
    limit = np.array([lim if lim else np.inf for lim in run["tau_limit_nm"]])
    dt = float(run["timestep_s"])
    ts = log.series["/ts"]
    keep = ts["t"] >= SKIP_S
    tau = ts["tau_applied"][keep]
    columns = group_columns(models.get_robot(run["robot"]).joint_groups, names)
    arm_at_limit = at_limit(tau, limit, columns["arms"])
    after = np.zeros(tau.shape[0], dtype=bool)
    span = int(round(AFTER_TOUCHDOWN_S / dt))
    for side in ("r", "l"):
        contact = ts[f"contact_{side}_meas"][keep].astype(bool)
        for k in np.flatnonzero(contact[1:] & ~contact[:-1]) + 1:
            after[k : k + span] = True
    bounded = None if "ik_bounded" in log.absent else ts["ik_bounded"][keep].astype(bool)
    window = f"{1e3 * AFTER_TOUCHDOWN_S:.0f} ms after a touchdown"
    ik = "" if bounded is None else f", the IK at a bound in {bounded.mean():.0%}"
    print(f"{name}: {tau.shape[0]} ticks; an arm joint at its limit in {arm_at_limit.mean():.0%}"
          f" of them, {window} in {after.mean():.0%}{ik}")  # fmt: skip
    bands = " | ".join(
        f"{lo:g}-{hi:g} Hz" if np.isfinite(hi) else f"> {lo:g} Hz" for lo, hi in BANDS_HZ
    )
    print(f"| group | variance above {HF_CUT_HZ:g} Hz | of it with an arm at its limit | "
          f"after a touchdown | with the IK at a bound | {bands} |")  # fmt: skip
    print("| --- | --- | --- | --- | --- |" + " --- |" * len(BANDS_HZ))
    for group, cols in columns.items():
        hf = hf_share(tau, dt, cols)
        shares = [band_share(tau, dt, cols, lo, hi) / hf if hf > 0 else 0.0 for lo, hi in BANDS_HZ]
        print(
            f"| {group} | {100 * hf:.1f} % "
            f"| {100 * hf_energy_share(tau, dt, cols, arm_at_limit):.0f} % "
            f"| {100 * hf_energy_share(tau, dt, cols, after):.0f} % "
            + (
                "| n/a | "
                if bounded is None
                else f"| {100 * hf_energy_share(tau, dt, cols, bounded):.0f} % | "
            )
            + " | ".join(f"{100 * s:.0f} %" for s in shares)
            + " |"
        )
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("names", nargs="*", default=["talos_heeltoe", "talos_fast_hold"])
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.names:
            report(name, load(name, Path(tmp)))


if __name__ == "__main__":
    main()
