"""Report section: Table 6 and Figs 13-15 (LLC without and with PI_offset)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table, fmt
from ._sim import how

TITLE = "Table 6 and Figs 13-15: motor velocity difference without and with PI_offset"


def build(ctx: ReportContext) -> Section:
    from ...experiments.table6 import PAPER_TABLE6, table6

    cfg = ctx.config
    duration = 3.0 if ctx.quick else None
    res = table6(cfg, seed=ctx.seed, duration=duration)
    rows = []
    for key, run in (("without", res.without), ("with", res.with_offset)):
        p = PAPER_TABLE6[key]
        rows.append([run.label, run.metrics.ame, run.metrics.rmse, p.ame, p.rmse,
                     run.to_dict()["true_difference_rmse"]])
    table = Table(["Control structure", "AME ours (rad/s)", "RMSE ours", "AME paper",
                   "RMSE paper", "RMSE of the true difference (ours)"], rows)
    better = res.with_offset.metrics.rmse < res.without.metrics.rmse
    text = (f"Both wheels commanded at {res.wheel_speed:g} rad/s (v = {res.wheel_speed:g} R, "
            f"omega_c = 0) for {res.without.t[-1]:g} s, no high-level controller; AME and RMSE "
            "of the MCU's encoder estimates N_l - N_r over the whole run.  "
            + how(cfg, ctx.seed) + "\n\n"
            + ("In our simulation PI_offset reduces the difference, as in the paper."
               if better else
               "**Our result disagrees with the paper:** with the Table 5 gains PI_offset does "
               "not reduce the difference in our simulation.")
            + "  Plainly: with the Table 5 gains taken as rad/s -> PWM counts and the "
              f"{cfg.encoder.speed_window * 1e3:g} ms moving-window speed estimate, the wheel "
              "loops of our model limit-cycle (the window's lag), so both rows are dominated "
              "by that oscillation; see the true-difference column.")
    return Section(markdown=text, tables={"table6": table},
                   figures=res.plot())
