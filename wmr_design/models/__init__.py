"""CasADi models of the robot, used at design time only (never by ``runtime``).

- :mod:`.kinematics`  eq 4 both ways, unicycle ODE, tracking error of eq 5
- :mod:`.motor`       DC gear motor with 8-bit PWM H-bridge drive
- :mod:`.robot`       the two motors driving the chassis (payload: the paper's case B)
- :mod:`.compiled`    optional compiled fast path of the robot's discrete step
- :mod:`.linearize`   python-control StateSpace / TransferFunction at an operating point
"""
