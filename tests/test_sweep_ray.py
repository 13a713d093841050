"""Ray: the same 4-run sweep as Ray tasks on a local instance with 2 CPUs gives the pool's rows
(and ``heeltoe run``'s)."""

from __future__ import annotations

import ray  # in the test extra: this test runs wherever the suite runs
from sweep_fixtures import assert_rows_are_the_runs, write_sweep

from sim.cli import main as cli_main
from sim.sweep.table import read_rows


def test_ray_rows_equal_heeltoe_run(tmp_path):
    sweep = write_sweep(tmp_path)
    out = tmp_path / "ray.csv"
    assert cli_main(["sweep", str(sweep), "--out", str(out), "--ray", "--workers", "2",
                     "--no-progress"]) == 0  # fmt: skip
    assert not ray.is_initialized()  # the local instance is shut down again
    assert_rows_are_the_runs(read_rows(out))
