"""``heeltoe plan`` as a user runs it: a real subprocess, real files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner.plan import NPZ_KEYS

ROOT = Path(__file__).resolve().parents[1]
FIG8 = ROOT / "scenarios" / "paper_fig8.toml"


def heeltoe(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "sim.cli", *args], capture_output=True, text=True, cwd=ROOT,
        timeout=300,
    )  # fmt: skip


def test_plan_writes_npz_and_plot(tmp_path):
    out, png = tmp_path / "plan.npz", tmp_path / "plan.png"
    r = heeltoe("plan", str(FIG8), "--out", str(out), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert "duration   7.550 s" in r.stdout and "12 footsteps" in r.stdout
    assert "Gauss-Newton iterations" in r.stdout
    with np.load(out, allow_pickle=False) as z:
        assert set(z.files) == set(NPZ_KEYS)
        assert z["t"].shape == (7551,) and z["foot_r_quat"].shape == (7551, 4)
        assert float(z["com_height"]) == 0.98
        # the npz agrees with the summary: the largest pitch printed for the left foot
        left = np.degrees(z["pitch_l"])
        assert f"pitch left  {left.min():+.1f} .. {left.max():+.1f} deg" in r.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.npz", "plan.png"]


BAD = {
    "negative dsp": (("dsp = 0.05", "dsp = -0.05"), "walk.dsp"),
    "unknown sole kind": (('kind = "clothoid"', 'kind = "oval"'), "sole.kind"),
    "nan": (("h_lift = 0.03", "h_lift = nan"), "planner.h_lift"),
    "unreachable pitch": (("k_toe_deg_per_m = 120.0", "k_toe_deg_per_m = 300.0"),
                          "planner.k_toe_deg_per_m"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_one_line_and_no_output(tmp_path, case):
    (old, new), field = BAD[case]
    bad = tmp_path / "bad.toml"
    bad.write_text(FIG8.read_text().replace(old, new, 1))
    out, png = tmp_path / "plan.npz", tmp_path / "plan.png"
    r = heeltoe("plan", str(bad), "--out", str(out), "--plot", str(png))
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(bad) in lines[0] and f": {field}: " in lines[0]
    assert "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_missing_file_and_bad_targets(tmp_path):
    r = heeltoe("plan", str(tmp_path / "none.toml"))
    assert r.returncode != 0 and "none.toml: file: not found" in r.stderr
    r = heeltoe("plan", str(FIG8), "--out", str(tmp_path / "no" / "plan.npz"))
    assert r.returncode != 0 and "--out" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = heeltoe("plan", str(FIG8), "--plot", str(tmp_path / "plan.xyz"))
    assert r.returncode != 0 and "--plot" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []
