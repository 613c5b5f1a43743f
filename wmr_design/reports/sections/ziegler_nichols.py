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
    reactions = {}
    for side in ("left", "right"):
        plant = motor_loop(cfg, side, wheel_speed=_WHEEL_SPEED)
        paper = cfg.llc.pi_left if side == "left" else cfg.llc.pi_right
        u = ultimate_gain(plant)
        r = reaction_curve(plant)
        ultimate[side] = u
        reactions[side] = r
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
    text += """
The figure shows the cross-check: the simulated P loop at K_u (a sustained oscillation
with alternating samples) and at 0.9 K_u (decaying), and the left motor's reaction curve
with its tangent.
"""
    return Section(markdown=text, tables={"table5": table},
                   figures={"checks": _figure(cfg, ultimate, reactions["left"])})


def _figure(cfg, ultimate, reaction):  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt

    from ...tuning.ziegler_nichols import motor_loop, simulate_oscillation

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    ax = axes[0]
    for side, res in ultimate.items():
        n = 30
        ax.step(res.check.t[:n] * 1e3, res.check.y[:n], where="post",
                label=f"{side}: K_u = {fmt(res.ultimate_gain)}")
    below = simulate_oscillation(motor_loop(cfg, "left", wheel_speed=_WHEEL_SPEED),
                                 0.9 * ultimate["left"].ultimate_gain, 0.03)
    ax.step(below.t[:30] * 1e3, below.y[:30], where="post", linestyle="--",
            label="left: 0.9 K_u")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("wheel speed [rad/s] (unit step reference)")
    ax.set_title("P loop at the ultimate gain (linear, discrete)")
    ax.legend(loc="upper right", framealpha=0.95, fontsize="small")
    reaction.plot(axes[1])
    axes[1].set_xlim(0, 5 * (reaction.dead_time + reaction.time_constant))
    axes[1].set_ylabel("wheel speed [rad/s] per PWM count")
    axes[1].set_title("left motor: reaction curve (open-loop unit step)")
    for a in axes:
        a.grid(alpha=0.3)
    return fig
