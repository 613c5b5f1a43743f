"""Monte-Carlo studies of a tracking controller, run on Dask (local cores or a cluster).

A study runs one controller on one test case ``runs`` times.  Run i takes its seed from
the study's seed S (:func:`run_seeds`: the i-th child of ``numpy.random.SeedSequence(S)``),
and from that seed, by name (:func:`wmr_design.sim.disturbances.stream`), its plant (the
parameters of :func:`wmr_design.models.realistic.draw_parameters`, drawn from the
spreads of ``config.plant``; none for the ideal plant), its camera noise and its case C
perturbation sequence.  A run is a pure function of (configuration, controller, case,
run seed), so the same S gives bit-identical runs wherever they execute: in this process,
on the embedded ``LocalCluster`` or on the workers of a remote scheduler, given the same
package, compiler and libm.

Each run is the closed loop on the default path (:func:`.scenario.default_trajectory`),
the Table 8 metrics of eq 5, on one of two paths:

- scalar (:func:`one_run`): :func:`wmr_design.sim.closed_loop.simulate`, one run at a
  time.  AFT-PD (its LS-adapted tuners), NMPC, the on-line PSO-PD, Kanayama, pure
  pursuit and the speed-corrected PD (no batch form, see
  :func:`wmr_design.sim.closed_loop.check_batch`) always run here;
- batched (:func:`lane_runs`): the fixed-gain controllers (:data:`BATCHED`: fixed-pd and
  the off-line pso-pd) run a chunk of n runs as the n lanes of one batched
  :func:`wmr_design.sim.closed_loop.run_loop` (``batch=n``) on numpy arrays, when the
  chunk has at least :data:`MIN_LANES` runs (:func:`plan_chunks`).  Why: the scalar loop
  pays Python's cost per operation once per run, the batched loop once per chunk, so the
  batch wins once a chunk has a few lanes (``benchmarks/montecarlo_scaling.py``, realistic
  preset: as fast as the scalar loop at 4 lanes, 2x at 8, 5x at 64; the default chunk is
  ``ceil(runs / workers)`` lanes, at most :data:`MAX_LANES`).

Why the two paths agree: lane i steps the plant drawn from its run seed (column i of the
batched plant's (n_p, n) parameters, the same compiled step mapped over the lanes), its
camera draws from its own generator, ``stream(seed_i, "camera")``, what the scalar camera
of that seed draws, and its case C perturbation is that seed's; the controller, the LLC,
the encoders and the pose estimate are the same runtime classes on
:data:`wmr_design.runtime.ops.ARRAY`, whose operations give the scalar ones' numbers
elementwise.  So lane i is the scalar run of its seed: every metric agrees to 1e-9
(``tests/montecarlo_lanes_test.py`` checks the realistic preset in cases A and C, several
seeds; in practice to the last bit), and the JSON is the same whichever path ran.

The seed -> run mapping, the rows and their order do not depend on the path or the
chunks; a Dask task carries one chunk (``chunk`` runs).  The
summary gives, for each metric, the mean, the sample standard deviation, the 95 %
confidence interval of the mean (Student's t with n - 1 degrees of freedom), the
minimum and the maximum.

PSO-PD's gains are a design: tuned once (:func:`.pso_tuning.tuned_gains`) on the
nominal plant of the configuration (``plant`` reset to ideal), the same for every run.

Examples
--------
>>> from wmr_design.config import load_preset
>>> result = run_montecarlo(load_preset("realistic"), "fixed-pd", "A", runs=2, seed=1,
...                         scheduler="serial", duration=0.5, progress=False)
>>> [sorted(r) for r in result.runs][0]
['e_theta', 'e_x', 'e_y', 'params', 'reached_goal', 'seed']
>>> sorted(result.summary["e_x"]["ame"])
['ci95', 'max', 'mean', 'min', 'std']
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, PlantSettings
from .scenario import ExperimentError, tracking_controller_name

__all__ = ["METRICS", "BATCHED", "MIN_LANES", "MAX_LANES", "MonteCarloResult",
           "run_montecarlo", "run_seeds", "one_run", "lane_runs", "plan_chunks", "summarise",
           "flat_rows", "study_result", "cluster_workers"]

#: The metrics of a run (each with ``ame`` and ``rmse``).
METRICS = ("e_x", "e_y", "e_theta")
_STATS = ("ame", "rmse")
#: The controllers with a batched form (fixed gains; PSO-PD off line).
BATCHED = ("fixed-pd", "pso-pd")
#: The fewest lanes for which the batched path beats the scalar loop, and the chunk the
#: automatic plan stops at (``benchmarks/montecarlo_scaling.py`` measures both).
MIN_LANES, MAX_LANES = 6, 64


def run_seeds(seed: int, runs: int) -> list[int]:
    """The seeds of the ``runs`` runs of a study of seed ``seed`` (spawned SeedSequences).

    >>> run_seeds(1, 3) == run_seeds(1, 3)[:3] and run_seeds(1, 2) == run_seeds(1, 3)[:2]
    True
    """
    children = np.random.SeedSequence(int(seed)).spawn(int(runs))
    return [int(c.generate_state(1, np.uint32)[0]) for c in children]


_TRAJECTORIES: dict[Config, Any] = {}


def _trajectory(config: Config) -> Any:
    from .scenario import default_trajectory

    if config not in _TRAJECTORIES:
        _TRAJECTORIES[config] = default_trajectory(config)
    return _TRAJECTORIES[config]


def one_run(config: Config, controller: str, case: str, run_seed: int,
            pso_gains: Any = None, duration: float | None = None) -> dict[str, Any]:
    """One run of a study: draw the plant of ``run_seed``, simulate, return its row.

    Returns
    -------
    dict
        ``seed``, ``e_x``, ``e_y``, ``e_theta`` (each ``{"ame", "rmse"}``),
        ``reached_goal`` and ``params`` (the drawn plant parameters; empty for the ideal
        plant).
    """
    from ..models.realistic import draw_parameters
    from ..runtime.registry import controller_label
    from ..sim.closed_loop import plant_for, simulate
    from ..sim.disturbances import stream
    from .scenario import make_controller

    trajectory = _trajectory(config)
    plant = plant_for(config, payload=case == "B")
    params: dict[str, float] = {}
    if not config.plant.ideal:
        params = draw_parameters(config, stream(run_seed, "plant"))
        # shares the compiled step, carries its own p
        plant = plant.with_params(plant.model.params(payload=case == "B", values=params))
    ctrl = make_controller(controller, config, pso_gains=pso_gains, trajectory=trajectory)
    res = simulate(config, trajectory, ctrl, case=case, seed=run_seed, duration=duration,
                   name=controller_label(controller), plant=plant)
    m = res.metrics
    return {"seed": int(run_seed),
            **{name: getattr(m, name).to_dict() for name in METRICS},
            "reached_goal": bool(m.reached_goal), "params": params}


def lane_runs(config: Config, controller: str | Sequence[str], case: str | Sequence[str],
              run_seeds: Sequence[int], pso_gains: Any = None,
              duration: float | None = None) -> list[dict[str, Any]]:
    """The runs of ``run_seeds`` as the lanes of one batched loop: equal, row for row, to
    ``[one_run(config, controller, case, s, ...) for s in run_seeds]`` (see the module
    docstring).

    ``controller`` and ``case`` are one for every lane, or sequences of one per lane (the
    Monte-Carlo Table 8 runs its fixed-gain studies of every case in the same chunks): a
    lane's case sets its payload (case B: a parameter of its plant) and its perturbation
    (case C: its seed's; A and B add 0), its controller its gains (the off-line PSO-PD is
    the fixed PD with PSO's gains).

    Raises
    ------
    ExperimentError
        A controller without a batched form (not one of :data:`BATCHED`), or sequences
        of another length than ``run_seeds``.
    """
    from ..models.realistic import draw_parameters
    from ..runtime.hlc import FixedPD
    from ..runtime.reference import ReferenceSelector
    from ..sim.closed_loop import path_run, plant_for, run_loop
    from ..sim.disturbances import check_case, stream
    from ..sim.result import SimulationResult
    from .scenario import make_controller

    seeds = [int(s) for s in run_seeds]
    n = len(seeds)
    names = [tracking_controller_name(c) for c in _per_lane(controller, n, "controller")]
    cases = [check_case(c) for c in _per_lane(case, n, "case")]
    for name in names:
        if name not in BATCHED:
            raise ExperimentError(f"controller {name!r} has no batched form (batched: "
                                  f"{', '.join(BATCHED)}); run it with one_run")
    if n < 1:
        return []
    trajectory = _trajectory(config)
    plant = plant_for(config, batch=n)
    model = plant.model
    drawn: list[dict[str, float]] = [{} for _ in seeds]
    if not config.plant.ideal:
        drawn = [draw_parameters(config, stream(s, "plant")) for s in seeds]
        columns = [model.params(payload=c == "B", values=d) for c, d in zip(cases, drawn)]
    else:
        columns = [model.params(payload=c == "B") for c in cases]
    plant = plant.with_params(np.column_stack(columns))
    gains = np.empty((n, 6))
    for name in dict.fromkeys(names):
        one = make_controller(name, config, pso_gains=pso_gains, trajectory=trajectory)
        gains[[i for i, c in enumerate(names) if c == name]] = [
            one.pd_x.kp, one.pd_x.kd, one.pd_y.kp, one.pd_y.kd, one.pd_theta.kp, one.pd_theta.kd]
    cls = type(one) if len(set(names)) == 1 else FixedPD
    ctrl = cls.from_config(config, gains=gains, batch=n)
    _, _, start, n_steps, pert = path_run(config, trajectory, "C", seeds, None, duration)
    perturbation = None
    if "C" in cases and pert is not None:       # the other lanes add 0, as scalar A and B
        perturbation = np.where([c == "C" for c in cases], pert, 0.0)
    ctrl.reset()
    rec = run_loop(config, start, n_steps, hlc=ctrl,
                   reference=ReferenceSelector.from_config(trajectory, config, batch=n),
                   perturbation=perturbation, seed=seeds, batch=n, plant=plant)
    path = _path(trajectory)
    rows = []
    for i, (s, params) in enumerate(zip(seeds, drawn)):
        lane = {k: (v if k == "t" else v[i]) for k, v in rec.series.items()}
        m = SimulationResult(**lane, gains={k: v[i] for k, v in rec.gains.items()}, path=path,
                             controller=names[i], case=cases[i], seed=s,
                             goal_tolerance=config.sim.goal_tolerance,
                             path_tolerance=config.sim.path_tolerance).metrics
        rows.append({"seed": s, **{k: getattr(m, k).to_dict() for k in METRICS},
                     "reached_goal": bool(m.reached_goal), "params": params})
    return rows


def _per_lane(value: str | Sequence[str], n: int, what: str) -> list[str]:
    if isinstance(value, str):
        return [value] * n
    values = list(value)
    if len(values) != n:
        raise ExperimentError(f"{what}: expected one per lane ({n}), got {len(values)}")
    return values


def _path(trajectory: Any) -> Any:
    from ..sim.closed_loop import path_vertices

    return path_vertices(trajectory)


def _runs_task(config: Config, controller: str, case: str, seeds: Sequence[int],
               pso_gains: Any, duration: float | None,
               batched: bool = False) -> list[dict[str, Any]]:
    if batched:
        return lane_runs(config, controller, case, seeds, pso_gains, duration)
    return [one_run(config, controller, case, s, pso_gains, duration) for s in seeds]


def plan_chunks(controller: str, runs: int, workers: int, chunk: int | None = None,
                batch: bool | None = None) -> tuple[int, bool]:
    """``(chunk, batched)``: runs per Dask task and whether a task runs them batched.

    Parameters
    ----------
    controller : str
        Registry name.
    runs, workers : int
        Runs of the study and the workers they share.
    chunk : int, optional
        Runs per task (default: batched, ``min(MAX_LANES, ceil(runs / workers))`` so every
        worker gets a chunk; scalar, 1).
    batch : bool, optional
        Force the path (True refuses a controller without a batched form); default
        batched for :data:`BATCHED` controllers when the chunk has >= :data:`MIN_LANES`
        runs.
    """
    name = tracking_controller_name(controller)
    if batch and name not in BATCHED:
        raise ExperimentError(f"batch: controller {name!r} has no batched form (batched: "
                              f"{', '.join(BATCHED)})")
    can = name in BATCHED and batch is not False
    if chunk is None:
        lanes = min(MAX_LANES, -(-int(runs) // max(1, int(workers))))
        if can and (batch or lanes >= MIN_LANES):
            return lanes, True
        return 1, False
    return chunk, bool(can and (batch or chunk >= MIN_LANES))


def _interval(values: np.ndarray) -> dict[str, Any]:
    from scipy import stats

    n = values.size
    mean = float(np.mean(values))
    if n < 2:
        return {"mean": mean, "std": None, "ci95": None, "min": mean, "max": mean}
    std = float(np.std(values, ddof=1))
    half = float(stats.t.ppf(0.975, n - 1)) * std / math.sqrt(n)
    return {"mean": mean, "std": std, "ci95": [mean - half, mean + half],
            "min": float(np.min(values)), "max": float(np.max(values))}


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The summary of run rows: per metric and statistic ``mean``, ``std`` (n - 1),
    ``ci95`` ([low, high] of the mean, Student's t), ``min``, ``max``; and
    ``reached_goal``, the share of runs that reached the goal (with its ``ci95`` from
    the same t interval on the 0/1 outcomes).  With one run ``std`` and ``ci95`` are None.
    """
    if not runs:
        raise ExperimentError("runs: expected at least one run to summarise")
    out: dict[str, Any] = {name: {s: _interval(np.array([r[name][s] for r in runs], float))
                                  for s in _STATS} for name in METRICS}
    out["reached_goal"] = _interval(np.array([float(r["reached_goal"]) for r in runs]))
    return out


def flat_rows(runs: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat dict per run (``e_x_ame``, ..., ``reached_goal``, ``param_<name>``)."""
    rows = []
    for r in runs:
        row: dict[str, Any] = {"seed": r["seed"]}
        for name in METRICS:
            for s in _STATS:
                row[f"{name}_{s}"] = r[name][s]
        row["reached_goal"] = r["reached_goal"]
        row.update({f"param_{k}": v for k, v in r["params"].items()})
        rows.append(row)
    return rows


@dataclass(frozen=True)
class MonteCarloResult:
    """A Monte-Carlo study: its runs (in run order) and their summary.

    Attributes
    ----------
    controller, case : str
    seed : int
        The study's seed S.
    runs : list of dict
        One row per run (:func:`one_run`).
    summary : dict
        :func:`summarise` of the runs.
    plant : str
        "ideal" or "realistic" (``config.plant`` not ideal).
    """

    controller: str
    case: str
    seed: int
    runs: list[dict[str, Any]]
    summary: dict[str, Any]
    plant: str

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``wmr-design montecarlo --json``."""
        return {"controller": self.controller, "case": self.case, "seed": self.seed,
                "plant": self.plant, "n_runs": len(self.runs), "runs": self.runs,
                "summary": self.summary}

    def write(self, directory: str | Path) -> tuple[Path, Path]:
        """Write the runs as ``runs.csv`` and ``runs.parquet`` in ``directory`` (created);
        returns both paths."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        rows = flat_rows(self.runs)
        csv_path, pq_path = directory / "runs.csv", directory / "runs.parquet"
        with csv_path.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        table = pa.Table.from_pylist(rows)
        meta = {"controller": self.controller, "case": self.case, "seed": str(self.seed),
                "plant": self.plant}
        pq.write_table(table.replace_schema_metadata(meta), pq_path)
        return csv_path, pq_path

    def plot(self) -> Any:
        """Box plots of the AME and RMSE of e_x, e_y, e_theta over the runs."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(METRICS), figsize=(12, 3.6))
        for ax, name in zip(axes, METRICS):
            ax.boxplot([[r[name][s] for r in self.runs] for s in _STATS])
            ax.set_xticks(range(1, len(_STATS) + 1), list(_STATS))
            ax.set(title=name, ylabel="rad" if name == "e_theta" else "m")
        fig.suptitle(f"{self.controller}, case {self.case}: {len(self.runs)} runs, "
                     f"{self.plant} plant, seed {self.seed}")
        fig.tight_layout()
        return fig


def _check(controller: str, case: str, runs: int) -> tuple[str, str]:
    from ..sim.disturbances import check_case

    name = tracking_controller_name(controller)
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ExperimentError(f"runs: expected an integer >= 1, got {runs!r}")
    return name, check_case(case)


def _serial(tasks: list[tuple[Any, ...]], bar: Any) -> list[list[dict[str, Any]]]:
    out = []
    for task in tasks:
        out.append(_runs_task(*task))
        bar.update(len(task[3]))
    return out


def _distributed(tasks: list[tuple[Any, ...]], bar: Any, scheduler: Any, workers: int | None,
                 connect_timeout: float) -> list[list[dict[str, Any]]]:
    from distributed import Client, LocalCluster, as_completed

    cluster, own = None, True
    if hasattr(scheduler, "submit"):              # a Client the caller keeps
        client, own = scheduler, False
    elif scheduler is None:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
            dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(
                scheduler, timeout=connect_timeout)
        except OSError as exc:
            raise RuntimeError(f"scheduler {scheduler}: cannot connect ({exc}); start one with "
                               "`dask scheduler` and workers with `dask worker ADDRESS`") from None
    try:
        futures = [client.submit(_runs_task, *task, pure=False) for task in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[Any] = [None] * len(futures)
        for fut in as_completed(futures):
            out[index[fut.key]] = fut.result()
            bar.update(len(tasks[index[fut.key]][3]))
        return out
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


def cluster_workers(scheduler: Any, workers: int | None) -> int:
    """The workers a study's chunks are shared by: 1 in this process, the embedded
    cluster's, or those of the scheduler of a Client passed in (an address: the local
    cores, a guess; pass ``chunk`` to choose)."""
    if scheduler == "serial":
        return 1
    if hasattr(scheduler, "nthreads"):
        try:
            return max(1, sum(scheduler.nthreads().values()))
        except Exception:            # a client that cannot answer: plan for the local cores
            pass
    return workers or os.cpu_count() or 1


def run_montecarlo(config: Config, controller: str, case: str, runs: int, seed: int = 0,
                   scheduler: Any = None, *, workers: int | None = None,
                   pso_gains: Any = None, duration: float | None = None,
                   chunk: int | None = None, batch: bool | None = None,
                   progress: bool = True, connect_timeout: float = 30.0) -> MonteCarloResult:
    """Run a Monte-Carlo study of ``controller`` on ``case`` (see the module docstring).

    Parameters
    ----------
    config : Config
        The configuration; its ``plant`` (e.g. ``load_preset("realistic")``) sets the
        nominal plant and the spreads each run draws from.
    controller : str
        Registry name of a tracking controller.
    case : {"A", "B", "C"}
    runs : int
        Number of runs (>= 1).
    seed : int
        The study's seed S.
    scheduler : str or distributed.Client, optional
        None: an embedded ``distributed.LocalCluster`` of ``workers`` processes (default
        the local cores), closed afterwards; ``"tcp://host:port"``: a running
        dask-distributed scheduler; ``"serial"``: in this process, without Dask; a
        ``distributed.Client``: its cluster, left open (several studies, one cluster).
    workers : int, optional
        Workers of the embedded cluster.
    pso_gains : optional
        PSO-PD's gains (default: :func:`.pso_tuning.tuned_gains` of the nominal plant).
    duration : float, optional
        Simulated time of each run [s] (default: the trajectory's plus settling).
    chunk : int, optional
        Runs per Dask task (more amortises the task overhead; 1 gives the finest
        progress and load balance; runs last seconds each).  Default
        (:func:`plan_chunks`): a chunk of lanes per worker (at most :data:`MAX_LANES`)
        for the batched controllers, else 1.
    batch : bool, optional
        Run the chunks of a fixed-gain controller batched (True) or scalar (False);
        default batched when a chunk has at least :data:`MIN_LANES` runs.  The rows are
        the same either way (module docstring).
    progress : bool
        A progress bar on stderr.
    connect_timeout : float
        Seconds to wait for the scheduler at ``scheduler``.

    Returns
    -------
    MonteCarloResult
    """
    from tqdm import tqdm

    name, case = _check(controller, case, runs)
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int)
                              or chunk < 1):
        raise ExperimentError(f"chunk: expected an integer >= 1, got {chunk!r}")
    if (scheduler not in (None, "serial") and not hasattr(scheduler, "submit")
            and not str(scheduler).startswith(("tcp://", "tls://"))):
        raise ExperimentError(f"scheduler: expected None, 'serial', an address "
                              f"tcp://host:port or a distributed.Client, got {scheduler!r}")
    if name == "pso-pd" and pso_gains is None:
        from .pso_tuning import tuned_gains

        pso_gains = tuned_gains(dataclasses.replace(config, plant=PlantSettings()))
    seeds = run_seeds(seed, runs)
    chunk, batched = plan_chunks(name, runs, cluster_workers(scheduler, workers), chunk, batch)
    tasks = [(config, name, case, seeds[i:i + chunk], pso_gains, duration, batched)
             for i in range(0, runs, chunk)]
    with tqdm(total=runs, desc=f"montecarlo {name} {case}", unit="run", file=sys.stderr,
              disable=not progress) as bar:
        if scheduler == "serial":
            parts = _serial(tasks, bar)
        else:
            parts = _distributed(tasks, bar, scheduler, workers, connect_timeout)
    return study_result(config, name, case, seed, [row for part in parts for row in part])


def study_result(config: Config, controller: str, case: str, seed: int,
                 rows: list[dict[str, Any]]) -> MonteCarloResult:
    """The :class:`MonteCarloResult` of a study's rows (in run order), whichever path and
    chunks computed them."""
    return MonteCarloResult(controller=tracking_controller_name(controller), case=case,
                            seed=int(seed), runs=rows, summary=summarise(rows),
                            plant="ideal" if config.plant.ideal else "realistic")
