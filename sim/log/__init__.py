"""MCAP logs of runs and the live view's feed: the logger the run loop feeds
(:mod:`sim.log.mcap_log`), the writer process and the log layout (:mod:`sim.log.mcap_writer`),
Foxglove messages built with Foxglove's SDK (:mod:`sim.log.foxglove`) and the static scene
(:mod:`sim.log.scene`)."""
