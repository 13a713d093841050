"""``heeltoe sweep``: many runs of one scenario with fields overridden, on a pool or on Ray.

- :mod:`sim.sweep.spec`: the sweep file (base scenario, ``[set]``, ``[grid]``, ``[[runs]]``)
  and the dotted-name overrides, validated by the planner's own scenario loader;
- :mod:`sim.sweep.task`: one run in a worker (a row with its status and reason);
- :mod:`sim.sweep.pool` and :mod:`sim.sweep.ray_runner`: the executors;
- :mod:`sim.sweep.table`: the results CSV (rows rewritten atomically, ``--resume``);
- :mod:`sim.sweep.execute`: :func:`run_sweep`, all of it together.
"""

from sim.sweep.execute import SweepOutcome, default_out, run_sweep
from sim.sweep.spec import Run, Sweep, load_sweep

__all__ = ["Run", "Sweep", "SweepOutcome", "default_out", "load_sweep", "run_sweep"]
