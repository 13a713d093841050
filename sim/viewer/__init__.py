"""Looking at runs: replay of a log in MuJoCo's viewer or to a video
(:mod:`sim.viewer.replay`), the paper-style figures of a log (:mod:`sim.viewer.plots`), the
live view in Foxglove (:mod:`sim.viewer.live`) and its layout (:mod:`sim.viewer.layout`)."""
