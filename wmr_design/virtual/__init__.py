"""Virtual robot: the MCU emulated behind a pseudo-terminal, with an overhead IP camera.

- :mod:`~wmr_design.virtual.mcu`      the firmware logic, one 1 ms sample at a time
- :mod:`~wmr_design.virtual.robot`    real-time loop, pseudo-terminal, baud-rate pacing
- :mod:`~wmr_design.virtual.camera`   MJPEG-over-HTTP camera
- :mod:`~wmr_design.virtual.commands` ``wmr-design virtual-robot``

Imported on demand (this package may use casadi and cv2; the robot PC's
:mod:`wmr_design.link` and :mod:`wmr_design.deploy` never import it).
"""
