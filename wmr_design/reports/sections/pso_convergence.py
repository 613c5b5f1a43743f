"""Report section: PSO tuning of the PD gains on the simulator (convergence history)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table
from ._sim import how, pso, variants

TITLE = "PSO tuning of PD_theta on the simulated step test (the PSO-PD gains)"


def build(ctx: ReportContext) -> Section:
    cfg = ctx.config
    tables, figures, parts = {}, {}, []
    s = cfg.pso
    for suffix, label, vcfg in variants(cfg):
        res = pso(vcfg, ctx.seed, ctx.quick)
        rows = [[n, kp, kd, "PSO" if n == "PD_theta" else "Table 1 (not tuned)"]
                for n, (kp, kd) in zip(("PD_x", "PD_y", "PD_theta"), res.gains)]
        tables["gains" + suffix] = Table(["loop", "k_p", "k_D", "source"], rows)
        figures["convergence" + suffix] = res.plot()
        n_part = res.n_evaluations // len(res.history)
        which = "first table" if not suffix else "second table, `convergence_diagnostic`"
        parts.append(f"**{label}** ({which}): {n_part} particles x {len(res.history) - 1} iterations, "
                     f"best J = {res.best_cost:.5g} rad^2 (fitness {res.fitness:.5f}); converged "
                     f"(global best improved by less than 0.1 % over the last 10 iterations): "
                     f"{res.converged}.")
    text = ("Eq 7, 8, 10 with w from "
            f"{s.w_max:g} to {s.w_min:g}, b_1 = {s.cognitive:g}, b_2 = {s.social:g}, search "
            f"space [{s.lower:g}, {s.upper:g}] per coefficient, swarm seed {s.seed}.  Each "
            "particle is scored on the Table 7 step test (the same simulated loop, the whole "
            "swarm at once) by eq 9 aggregated over the run, fitness = 1 / (1 + mean "
            "e_theta^2); all particles see the same sensor noise.  PD_x and PD_y keep their "
            "Table 1 gains: the step test does not excite them, and no batched path cost for "
            "them exists yet (the paper tunes all three loops).  " + how(cfg, ctx.seed)
            + "\n\n" + "\n\n".join(parts))
    return Section(markdown=text, tables=tables, figures=figures)
