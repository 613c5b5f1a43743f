"""Closed-loop simulation of the two-layer controller (paper Fig 5).

Modules (imported on demand):

- :mod:`wmr_design.sim.sensors`       overhead camera, wheel encoders, odometry
- :mod:`wmr_design.sim.disturbances`  cases A, B, C and the displaced start (section 4)
- :mod:`wmr_design.sim.metrics`       AME, RMSE, time to return to the path
- :mod:`wmr_design.sim.result`        :class:`SimulationResult`
- :mod:`wmr_design.sim.plant`         the compiled robot step called from Python
- :mod:`wmr_design.sim.closed_loop`   the simulation loop
- :mod:`wmr_design.sim.batch`         the PSO swarm simulated together
- :mod:`wmr_design.sim.probes`        records the AFT-PD's LS-adapted centres during a run
- :mod:`wmr_design.sim.commands`      ``wmr-design simulate`` and ``wmr-design step``
"""
