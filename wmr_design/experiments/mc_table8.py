"""Table 8 as a Monte-Carlo table: mean +- 95 % CI over N runs per controller and case.

Each row is a Monte-Carlo study (:func:`.montecarlo.run_montecarlo`) of one controller
on one case: N runs whose plants (drawn from ``config.plant``'s spreads, e.g. the
``realistic`` preset), camera noise and case C perturbations come from the run seeds of
the study's seed S.  Every row uses the same S, hence the same run seeds: run i of
every controller meets the same plant and the same disturbances (common random numbers).

The fixed-gain rows (fixed PD, the off-line PSO-PD, on the table's configuration) run
their studies of every case together, as the lanes of batched loops
(:func:`.montecarlo.lane_runs`, a controller and a case per lane; chunks of
``ceil(lanes / workers)`` lanes, at most ``MAX_LANES``, queued on the cluster before the
scalar studies), when the chunks have at least ``MIN_LANES`` lanes; the other rows, and
every row with ``batch=False``, run :func:`.montecarlo.run_montecarlo` per study.  Lane i
is the scalar run of its seed (1e-9 in every metric, ``tests/montecarlo_lanes_test.py``),
so the table is the same whichever path ran.

Verdicts compare AFT-PD with another controller on one metric (lower is better):

- from the 95 % confidence intervals of the two means (:func:`ci_verdict`): "better"
  when AFT-PD's interval lies wholly below the other's, "worse" when wholly above,
  "not distinguishable" when they overlap (or a study has one run, no interval);
- from the paired differences of the common-random-number runs (:func:`paired_verdict`):
  the 95 % t interval of the mean of AFT-PD's value minus the other's, run by run,
  "better" when it lies below 0, "worse" above, else "not distinguishable".

:func:`runs_for_separation` gives the N at which two studies' intervals stop
overlapping, from their measured means and standard deviations: the smallest n with
``t(0.975, n - 1) (s_a + s_b) / sqrt(n) < |m_a - m_b|`` (equal n, the sample values
held fixed).

Examples
--------
>>> a = {"mean": 1.0, "ci95": [0.9, 1.1]}
>>> ci_verdict(a, {"mean": 2.0, "ci95": [1.8, 2.2]})
'better'
>>> ci_verdict(a, {"mean": 1.05, "ci95": [1.0, 1.1]})
'not distinguishable'
>>> runs_for_separation(0.0, 1.0, 1.0, 1.0)    # t(0.975, n-1) * 2 / sqrt(n) < 1
18
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config
from .montecarlo import (BATCHED, MAX_LANES, METRICS, MIN_LANES, MonteCarloResult, cluster_workers,
                         lane_runs, run_montecarlo, run_seeds, study_result)
from .scenario import ExperimentError

__all__ = ["STATS", "VERDICTS", "Row", "MCTable8Result", "ci_verdict", "paired_verdict",
           "runs_for_separation", "mc_table8"]

#: The statistics of each metric.
STATS = ("ame", "rmse")
#: The three verdicts of a comparison.
VERDICTS = ("better", "worse", "not distinguishable")


@dataclass(frozen=True)
class Row:
    """One controller variant of the table.

    Attributes
    ----------
    label : str
        Its name in the table (e.g. "AFT-PD (PSO-tuned)").
    controller : str
        Registry name of the controller.
    config : Config, optional
        Its configuration (default: the table's): e.g. the PSO-tuned AFT-PD parameters
        on the same plant.
    """

    label: str
    controller: str
    config: Config | None = None


def ci_verdict(ours: dict[str, Any], other: dict[str, Any]) -> str:
    """``ours`` against ``other`` (summaries with ``ci95``; lower is better) by their
    95 % intervals: "better", "worse" or "not distinguishable" (overlap, or no interval).
    """
    a, b = ours.get("ci95"), other.get("ci95")
    if a is None or b is None:
        return "not distinguishable"
    if a[1] < b[0]:
        return "better"
    if a[0] > b[1]:
        return "worse"
    return "not distinguishable"


def paired_verdict(ours: Sequence[float], other: Sequence[float]) -> tuple[str, float, float]:
    """``ours`` against ``other`` run by run (same run seeds; lower is better): the
    verdict of the 95 % t interval of the mean difference ``ours - other``, and the
    interval's bounds (nan with fewer than two pairs)."""
    from scipy import stats

    a, b = np.asarray(ours, float), np.asarray(other, float)
    if a.ndim != 1 or a.shape != b.shape:
        raise ExperimentError(f"paired_verdict: expected two equal-length sequences, got "
                              f"shapes {a.shape} and {b.shape}")
    d = a - b
    if d.size < 2:
        return "not distinguishable", math.nan, math.nan
    half = float(stats.t.ppf(0.975, d.size - 1)) * float(np.std(d, ddof=1)) / math.sqrt(d.size)
    low, high = float(np.mean(d)) - half, float(np.mean(d)) + half
    verdict = "better" if high < 0 else "worse" if low > 0 else "not distinguishable"
    return verdict, low, high


def runs_for_separation(mean_a: float, std_a: float, mean_b: float, std_b: float,
                        max_runs: int = 10**9) -> int | None:
    """The smallest N (runs per study) at which the 95 % intervals of two studies with
    these means and sample standard deviations no longer overlap:
    ``t(0.975, N - 1) (std_a + std_b) / sqrt(N) < |mean_a - mean_b|``.

    Returns None when the means are equal or N would exceed ``max_runs``; 2 when the
    spreads are zero and the means differ.
    """
    from scipy import stats

    if min(std_a, std_b) < 0 or not all(map(math.isfinite, (mean_a, std_a, mean_b, std_b))):
        raise ExperimentError(f"runs_for_separation: expected finite means and std >= 0, got "
                              f"{(mean_a, std_a, mean_b, std_b)}")
    gap, spread = abs(mean_a - mean_b), std_a + std_b
    if gap == 0:
        return None
    if spread == 0:
        return 2

    def separated(n: int) -> bool:
        return float(stats.t.ppf(0.975, n - 1)) * spread / math.sqrt(n) < gap

    low = max(2, math.ceil((1.959963984540054 * spread / gap) ** 2))   # t > z: N >= this
    if low > max_runs:
        return None
    high = low
    while not separated(high):
        low, high = high + 1, 2 * high
        if high > 2 * max_runs:
            return None
    while low < high:             # separated() is monotone in n
        mid = (low + high) // 2
        if separated(mid):
            high = mid
        else:
            low = mid + 1
    return low if low <= max_runs else None


@dataclass(frozen=True)
class MCTable8Result:
    """The Monte-Carlo Table 8: a study per (row label, case).

    Attributes
    ----------
    studies : dict
        ``(label, case) -> MonteCarloResult``.
    rows : tuple of Row
    runs, seed : int
    duration : float or None
        Simulated seconds per run (None: the whole path and settling).
    """

    studies: dict[tuple[str, str], MonteCarloResult]
    rows: tuple[Row, ...]
    runs: int
    seed: int
    duration: float | None

    @property
    def cases(self) -> list[str]:
        return list(dict.fromkeys(c for _, c in self.studies))

    def values(self, label: str, case: str, metric: str, stat: str) -> list[float]:
        """The per-run values of one metric, in run order."""
        return [r[metric][stat] for r in self.studies[(label, case)].runs]

    def table(self) -> list[dict[str, Any]]:
        """One dict per (label, case): ``mean`` and ``ci95`` of every metric and the share
        of runs that reached the goal."""
        out = []
        for (label, case), st in self.studies.items():
            row: dict[str, Any] = {"controller": label, "case": case, "runs": len(st.runs)}
            for m in METRICS:
                for s in STATS:
                    row[f"{m}_{s}"] = st.summary[m][s]
            row["reached_goal"] = st.summary["reached_goal"]["mean"]
            out.append(row)
        return out

    def compare(self, ours: str, other: str) -> list[dict[str, Any]]:
        """``ours`` against ``other`` per case and metric: both verdicts, the paired
        interval and the N for non-overlapping intervals (:func:`runs_for_separation`)."""
        out = []
        for case in self.cases:
            if (ours, case) not in self.studies or (other, case) not in self.studies:
                continue
            a, b = self.studies[(ours, case)], self.studies[(other, case)]
            if [r["seed"] for r in a.runs] != [r["seed"] for r in b.runs]:
                raise ExperimentError(f"{ours} and {other}, case {case}: the studies ran on "
                                      "different run seeds; the paired verdict needs the same")
            for m in METRICS:
                for s in STATS:
                    sa, sb = a.summary[m][s], b.summary[m][s]
                    paired, lo, hi = paired_verdict(self.values(ours, case, m, s),
                                                    self.values(other, case, m, s))
                    need = (None if sa["std"] is None or sb["std"] is None else
                            runs_for_separation(sa["mean"], sa["std"], sb["mean"], sb["std"]))
                    out.append({"ours": ours, "other": other, "case": case, "metric": m,
                                "stat": s, "ratio": sa["mean"] / sb["mean"],
                                "ci_verdict": ci_verdict(sa, sb), "paired_verdict": paired,
                                "paired_ci95": [lo, hi], "runs_for_separation": need})
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"runs": self.runs, "seed": self.seed, "duration": self.duration,
                "rows": self.table()}


def mc_table8(config: Config, rows: Sequence[Row], *, runs: int, seed: int = 0,
              cases: Sequence[str] = ("A", "B", "C"), scheduler: Any = None,
              workers: int | None = None, pso_gains: Any = None,
              duration: float | None = None, chunk: int | None = None,
              batch: bool | None = None) -> MCTable8Result:
    """Run the Monte-Carlo Table 8: a study of ``runs`` runs of seed ``seed`` per row and
    case, all on one cluster.

    Parameters
    ----------
    config : Config
        The table's configuration (its ``plant``: the nominal plant and the spreads).
    rows : sequence of Row
        The controller variants (labels unique).
    runs, seed : int
        Runs per study and the study seed S (the same for every study).
    cases : sequence of {"A", "B", "C"}
    scheduler : optional
        As for :func:`.montecarlo.run_montecarlo`; None starts one embedded
        ``LocalCluster`` of ``workers`` processes for the whole table, and every study's
        runs are queued on it at once.
    pso_gains : optional
        PSO-PD's gains (default: :func:`.pso_tuning.tuned_gains` of the nominal plant,
        as :func:`.montecarlo.run_montecarlo`).
    duration : float, optional
        Simulated seconds per run (default: the path and settling).
    chunk : int, optional
        Runs per Dask task (default: as :func:`.montecarlo.run_montecarlo`; the batched
        fixed-gain rows: their lanes shared by the workers, see the module docstring).
    batch : bool, optional
        False runs every study on the scalar path, True batches the fixed-gain rows
        however few their lanes; the table is the same either way.
    """
    from concurrent.futures import ThreadPoolExecutor

    labels = [r.label for r in rows]
    if not rows or len(set(labels)) != len(labels):
        raise ExperimentError(f"rows: expected at least one row and unique labels, got {labels}")
    jobs = [(r, case) for r in rows for case in cases]
    if pso_gains is None and any(r.controller == "pso-pd" for r in rows):
        import dataclasses

        from ..config import PlantSettings
        from .pso_tuning import tuned_gains

        pso_gains = tuned_gains(dataclasses.replace(config, plant=PlantSettings()))

    def study(job: tuple[Row, str], client: Any) -> MonteCarloResult:
        row, case = job
        return run_montecarlo(row.config or config, row.controller, case, runs, seed, client,
                              pso_gains=pso_gains, duration=duration, chunk=chunk,
                              batch=batch if row.controller in BATCHED else None,
                              progress=False)

    results: dict[tuple[Row, str], MonteCarloResult] = {}
    laned: dict[tuple[Row, str], list[dict[str, Any]]] = {}
    if scheduler == "serial":
        lanes, size = _lane_plan(config, jobs, runs, seed, 1, chunk, batch)
        for i in range(0, len(lanes), size):
            _collect(laned, lanes[i:i + size],
                     _lane_task(config, lanes[i:i + size], pso_gains, duration))
        results.update(_studies(config, seed, laned))
        for job in jobs:
            if job not in results:
                results[job] = study(job, "serial")
    else:
        cluster, client, own = _client(scheduler, workers)
        try:
            lanes, size = _lane_plan(config, jobs, runs, seed, cluster_workers(client, workers),
                                     chunk, batch)
            parts = [lanes[i:i + size] for i in range(0, len(lanes), size)]
            futures = [client.submit(_lane_task, config, part, pso_gains, duration, pure=False)
                       for part in parts]       # first: the workers start on the chunks
            batched = {job for _, job, _ in lanes}
            scalar = [job for job in jobs if job not in batched]
            if scalar:
                with ThreadPoolExecutor(max_workers=len(scalar)) as pool:  # queue every study
                    results.update(zip(scalar, pool.map(lambda job: study(job, client),
                                                        scalar)))
            for part, rows_out in zip(parts, client.gather(futures)):
                _collect(laned, part, rows_out)
            results.update(_studies(config, seed, laned))
        finally:
            if own:
                client.close()
            if cluster is not None:
                cluster.close()
    return MCTable8Result(studies={(r.label, case): results[(r, case)] for r, case in jobs},
                          rows=tuple(rows), runs=int(runs), seed=int(seed), duration=duration)


# a lane of the batched fixed-gain studies: (controller, (row, case), run seed)
_Lane = tuple[str, tuple[Row, str], int]


def _lane_plan(config: Config, jobs: list[tuple[Row, str]], runs: int, seed: int,
               n_workers: int, chunk: int | None,
               batch: bool | None) -> tuple[list[_Lane], int]:
    """The lanes of the fixed-gain studies on the table's configuration, run order within
    each study, and the lanes per chunk; no lanes when the chunks would be too small."""
    from .scenario import tracking_controller_name

    if batch is False:
        return [], 1
    seeds = run_seeds(seed, runs)
    lanes = [(name, (row, case), s) for row, case in jobs
             if (name := tracking_controller_name(row.controller)) in BATCHED
             and (row.config is None or row.config == config) for s in seeds]
    size = chunk or min(MAX_LANES, -(-len(lanes) // max(1, n_workers)))
    if not lanes or (size < MIN_LANES and not batch):
        return [], 1
    return lanes, size


def _lane_task(config: Config, lanes: list[_Lane], pso_gains: Any,
               duration: float | None) -> list[dict[str, Any]]:
    return lane_runs(config, [c for c, _, _ in lanes], [job[1] for _, job, _ in lanes],
                     [s for _, _, s in lanes], pso_gains, duration)


def _collect(studies: dict[tuple[Row, str], list[dict[str, Any]]], lanes: list[_Lane],
             rows_out: list[dict[str, Any]]) -> None:
    """Append a chunk's rows to their studies' (chunks taken in order: run order)."""
    for (_, job, _), row in zip(lanes, rows_out):
        studies.setdefault(job, []).append(row)


def _studies(config: Config, seed: int, studies: dict[tuple[Row, str], list[dict[str, Any]]]
             ) -> dict[tuple[Row, str], MonteCarloResult]:
    from .scenario import tracking_controller_name

    return {(row, case): study_result(config, tracking_controller_name(row.controller), case,
                                      seed, rows_out)
            for (row, case), rows_out in studies.items()}


def _client(scheduler: Any, workers: int | None) -> tuple[Any, Any, bool]:
    """(cluster or None, client, whether the client is ours to close)."""
    import os

    from distributed import Client, LocalCluster

    if hasattr(scheduler, "submit"):
        return None, scheduler, False
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
            dashboard_address=None)
        return cluster, Client(cluster), True
    return None, Client(scheduler), True
