"""Report section: Table 7 and Figs 17-18 (orientation step, AFT-PD vs PSO-PD)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table
from ._sim import how, pso

TITLE = "Table 7 and Figs 17-18: 1.0 rad orientation step, AFT-PD vs PSO-PD"


def build(ctx: ReportContext) -> Section:
    from ...experiments.table7 import PAPER_TABLE7, table7

    cfg = ctx.config
    res = table7(cfg, pso_gains=pso(cfg, ctx.seed, ctx.quick).gains, seed=ctx.seed)
    rows = []
    for run, label in ((res.aft_pd, "AFT-PD"), (res.pso_pd, "PSO-PD")):
        m, p = run.metrics, PAPER_TABLE7[run.controller]
        rows.append([label, m.overshoot, m.rise_time, m.steady_state_error,
                     p["overshoot"], p["rise_time"], p["steady_state_error"]])
    table = Table(["Controller", "Overshoot ours (%)", "Rise time ours (s)",
                   "Steady-state error ours (+- rad)", "Overshoot paper", "Rise time paper (s)",
                   "Steady-state error paper (+- rad)"], rows)
    a, b = res.aft_pd.metrics, res.pso_pd.metrics
    agree = a.rise_time < b.rise_time and a.steady_state_error < b.steady_state_error
    text = (f"A {res.step_angle:g} rad step of the heading reference, the robot turning in place "
            f"for {cfg.sim.step_duration:g} s; rise time 10-90 %, overshoot, and the band max|e| "
            f"over the last {cfg.sim.steady_state_window:g} s.  " + how(cfg, ctx.seed) + "\n\n"
            + ("As in the paper, AFT-PD rises faster and settles tighter than PSO-PD."
               if agree else
               "**Our result disagrees with the paper** on which controller is faster or tighter "
               "(see the table)."))
    return Section(markdown=text, tables={"table7": table}, figures=res.plot())
