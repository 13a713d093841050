"""The simulation side of heeltoe: the MuJoCo model and its contacts (:mod:`sim.mjmodel`,
:mod:`sim.sole_mesh`, :mod:`sim.contact`, :mod:`sim.convert`), the run loop and its summary
(:mod:`sim.runner`, :mod:`sim.summary`, :mod:`sim.run`), MCAP logging (:mod:`sim.log`),
replay and plots (:mod:`sim.viewer`) and the command line (:mod:`sim.cli`)."""
