"""Measurements on runs for the paper's experiments (docs/results.md).

- :mod:`sim.analysis.gait`: each step's gait type from contacts and foot pitch (Fig. 1, 9);
- :mod:`sim.analysis.zmp_spikes`: the support foot's ZMP error after heel contact (Fig. 11);
- :mod:`sim.analysis.knee`: the knee angle over a gait cycle and near lift-off (Fig. 10);
- :mod:`sim.analysis.traces`: the arrays they need, from a run's MCAP log.

Each works on plain arrays, so it can be checked on traces made by hand.
"""
