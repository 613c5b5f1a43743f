"""Report section: PSO tuning of the PD gains on the simulator (convergence history)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table
from ._sim import how, pso

TITLE = "PSO tuning of PD_theta on the simulated step test (the PSO-PD gains)"


def build(ctx: ReportContext) -> Section:
    cfg = ctx.config
    res = pso(cfg, ctx.seed, ctx.quick)
    names = ("PD_x", "PD_y", "PD_theta")
    rows = [[n, kp, kd, "PSO" if n == "PD_theta" else "Table 1 (not tuned)"]
            for n, (kp, kd) in zip(names, res.gains)]
    table = Table(["loop", "k_p", "k_D", "source"], rows)
    s = cfg.pso
    text = ((f"Swarm of {len(res.history) and res.n_evaluations // len(res.history)} particles, "
             f"{len(res.history) - 1} iterations (eq 7, 8, 10: w from {s.w_max:g} to {s.w_min:g}, "
             f"b_1 = {s.cognitive:g}, b_2 = {s.social:g}, search space [{s.lower:g}, {s.upper:g}], "
             f"swarm seed {s.seed}), each particle scored on the Table 7 step test by eq 9 "
             "aggregated over the run, fitness = 1 / (1 + mean e_theta^2); all particles see the "
             f"same sensor noise.  Best J = {res.best_cost:.5g} rad^2 (fitness {res.fitness:.5f}); "
             f"converged (no improvement over the last 10 iterations): {res.converged}.  "
             "PD_x and PD_y keep their Table 1 gains: the step test does not excite them and a "
             "batched path cost for them is not built yet (the paper tunes all three).  ")
            + how(cfg, ctx.seed))
    return Section(markdown=text, tables={"gains": table}, figures={"convergence": res.plot()})
