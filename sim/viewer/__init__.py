"""Looking at runs: replay of a log in MuJoCo's viewer or to a video
(:mod:`sim.viewer.replay`) and the paper-style figures of a log (:mod:`sim.viewer.plots`)."""
