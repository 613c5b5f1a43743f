"""Report section: Ziegler-Nichols PI gains of the wheel loops beside the paper's Table 5."""

from __future__ import annotations

from ..build import ReportContext, Section, Table, fmt

TITLE = "Ziegler-Nichols tuning of the wheel PI controllers (Table 5)"

_WHEEL_SPEED = 1.8  # rad/s, the Table 6 operating point


def build(ctx: ReportContext) -> Section:
    """Both methods on both motors of the discretised linearised motor model."""
    from ...tuning.ziegler_nichols import motor_loop, reaction_curve, ultimate_gain

    cfg = ctx.config
    ts = cfg.llc.sample_time
    rows = []
    ultimate = {}
    for side in ("left", "right"):
        plant = motor_loop(cfg, side, wheel_speed=_WHEEL_SPEED)
        paper = cfg.llc.pi_left if side == "left" else cfg.llc.pi_right
        u = ultimate_gain(plant)
        r = reaction_curve(plant)
        ultimate[side] = u
        rows.append((side, "ultimate gain", u.ultimate_gain, u.ultimate_period * 1e3, float("nan"),
                     u.check.amplitude_ratio, u.gains["PI"].kp, u.gains["PI"].ki,
                     paper.kp, paper.ki))
        rows.append((side, "reaction curve", r.gain, r.dead_time * 1e3, r.time_constant * 1e3,
                     float("nan"), r.gains["PI"].kp, r.gains["PI"].ki, paper.kp, paper.ki))
    table = Table(("motor", "method", "K_u [counts/(rad/s)] or K [(rad/s)/count]",
                   "T_u or L [ms]", "T [ms]", "simulated amplitude ratio at K_u",
                   "k_p (ours)", "k_i [1/s] (ours)", "k_p (Table 5)", "k_i [1/s] (Table 5)"), rows)
    left = ultimate["left"]
    implied_tu = 1.2 * cfg.llc.pi_left.kp / cfg.llc.pi_left.ki
    text = f"""
Plant: PWM counts -> wheel speed [rad/s] of each motor, from the CasADi robot model
linearised at a straight run with both wheels at {_WHEEL_SPEED} rad/s
(`wmr_design.models.linearize.motor_transfer_function`, 4th order: mechanical and
electrical poles, coupled through the chassis), discretised with a zero-order hold at
T_s = {fmt(ts * 1e3)} ms (`control.c2d`).  The speed is taken as measured exactly at each
sample (no encoder window, no computation delay).  So k_p maps a speed error in rad/s to
PWM counts, the units of Table 5.

*Ultimate gain*: phase crossover of the discrete loop, K_u = 1/|G(e^(j w_u T_s))|,
confirmed by the closed-loop poles and by a simulated P loop at K_u (amplitude ratio of
the oscillation, last quarter over second quarter: 1 = sustained).  *Reaction curve*:
tangent at the steepest point of the sampled open-loop step response.  PI rules:
k_p = 0.45 K_u, T_i = T_u/1.2 and k_p = 0.9 T/(K L), T_i = L/0.3; k_i = k_p/T_i (eq 24).

Observation: with this model the discrete loop's phase reaches -180 deg only at the
Nyquist frequency, so T_u = 2 T_s = {fmt(left.ultimate_period * 1e3)} ms (the loop
oscillates with alternating samples).  The paper's Table 5 implies
T_u = 1.2 k_p/k_i = {fmt(implied_tu * 1e3)} ms for the left motor, the same order, but a
K_u = k_p/0.45 = {fmt(cfg.llc.pi_left.kp / 0.45)} about {fmt(left.ultimate_gain / (cfg.llc.pi_left.kp / 0.45), 2)}
times smaller than ours: the paper does not state its speed units, measurement delay or
motor, and our gains follow from our assumed motor (`MotorParams`), not from the paper.
"""
    return Section(markdown=text, tables={"table5": table})
