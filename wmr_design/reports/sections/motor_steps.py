"""Report section: wheel-speed step responses of the two motors, open and closed loop."""

from __future__ import annotations

import numpy as np

from ..build import ReportContext, Section, Table, fmt

TITLE = "Motor step responses, left vs right (open loop and Table 5 PI)"

_PWM_STEP = 100.0       # counts, open-loop test
_SETPOINT = 1.8         # rad/s, closed-loop test (Table 6 speed)


def _simulate(ctx: ReportContext, duration: float, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Robot at rest, both wheels stepped at t = 0; returns t and wheel speeds (2, n)."""
    from ...models.robot import robot_model
    from ...runtime.pi import PI

    cfg = ctx.config
    model = robot_model(cfg)
    n = int(round(duration / model.dt))
    limit = (cfg.motors.left.pwm_max, cfg.motors.right.pwm_max)
    pis = (PI(cfg.llc.pi_left.kp, cfg.llc.pi_left.ki, cfg.llc.sample_time, limit[0]),
           PI(cfg.llc.pi_right.kp, cfg.llc.pi_right.ki, cfg.llc.sample_time, limit[1]))
    x, p = model.initial_state(), model.params()
    t = np.arange(n + 1) * model.dt
    w = np.zeros((2, n + 1))
    for k in range(n):
        if closed:
            # the MCU writes integer PWM counts
            u = np.array([round(pis[i].step(_SETPOINT - x[3 + i])) for i in range(2)], float)
        else:
            u = np.array([_PWM_STEP, _PWM_STEP])
        x = np.asarray(model.step(x, u, p)).ravel()
        w[:, k + 1] = x[3:5]
    return t, w


def build(ctx: ReportContext) -> Section:
    """Simulate the nonlinear robot model (RK4 step at T_s) and tabulate StepMetrics."""
    import matplotlib.pyplot as plt

    from ...models.motor import no_load_speed
    from ...tuning.step import response_metrics

    cfg = ctx.config
    duration = 2.0  # cheap (4000 steps); --quick needs no shortening
    t_o, w_o = _simulate(ctx, duration, closed=False)
    t_c, w_c = _simulate(ctx, duration, closed=True)
    rows = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, side in enumerate(("left", "right")):
        motor = cfg.motors.left if side == "left" else cfg.motors.right
        m_o = response_metrics(t_o, w_o[i], float(w_o[i, -1]))
        m_c = response_metrics(t_c, w_c[i], _SETPOINT)
        rows.append((side, f"open loop, PWM step {fmt(_PWM_STEP)}", m_o.final_value, m_o.overshoot,
                     m_o.rise_time, m_o.settling_time, float("nan")))
        rows.append((side, f"closed loop, Table 5 PI, setpoint {_SETPOINT} rad/s", m_c.final_value,
                     m_c.overshoot, m_c.rise_time, m_c.settling_time, m_c.steady_state_error))
        axes[0].plot(t_o, w_o[i], label=f"{side} (no-load speed at this PWM: "
                     f"{fmt(no_load_speed(motor, motor.supply_voltage * _PWM_STEP / motor.pwm_max))} rad/s)")
        axes[1].plot(t_c, w_c[i], label=side)
    axes[0].set_title(f"open loop: both PWM {fmt(_PWM_STEP)} counts at t = 0")
    axes[1].axhline(_SETPOINT, color="k", linestyle=":", linewidth=0.8, label="setpoint")
    axes[1].set_title(f"closed loop: Table 5 PI, setpoint {_SETPOINT} rad/s")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.set_ylabel("wheel speed [rad/s]")
        ax.legend()
        ax.grid(alpha=0.3)
    table = Table(("motor", "test", "final value [rad/s]", "overshoot [%]", "rise time 10-90 % [s]",
                   "settling time 2 % [s]", "steady-state band +- [rad/s] (last 1 s)"), rows)
    text = f"""
The nonlinear robot model (`wmr_design.models.robot`, RK4 step at T_s = {fmt(cfg.hlc.sample_time * 1e3)} ms)
starts at rest on the floor (no payload) and both wheels get the same command at t = 0.
Open loop: a PWM step of {fmt(_PWM_STEP)} counts; the right motor is a few per cent
weaker (`MotorParams`), so its wheel is slower and the robot turns.  Closed loop: each
wheel under its Table 5 PI (`wmr_design.runtime.pi.PI`, eq 24, conditional-integration
anti-windup, output saturated to +-255 counts and rounded to integer counts) with a
{_SETPOINT} rad/s setpoint; the speed is measured exactly each sample.  Metrics by
`wmr_design.tuning.step` (open-loop metrics relative to the final value).
"""
    return Section(markdown=text, tables={"metrics": table}, figures={"wheel_speeds": fig})
