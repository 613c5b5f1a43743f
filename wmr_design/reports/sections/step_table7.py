"""Report section: Table 7 and Figs 17-18 (orientation step, AFT-PD vs PSO-PD)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table
from ._sim import DEFAULTS_NOTE, DIAGNOSTIC_NOTE, how, pso, variants

TITLE = "Table 7 and Figs 17-18: 1.0 rad orientation step, AFT-PD vs PSO-PD"


def build(ctx: ReportContext) -> Section:
    from ...experiments.table7 import PAPER_TABLE7, table7

    cfg = ctx.config
    tables, figures, parts = {}, {}, []
    for suffix, label, vcfg in variants(cfg):
        res = table7(vcfg, pso_gains=pso(vcfg, ctx.seed, ctx.quick).gains, seed=ctx.seed)
        rows = []
        for run, name in ((res.aft_pd, "AFT-PD"), (res.pso_pd, "PSO-PD")):
            m, p = run.metrics, PAPER_TABLE7[run.controller]
            rows.append([name, m.overshoot, m.rise_time, m.steady_state_error,
                         p["overshoot"], p["rise_time"], p["steady_state_error"]])
        tables["table7" + suffix] = Table(
            ["Controller", "Overshoot ours (%)", "Rise time ours (s)",
             "Steady-state error ours (+- rad)", "Overshoot paper (%)", "Rise time paper (s)",
             "Steady-state error paper (+- rad)"], rows)
        figures.update({name + suffix: fig for name, fig in res.plot().items()})
        a, b = res.aft_pd.metrics, res.pso_pd.metrics
        faster = a.rise_time < b.rise_time
        tighter = a.steady_state_error < b.steady_state_error
        verdict = (("AFT-PD rises faster" if faster else "**AFT-PD rises slower than PSO-PD "
                    "(the paper finds it faster)**") + " and "
                   + ("settles tighter" if tighter else "**settles looser (the paper finds it "
                      "tighter)**") + "; the paper reports no overshoot for either"
                   + ("." if a.overshoot == 0 and b.overshoot == 0 else
                      ", ours overshoot by a few per cent."))
        head = (DIAGNOSTIC_NOTE + "  " if suffix
                else DEFAULTS_NOTE if len(variants(cfg)) > 1 else "")
        parts.append(head + verdict)
    text = (f"A {cfg.sim.step_angle:g} rad step of the heading reference, the robot turning in "
            f"place for {cfg.sim.step_duration:g} s; rise time 10-90 %, overshoot, and the band "
            f"max|e| over the last {cfg.sim.steady_state_window:g} s.  " + how(cfg, ctx.seed)
            + "\n\n" + "\n\n".join(parts))
    return Section(markdown=text, tables=tables, figures=figures)
