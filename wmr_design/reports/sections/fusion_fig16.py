"""Report section: Fig 16 (displaced start, fixed k = 0.5 against adaptive fusion)."""

from __future__ import annotations

from ..build import ReportContext, Section, Table
from ._sim import QUICK_DURATION, how, trajectory

TITLE = "Fig 16: displaced start, fixed k = 0.5 vs adaptive fusion"


def build(ctx: ReportContext) -> Section:
    from ...experiments.fig16 import fig16

    cfg = ctx.config
    res = fig16(cfg, seed=ctx.seed, trajectory=trajectory(cfg, ctx.scenario),
                duration=QUICK_DURATION if ctx.quick else None)
    d = res.to_dict()
    rows = [[name, d[key]["time_to_return"] if d[key]["time_to_return"] is not None else "never",
             d[key]["mean_distance"], d[key]["final_distance"]]
            for name, key in (("fixed k = 0.5", "fixed_k"), ("adaptive k (Table 4)", "adaptive_k"))]
    table = Table(["fusion", "time to return to path (s)", "mean distance from path (m)",
                   "final distance (m)"], rows)
    text = (f"AFT-PD on the default path, the robot starting {res.offset:g} m to the left of the "
            f"first way-point; the time to return is the longest time spent more than "
            f"{cfg.sim.path_tolerance:g} m from the path.  The paper reports (qualitatively) a "
            "slow convergence with a constant 0.04 m offset for fixed k and a quick return for "
            "adaptive k.  " + how(cfg, ctx.seed))
    return Section(markdown=text, tables={"fig16": table}, figures={"fig16": res.plot()})
