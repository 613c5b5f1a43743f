"""Report section: PSO tuning of the three PD loops on the simulator (convergence history)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table
from ._sim import how, pso, variants

TITLE = "PSO tuning of the PD loops on the simulator (the PSO-PD gains)"


def build(ctx: ReportContext) -> Section:
    cfg = ctx.config
    tables, figures, parts = {}, {}, []
    s = cfg.pso
    for suffix, label, vcfg in variants(cfg):
        res = pso(vcfg, ctx.seed, ctx.quick)
        rows = [[n, kp, kd, "PSO, step test" if n == "PD_theta" else "PSO, displaced-start path"]
                for n, (kp, kd) in zip(("PD_x", "PD_y", "PD_theta"), res.gains)]
        tables["gains" + suffix] = Table(["loop", "k_p", "k_D", "tuned on"], rows)
        figures["convergence" + suffix] = res.plot()
        which = ("second table, `convergence_diagnostic`" if suffix
                 else "first table and figure" if len(variants(cfg)) > 1 else "below")
        stages = "; ".join(
            f"{', '.join(st.loops)}: {st.n_particles} particles x {st.iterations} iterations, "
            f"best J = {st.best_cost:.5g} (fitness {st.fitness:.5f}), converged: {st.converged}"
            for st in (res.theta_stage, res.xy_stage))
        parts.append(f"**{label}** ({which}): {stages}.")
    text = ("Eq 7, 8, 10 with w from "
            f"{s.w_max:g} to {s.w_min:g}, b_1 = {s.cognitive:g}, b_2 = {s.social:g}, search "
            f"space [{s.lower:g}, {s.upper:g}] per coefficient, swarm seed {s.seed}; every "
            "particle of a swarm is simulated at once on the same loop, with the same sensor "
            "noise (a stream of its own, not the noise the Table 7 and 8 runs see), and "
            "scored by eq 9 aggregated over the run, fitness = 1 / (1 + mean e^2).  "
            "Stage 1 tunes PD_theta on the Table 7 step test (J = mean e_theta^2, the criterion "
            "Table 7 judges); stage 2 tunes PD_x and PD_y with that PD_theta on the default "
            f"path from the Fig 16 displaced start for {cfg.sim.pso_path_duration:g} s "
            "(J = mean (e_x^2 + e_y^2); the short horizon keeps the report within two "
            "minutes).  'Converged' means the global best improved by less than 0.1 % over the "
            "last 10 iterations.  " + how(cfg, ctx.seed) + "\n\n" + "\n\n".join(parts))
    return Section(markdown=text, tables=tables, figures=figures)
