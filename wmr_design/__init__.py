"""wmr-design: adaptive fuzzy-PD visual servoing of a differential-drive wheeled mobile robot.

Design, analysis and deployment of the two-layer tracking controller of
"Adaptive Fuzzy-PD Tracking Controller for Optimal Visual-Servoing of Wheeled
Mobile Robots".  Sub-packages (imported on demand; this module imports nothing heavy):

- :mod:`wmr_design.config`      every constant of the paper, TOML load/save
- :mod:`wmr_design.models`      CasADi models, linearisation (design time only)
- :mod:`wmr_design.tuning`      step metrics, Ziegler-Nichols, PSO
- :mod:`wmr_design.runtime`     plain-Python controllers (robot PC and simulator)
- :mod:`wmr_design.sim`         closed-loop simulation and sensor models
- :mod:`wmr_design.experiments` the paper's tests (Tables 6-8, Fig 16)
- :mod:`wmr_design.vision`      overhead camera: rendering, detection, calibration
- :mod:`wmr_design.planning`    grown obstacles, visibility graph, A*, trajectory
- :mod:`wmr_design.link`        serial protocol, transport, robot client
- :mod:`wmr_design.virtual`     virtual robot behind a pseudo-terminal
- :mod:`wmr_design.deploy`      the robot-PC loop
- :mod:`wmr_design.reports`     the generated report
"""

__version__ = "0.1.0"
