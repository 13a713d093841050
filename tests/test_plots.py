"""Plots of a logged walk: files are PNGs, and what the figures draw is what the log holds."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from log_fixtures import SCENARIO_PATH, talos, walk_log
from PIL import Image

from sim.cli import main
from sim.log.mcap_log import read_log
from sim.viewer.plots import FIGURES, fig8a, fig9, fig11, torque_figure, write_plots


@pytest.fixture(scope="module")
def log():
    return read_log(walk_log()[0])


def _line(ax, label):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(lines) == 1, label
    return lines[0]


def test_write_plots_writes_the_pngs(tmp_path):
    path, _ = walk_log()
    paths = write_plots(path, tmp_path / "plots", dpi=50)
    assert [p.name for p in paths] == [f"{n}.png" for n in FIGURES]
    for p in paths:
        with Image.open(p) as im:
            assert im.format == "PNG"
            assert im.width >= 500 and im.height >= 200
            px = np.asarray(im.convert("L"))
            assert px.std() > 5  # something is drawn


def test_fig8a_draws_the_logged_com_and_zmp(log):
    ax = fig8a(log).axes[0]
    com = _line(ax, "CoM measured")
    np.testing.assert_array_equal(com.get_xdata(), log.ts["com_meas"][:, 0])
    np.testing.assert_array_equal(com.get_ydata(), log.ts["com_meas"][:, 1])
    zr = _line(ax, "ZMP right measured")
    x = np.asarray(zr.get_xdata(), dtype=float)
    # drawn only while the right foot is measured in contact
    assert np.array_equal(np.isfinite(x), log.ts["contact_r_meas"])
    n_steps = len(ax.patches) // 2  # a footprint is two patches (whole sole, flat section)
    walk = tomllib.loads(SCENARIO_PATH.read_text())["walk"]
    assert n_steps == 2 + len(walk["step_lengths"])  # the initial stance, then one per step


def test_fig9_shades_each_measured_contact_period(log):
    fig = fig9(log)
    for ax, s in zip(fig.axes, "rl", strict=True):
        c = log.ts[f"contact_{s}_meas"].astype(int)
        periods = int(np.sum(np.diff(np.concatenate([[0], c])) == 1))
        assert periods >= 3  # a four-step walk: stance, support(s), final stance
        assert len(ax.patches) == periods
        meas = _line(ax, "measured")
        np.testing.assert_allclose(meas.get_ydata(), np.degrees(log.ts[f"pitch_{s}_meas"]))


def test_fig11_draws_weights_and_support_zmp(log):
    fig = fig11(log)
    w = _line(fig.axes[0], "measured")
    np.testing.assert_array_equal(w.get_ydata(), log.ts["w_r_meas"])
    zx = np.asarray(_line(fig.axes[1], "measured").get_ydata(), dtype=float)
    sup = np.isfinite(zx)
    assert 0 < sup.sum() < len(zx)
    np.testing.assert_allclose(zx[sup], 1e3 * log.ts["zmp_r_meas_foot"][sup, 0])
    assert np.all(log.ts["contact_r_meas"][sup])


def test_torque_figure_limits_are_the_motor_limits(log):
    _robot, _sole, m, _pm = talos()
    fig = torque_figure(log)
    assert len(fig.axes) == len(log.joint_names)
    for ax, name in zip(fig.axes, log.joint_names, strict=True):
        limit = float(m.actuator(name).ctrlrange[1])  # actuator named like its joint
        dashed = sorted(ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == "--")
        assert dashed == pytest.approx([-limit, limit])
        applied = ax.get_lines()[1].get_ydata()
        assert np.max(np.abs(applied)) <= limit + 1e-6  # torques are clipped to the limits


def test_plot_command(tmp_path, capsys):
    path, _ = walk_log()
    out = tmp_path / "figs"
    assert main(["plot", str(path), "--out", str(out), "--dpi", "40"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{n}.png" for n in FIGURES)
    assert capsys.readouterr().out.count("wrote") == 4
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["plot", str(path), "--out", str(blocker)]) == 2
    err = capsys.readouterr().err.strip()
    assert "not a directory" in err and len(err.splitlines()) == 1


def test_plots_of_a_log_written_before_the_sdk(tmp_path):
    """The layout written before the SDK (JSON channels, no push fields) still plots, and
    the figures draw what it holds."""
    from log_fixtures import stand_old_format

    path = tmp_path / "old.mcap"
    run = stand_old_format(path, 150)
    paths = write_plots(path, tmp_path / "plots", dpi=40)
    assert [p.name for p in paths] == [f"{n}.png" for n in FIGURES]
    old = read_log(path)
    w = _line(fig11(old).axes[0], "measured")
    np.testing.assert_allclose(w.get_ydata(), [r.w_r_meas for r in run.records])
