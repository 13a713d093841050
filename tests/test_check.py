"""Every table of a scenario is checked wherever it is loaded: ``heeltoe plan`` and
``heeltoe check`` reject a mistake in ``[controller]`` or ``[robot]`` as ``heeltoe run`` does."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim.cli import main

SHORT = Path(__file__).resolve().parents[1] / "scenarios" / "talos_short.toml"

BAD = {
    "controller typo": ("\n[controller.ik]\nw_amm = 1.0\n", "controller.ik.w_amm: unknown key"),
    "controller value": ("\n[controller.ik]\nw_am = -1.0\n", "controller.ik.w_am: "),
    "unknown robot": (None, "robot.name: unknown robot 'atlas'; choose one of"),
}


def bad_scenario(tmp_path: Path, case: str) -> Path:
    extra, _ = BAD[case]
    text = SHORT.read_text()
    text = text.replace('name = "talos"', 'name = "atlas"') if extra is None else text + extra
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("command", ["plan", "check"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_table_is_one_line_and_nothing_written(tmp_path, capsys, command, case):
    path = bad_scenario(tmp_path, case)
    argv = [command, str(path)] + (["--out", str(tmp_path / "p.npz")] if command == "plan" else [])
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and BAD[case][1] in lines[0]
    assert captured.out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_check_lists_what_it_checked(capsys):
    assert main(["check", "talos_short"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1].endswith("talos_short.toml: valid")
    assert any("[robot] name = 'talos'" in line for line in out)
