"""The robot-PC loop of ``wmr-design deploy`` (no casadi, control, scipy or matplotlib).

- :mod:`~wmr_design.deploy.camera`   camera sources (device, file, stream URL)
- :mod:`~wmr_design.deploy.budget`   the timing-budget check
- :mod:`~wmr_design.deploy.loop`     :func:`deploy`: vision -> plan -> HLC -> link, run folder
- :mod:`~wmr_design.deploy.commands` the ``wmr-design deploy`` sub-command
"""
