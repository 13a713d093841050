"""MCAP logs of runs: the logger the run loop feeds (:mod:`sim.log.mcap_log`), the writer
process and the log layout (:mod:`sim.log.mcap_writer`), Foxglove messages
(:mod:`sim.log.foxglove`) and the static scene (:mod:`sim.log.scene`)."""
