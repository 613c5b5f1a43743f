"""The Monte-Carlo Table 8: verdict logic on constructed studies, the N for separate
intervals against its definition, and small real runs."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy import stats

from wmr_design.config import load_preset
from wmr_design.experiments import mc_table8 as mt
from wmr_design.experiments.montecarlo import MonteCarloResult, run_montecarlo, summarise
from wmr_design.experiments.scenario import ExperimentError
from wmr_design.reports.sections import tracking_montecarlo as sec


# ----------------------------------------------------------------------------- CI verdict
@pytest.mark.parametrize("ours, other, verdict", [
    ([0.9, 1.1], [1.2, 1.4], "better"),
    ([1.5, 1.6], [1.2, 1.4], "worse"),
    ([1.0, 1.3], [1.2, 1.4], "not distinguishable"),
    ([1.2, 1.4], [1.0, 1.2], "not distinguishable"),      # touching intervals overlap
    (None, [1.2, 1.4], "not distinguishable"),             # one run: no interval
])
def test_ci_verdict(ours, other, verdict):
    assert mt.ci_verdict({"ci95": ours}, {"ci95": other}) == verdict


# ------------------------------------------------------------------------- paired verdict
def test_paired_verdict_is_the_t_interval_of_the_differences():
    ours, other = [1.0, 2.0, 3.0, 4.0], [1.5, 2.4, 3.7, 4.2]
    d = np.array([-0.5, -0.4, -0.7, -0.2])
    half = stats.t.ppf(0.975, 3) * np.std(d, ddof=1) / 2.0
    verdict, lo, hi = mt.paired_verdict(ours, other)
    assert verdict == "better"
    assert lo == pytest.approx(d.mean() - half, abs=1e-12)
    assert hi == pytest.approx(d.mean() + half, abs=1e-12)
    assert mt.paired_verdict(other, ours)[0] == "worse"
    # the means overlap by CI (wide spread across runs) but the pairs do not
    assert mt.ci_verdict(summarise_one(ours), summarise_one(other)) == "not distinguishable"


def test_paired_verdict_mixed_signs_and_too_few_runs():
    assert mt.paired_verdict([1.0, 2.0, 3.0], [1.1, 1.9, 3.05])[0] == "not distinguishable"
    v, lo, hi = mt.paired_verdict([1.0], [2.0])
    assert v == "not distinguishable" and math.isnan(lo) and math.isnan(hi)
    with pytest.raises(ExperimentError, match="equal-length"):
        mt.paired_verdict([1.0, 2.0], [1.0, 2.0, 3.0])


# ------------------------------------------------------------------- runs for separation
@pytest.mark.parametrize("ma, sa, mb, sb", [(0.0, 1.0, 1.0, 1.0), (0.010, 0.004, 0.012, 0.003),
                                            (5.0, 0.1, 4.0, 3.0), (1.0, 0.5, 1.0001, 0.5)])
def test_runs_for_separation_is_the_smallest_separating_n(ma, sa, mb, sb):
    n = mt.runs_for_separation(ma, sa, mb, sb)

    def half(k):          # both intervals' half-widths at k runs
        return stats.t.ppf(0.975, k - 1) * (sa + sb) / math.sqrt(k)

    assert n >= 2 and half(n) < abs(ma - mb)
    if n > 2:
        assert half(n - 1) >= abs(ma - mb)


def test_runs_for_separation_edge_cases():
    assert mt.runs_for_separation(1.0, 0.2, 1.0, 0.3) is None       # equal means
    assert mt.runs_for_separation(1.0, 0.0, 2.0, 0.0) == 2          # no spread
    assert mt.runs_for_separation(1.0, 1.0, 1.0 + 1e-9, 1.0) is None  # beyond 10^9 runs
    with pytest.raises(ExperimentError, match="std >= 0"):
        mt.runs_for_separation(1.0, -0.1, 2.0, 0.1)


# ---------------------------------------------------------------- constructed studies
def summarise_one(values):
    """The summary of one metric of the given per-run values."""
    return summarise([_row(i, v) for i, v in enumerate(values)])["e_y"]["rmse"]


def _row(seed, v, reached=True):
    return {"seed": seed, "e_x": {"ame": 2 * v, "rmse": v}, "e_y": {"ame": 3 * v, "rmse": v},
            "e_theta": {"ame": 10 * v, "rmse": 5 * v}, "reached_goal": reached, "params": {}}


def _study(name, values, seeds=None):
    runs = [_row(s, v) for s, v in zip(seeds or range(len(values)), values)]
    return MonteCarloResult(controller=name, case="C", seed=0, runs=runs,
                            summary=summarise(runs), plant="realistic")


def _table(aft, pso, fixed, pso_seeds=None):
    rows = (mt.Row("Fixed PD", "fixed-pd"), mt.Row("PSO-PD", "pso-pd"), mt.Row("AFT-PD", "aft-pd"))
    return mt.MCTable8Result(studies={("Fixed PD", "C"): _study("fixed-pd", fixed),
                                      ("PSO-PD", "C"): _study("pso-pd", pso, pso_seeds),
                                      ("AFT-PD", "C"): _study("aft-pd", aft)},
                             rows=rows, runs=len(aft), seed=0, duration=None)


def test_compare_constructed_studies():
    aft = [0.010, 0.011, 0.009, 0.010]
    pso = [0.020, 0.021, 0.019, 0.022]              # far above: AFT-PD better
    fixed = [0.011, 0.012, 0.0085, 0.0105]          # overlapping, but above run by run
    res = _table(aft, pso, fixed)
    vs_pso = res.compare("AFT-PD", "PSO-PD")
    assert len(vs_pso) == 6 and {c["ci_verdict"] for c in vs_pso} == {"better"}
    c = next(c for c in vs_pso if (c["metric"], c["stat"]) == ("e_x", "ame"))
    assert c["ratio"] == pytest.approx(np.mean(aft) / np.mean(pso), rel=1e-12)
    need = c["runs_for_separation"]
    assert need == mt.runs_for_separation(2 * np.mean(aft), 2 * np.std(aft, ddof=1),
                                          2 * np.mean(pso), 2 * np.std(pso, ddof=1))
    assert need <= 4                                # already separate at 4 runs
    vs_fixed = res.compare("AFT-PD", "Fixed PD")
    assert {c["ci_verdict"] for c in vs_fixed} == {"not distinguishable"}
    assert {c["paired_verdict"] for c in vs_fixed} == {"not distinguishable"}  # 0.0085 < 0.009
    assert all(c["runs_for_separation"] > 4 for c in vs_fixed)
    assert {c["ci_verdict"] for c in res.compare("PSO-PD", "AFT-PD")} == {"worse"}


def test_compare_refuses_studies_on_different_seeds():
    res = _table([1.0, 2.0], [1.0, 2.0], [1.0, 2.0], pso_seeds=[5, 6])
    with pytest.raises(ExperimentError, match="different run seeds"):
        res.compare("AFT-PD", "PSO-PD")


def test_report_cells_and_sentence_on_constructed_studies():
    res = _table([0.010, 0.011, 0.009, 0.010], [0.020, 0.021, 0.019, 0.022],
                 [0.011, 0.012, 0.0085, 0.0105])
    table, comps = sec.verdicts(res, [("AFT-PD", "PSO-PD"), ("AFT-PD", "Fixed PD")])
    assert len(table.rows) == 6 and table.header[2:] == ["AFT-PD vs PSO-PD", "AFT-PD vs Fixed PD"]
    assert all(": better (paired better)" in r[2] for r in table.rows)
    assert all(": n.d. (paired n.d.)" in r[3] for r in table.rows)
    text = sec.sentence(comps, "AFT-PD", "PSO-PD")
    assert "better on 6, worse on 0, not distinguishable on 0 of 6" in text
    assert "not distinguishable on 6 of 6" in sec.sentence(comps, "AFT-PD", "Fixed PD")
    summary = sec.summary_table(res)
    assert summary.rows[2][3].startswith("0.02 ± ")          # AFT-PD e_x AME mean 0.020
    assert sec.mean_ci({"mean": 0.5, "ci95": None}) == "0.5"
    assert summary.header[-1] == "reached goal (share)" and summary.rows[0][-1] == 1.0
    short = mt.MCTable8Result(studies=res.studies, rows=res.rows, runs=4, seed=0, duration=12.0)
    assert "reached goal (share)" not in sec.summary_table(short).header   # cut-short runs


def test_mc_table8_rejects_duplicate_labels():
    with pytest.raises(ExperimentError, match="unique labels"):
        mt.mc_table8(load_preset("realistic"), [mt.Row("a", "fixed-pd"), mt.Row("a", "aft-pd")],
                     runs=1, scheduler="serial")


# ---------------------------------------------------------------------------- real runs
def test_a_small_real_table_equals_its_studies_run_alone():
    cfg = load_preset("realistic")
    rows = [mt.Row("Fixed PD", "fixed-pd"), mt.Row("AFT-PD", "aft-pd")]
    res = mt.mc_table8(cfg, rows, runs=2, seed=3, cases=("C",), scheduler="serial",
                       duration=0.4)
    alone = run_montecarlo(cfg, "aft-pd", "C", 2, 3, "serial", duration=0.4, progress=False)
    assert res.studies[("AFT-PD", "C")].runs == alone.runs
    fixed = res.studies[("Fixed PD", "C")].runs
    assert [r["seed"] for r in fixed] == [r["seed"] for r in alone.runs]
    assert [r["params"] for r in fixed] == [r["params"] for r in alone.runs]  # same plants
    comps = res.compare("AFT-PD", "Fixed PD")
    assert len(comps) == 6 and all(c["ci_verdict"] in mt.VERDICTS for c in comps)


def _assert_same_studies(a, b):
    assert list(a.studies) == list(b.studies)
    for key, study in a.studies.items():
        other = b.studies[key]
        assert (study.controller, study.case, study.seed, study.plant) == \
            (other.controller, other.case, other.seed, other.plant)
        assert [(r["seed"], r["params"], r["reached_goal"]) for r in study.runs] == \
            [(r["seed"], r["params"], r["reached_goal"]) for r in other.runs]
        for ra, rb in zip(study.runs, other.runs):
            for m in ("e_x", "e_y", "e_theta"):
                for s in ("ame", "rmse"):
                    assert ra[m][s] == pytest.approx(rb[m][s], rel=0, abs=1e-9), (key, m, s)


def test_the_fixed_gain_rows_in_lanes_give_the_table_of_the_scalar_studies():
    """The batched fixed-gain rows (every case in the same chunks) against every study on
    the scalar path: the same table."""
    cfg = load_preset("realistic")
    rows = [mt.Row("Fixed PD", "fixed-pd"), mt.Row("PSO-PD", "pso-pd"), mt.Row("AFT-PD", "aft-pd")]
    kw = dict(runs=2, seed=6, cases=("A", "B", "C"), scheduler="serial", duration=0.6,
              pso_gains=((1.2, 0.04), (0.9, 0.02), (1.6, 0.05)))
    lanes, size = mt._lane_plan(cfg, [(r, c) for r in rows for c in "ABC"], 2, 6, 1, None, None)
    assert size == 12 and {c for c, _, _ in lanes} == {"fixed-pd", "pso-pd"}   # one chunk
    batched = mt.mc_table8(cfg, rows, **kw)
    scalar = mt.mc_table8(cfg, rows, batch=False, **kw)
    _assert_same_studies(batched, scalar)
    verdicts = [[(c["ci_verdict"], c["paired_verdict"]) for c in t.compare("AFT-PD", "PSO-PD")]
                for t in (batched, scalar)]
    assert verdicts[0] == verdicts[1]
    assert [r["seed"] for r in batched.studies[("PSO-PD", "B")].runs] == \
        [r["seed"] for r in batched.studies[("AFT-PD", "B")].runs]


@pytest.mark.slow
def test_the_table_on_one_local_cluster_equals_the_serial_one():
    cfg = load_preset("realistic")
    rows = [mt.Row("Fixed PD", "fixed-pd"), mt.Row("AFT-PD", "aft-pd")]
    kw = dict(runs=2, seed=4, cases=("A", "C"), duration=0.3)
    local = mt.mc_table8(cfg, rows, scheduler=None, workers=1, **kw)
    serial = mt.mc_table8(cfg, rows, scheduler="serial", **kw)
    assert {k: v.runs for k, v in local.studies.items()} == \
        {k: v.runs for k, v in serial.studies.items()}


@pytest.mark.slow
def test_the_lanes_on_a_local_cluster_give_the_serial_scalar_table():
    cfg = load_preset("realistic")
    rows = [mt.Row("Fixed PD", "fixed-pd"), mt.Row("AFT-PD", "aft-pd")]
    kw = dict(runs=3, seed=2, cases=("A", "C"), duration=0.3)
    local = mt.mc_table8(cfg, rows, scheduler=None, workers=1, chunk=4, batch=True, **kw)
    serial = mt.mc_table8(cfg, rows, scheduler="serial", batch=False, **kw)
    _assert_same_studies(local, serial)


@pytest.mark.slow
def test_the_report_section_quick(tmp_path):
    from wmr_design.reports import build as rb

    out = tmp_path / "r"
    rb.build_report(out, quick=True, progress=False,
                    sections=["wmr_design.reports.sections.tracking_montecarlo"])
    rows = list(csv.DictReader((out / "tracking_montecarlo_summary.csv").open()))
    assert [(r["Controller"], r["Case"]) for r in rows] == \
        [(c, k) for c in ("Fixed PD", "PSO-PD", "AFT-PD", "AFT-PD (PSO-tuned)") for k in "ABC"]
    assert all(r["runs"] == "2" and " ± " in r["e_y RMSE"] for r in rows)
    verdicts = list(csv.DictReader((out / "tracking_montecarlo_verdicts.csv").open()))
    assert len(verdicts) == 18 and len(verdicts[0]) == 2 + 4      # case, metric, 4 pairs
    text = (out / "README.md").read_text()
    for ours in ("AFT-PD", "AFT-PD (PSO-tuned)"):
        assert f"**{ours} against PSO-PD**" in text and f"**{ours} against Fixed PD**" in text
    assert (out / "tracking_montecarlo_boxes.png").exists()
