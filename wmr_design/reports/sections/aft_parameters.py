"""Report section: AFT-PD's open design parameters, their sensitivity and a PSO tuning."""

from __future__ import annotations

import dataclasses
from typing import Any

from ..build import ReportContext, Section, Table
from ._sim import trajectory

TITLE = "AFT-PD's open design parameters: sensitivity and PSO-optimal AFT-PD"

#: Sweep points per parameter and the swarm of the report (the full tuning is
#: ``python benchmarks/aft_pd_tuning.py``); ``--quick`` uses the second of each pair.
SWEEP_POINTS = (3, 2)
SWARM = ((5, 3), (3, 1))          # (particles, iterations)
PATH_DURATION = (5.0, 2.0)        # [s] of each path run
#: A parameter "matters" when its sweep moves J by more than this (J = 2 as configured):
#: any change of a parameter perturbs the run against its one noise realisation, which
#: alone moves J by up to about 0.03 (the position scales' sweeps in
#: ``benchmarks/aft_pd_tuning.py``: flat at 2.01-2.03 except at the configured value).
MATTERS = 0.1


def verdict(sweep_spread: dict[str, float], tuned_j: float, sweep_best: tuple[str, float, float]
            ) -> str:
    """The plain verdict from the J spread of each sweep, the tuned J and the best single
    change of the sweeps (name, value, J)."""
    matter = [n for n, s in sorted(sweep_spread.items(), key=lambda kv: -kv[1]) if s > MATTERS]
    text = ("**Verdict: AFT-PD's result rests on parameters the paper does not give.**  "
            if matter else "**Verdict: in our model AFT-PD is insensitive to the parameters the "
            "paper does not give** (no sweep moves J by more than "
            f"{MATTERS:g}).  ")
    if matter:
        text += ("Over the swept ranges J moves by more than " f"{MATTERS:g} for: "
                 + ", ".join(f"`{n}` ({sweep_spread[n]:.2f})" for n in matter) + ".  ")
    name, value, best_j = sweep_best
    text += (f"The best single change of the sweeps, `{name}` = {value:.3g}, gives "
             f"J = {best_j:.3g}; the PSO-tuned parameters J = {tuned_j:.3g} (2 as configured): ")
    if min(tuned_j, best_j) < 2.0 - MATTERS:
        text += ("the configured AFT-PD is not PSO-optimal, and a comparison with PSO-PD "
                 "should include the tuned one.")
    else:
        text += "the configured values are close to optimal on this cost."
    return text


_RUNS: dict[tuple, Any] = {}


def report_tuning(ctx: ReportContext) -> tuple[Any, Any]:
    """The sweep and the PSO-optimal AFT-PD of this report (cached per config, seed and
    ``quick``): later sections take ``report_tuning(ctx)[1].config`` to run PSO-optimal AFT-PD."""
    from ...experiments.aft_tuning import PARAMETERS, pso_aft_tuning, sensitivity

    key = (ctx.config, ctx.seed, ctx.quick)
    if key not in _RUNS:
        cfg = ctx.config
        q = 1 if ctx.quick else 0
        traj = trajectory(cfg, ctx.scenario)
        dur = PATH_DURATION[q]
        sweep = sensitivity(cfg, n_points=SWEEP_POINTS[q], seed=ctx.seed, trajectory=traj,
                            duration=dur)
        n_p, n_i = SWARM[q]
        swarm = dataclasses.replace(cfg.pso, n_particles=n_p, n_iterations=n_i)
        # particle 0 starts at the sweeps' best value of every parameter
        res = pso_aft_tuning(cfg, seed=ctx.seed, settings=swarm, trajectory=traj, duration=dur,
                             start={p.name: sweep.best(p.name)[0] for p in PARAMETERS})
        _RUNS[key] = (sweep, res)
    return _RUNS[key]


def build(ctx: ReportContext) -> Section:
    from ...experiments.aft_tuning import PARAMETERS
    from ...experiments.table7 import PAPER_TABLE7, step_response

    cfg = ctx.config
    q = 1 if ctx.quick else 0
    dur = PATH_DURATION[q]
    n_p, n_i = SWARM[q]
    sweep, tuned = report_tuning(ctx)
    spread = {}
    rows = []
    best: tuple[str, float, float] = min(((p.name, *sweep.best(p.name)) for p in PARAMETERS),
                                         key=lambda r: r[2])  # type: ignore[assignment]
    for p in PARAMETERS:
        j = sweep.relative(p.name)
        spread[p.name] = float(j.max() - j.min())
        best_v, best_j = sweep.best(p.name)
        rows.append([p.name, p.unit, sweep.base[p.name], f"{p.low:g} - {p.high:g}",
                     float(j[0]), float(j[-1]), best_v, best_j, tuned.values[p.name],
                     "not given"])
    params = Table(["Parameter", "unit", "configured", "range", "J at low end", "J at high end",
                    "best of sweep", "J there", "PSO-tuned", "paper"], rows)
    steps = [step_response(c, "aft-pd", seed=ctx.seed).metrics for c in (cfg, tuned.config)]
    p7 = PAPER_TABLE7["aft-pd"]
    costs = Table(["AFT-PD", "J_path (m^2)", "J_step (rad^2)", "J", "rise time (s)",
                   "overshoot (%)", "band last 1 s (+- rad)"],
                  [["as configured", tuned.base_cost.path, tuned.base_cost.step, 2.0,
                    steps[0].rise_time, steps[0].overshoot, steps[0].steady_state_error],
                   ["PSO-tuned", tuned.cost.path, tuned.cost.step, tuned.relative_cost,
                    steps[1].rise_time, steps[1].overshoot, steps[1].steady_state_error],
                   ["paper (Table 7)", "-", "-", "-", p7["rise_time"], p7["overshoot"],
                    p7["steady_state_error"]]])
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(tuned.history, lw=1.3, label="global best J")
    ax.plot(tuned.mean_history, lw=0.9, ls="--", label="swarm mean J")
    ax.set(xlabel="iteration", ylabel="J (2 = as configured)",
           title=f"PSO of AFT-PD's open parameters ({n_p} x {n_i})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    text = ("The paper leaves open the fuzzy input scales, the gain range the tuner output "
            "spans around Table 1, the fusion tuner's scale (Table 4 gives k = 0, heading "
            "correction only, inside +-`fusion_error_scale` / 2 of the path: a deadband of "
            f"+-{cfg.hlc.fuzzy.fusion_error_scale / 2:g} m as configured) and the least-squares "
            "reference model's time constant and step (`adaptation_gain`); all are "
            "configuration fields (`hlc.fuzzy`, "
            "`hlc.least_squares`).  Cost J = J_path / J_path,0 + J_step / J_step,0 "
            "(`wmr_design.experiments.aft_tuning`): mean e_x^2 + e_y^2 over "
            f"{dur:g} s from Fig 16's displaced start, and mean e_theta^2 of Table 7's step "
            "over 2 s, each relative to the configured parameters (J = 2); lower is better.  "
            "Each parameter is swept alone "
            f"over {SWEEP_POINTS[q]} log-spaced values of its range; the PSO (eq 7-10, log10 "
            f"of each parameter, particle 0 at the sweeps' best values) has {n_p} particles x "
            f"{n_i} iterations here ({tuned.n_distinct} runs; the full tuning is "
            "`python benchmarks/aft_pd_tuning.py`, which stores it where `tuned_aft_config` "
            "finds it for later tables).  The tuning runs see their own noise seed.  The paper "
            "gives none of these parameters, so its column is empty; the step metrics stand "
            f"beside its Table 7.  A sweep that moves J by less than {MATTERS:g} is not "
            "counted: any change of a parameter perturbs the run against its one noise "
            "realisation, which alone moves J by a few hundredths.\n\n"
            + verdict(spread, tuned.relative_cost, best))
    return Section(markdown=text, tables={"parameters": params, "tuned": costs},
                   figures={"sensitivity": sweep.plot(), "pso": fig})
