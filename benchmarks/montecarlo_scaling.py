"""Issue 13 item 4: Monte-Carlo runs per second, scalar against batched, on 1 and 2 local Dask
workers, and the scaling efficiency (runs/s on 2 workers) / (2 x runs/s on 1 worker).

    python3 benchmarks/montecarlo_scaling.py [--runs 64] [--duration 5] [--preset realistic]
        [--controller fixed-pd] [--case A] [--lanes 1 2 4 8 16 32 64] [--paths scalar batched]

Two parts:

1. Lanes, in this process (no Dask): runs/s of the scalar loop (``one_run``) and of one
   batched chunk of n lanes (``lane_runs``) for each n of ``--lanes``: where the batched
   path starts to pay, and how its cost per run falls with n.  This chose
   ``montecarlo.MIN_LANES`` and ``MAX_LANES``.
2. Dask: the same study (``--runs`` runs of ``--duration`` s) on an embedded LocalCluster of
   1 and of 2 workers, by each path: scalar (one run per task) and batched (chunks of
   ``plan_chunks(controller, runs, 2)`` lanes, the same chunks on 1 and 2 workers so the
   efficiency measures the cluster, not the chunk size).

Each Dask measurement starts its own LocalCluster; each task also reports its CPU time, so
the share of a core each worker got says whether other load starved it.  The cluster's
start-up (and each worker's first model load and compile of the batched plant) is timed
apart from the runs: a warm-up task per worker, of the measured chunk size, runs before
the clock starts.  The figures depend on the machine's load: say it (printed before and
after) beside them.
"""

from __future__ import annotations

import argparse
import os
import time

from wmr_design.config import Config, apply_preset
from wmr_design.experiments import montecarlo as mc


def _timed(*task):
    """A task that also returns its CPU time (the workers' share of the cores)."""
    t = time.process_time()
    mc._runs_task(*task)
    return time.process_time() - t


def _lanes(cfg, args) -> None:
    seeds = mc.run_seeds(1, max(args.lanes))
    mc.one_run(cfg, args.controller, args.case, seeds[0], None, 0.01)      # load the model
    n_scalar = 3
    t = time.perf_counter()
    for s in seeds[:n_scalar]:
        mc.one_run(cfg, args.controller, args.case, s, None, args.duration)
    scalar = n_scalar / (time.perf_counter() - t)
    print(f"scalar loop: {scalar:.3f} runs/s ({args.duration:g} s simulated each, "
          f"{scalar * args.duration:.1f} x real time)")
    print("| lanes | batched runs/s | x scalar | s per run |")
    print("|---:|---:|---:|---:|")
    for n in args.lanes:
        mc.lane_runs(cfg, args.controller, args.case, seeds[:n], None, 0.01)   # compile
        t = time.perf_counter()
        mc.lane_runs(cfg, args.controller, args.case, seeds[:n], None, args.duration)
        rate = n / (time.perf_counter() - t)
        print(f"| {n} | {rate:.3f} | {rate / scalar:.2f} | {1 / rate:.3f} |", flush=True)


def _rate(cfg, n_workers: int, args, chunk: int,
          batched: bool) -> tuple[float, float, float]:
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        warm_seeds = mc.run_seeds(0, chunk)
        warm = [client.submit(mc._runs_task, cfg, args.controller, args.case, warm_seeds, None,
                              0.01, batched, pure=False, workers=[w])
                for w in client.scheduler_info()["workers"]]
        client.gather(warm)
        startup = time.perf_counter() - t0
        seeds = mc.run_seeds(1, args.runs)
        t1 = time.perf_counter()
        futures = [client.submit(_timed, cfg, args.controller, args.case, seeds[i:i + chunk],
                                 None, args.duration, batched, pure=False)
                   for i in range(0, args.runs, chunk)]
        cpu = sum(client.gather(futures))
        elapsed = time.perf_counter() - t1
    return args.runs / elapsed, startup, cpu / (elapsed * n_workers)


def _dask(cfg, args, path: str) -> float:
    batched = path == "batched"
    chunk, _ = mc.plan_chunks(args.controller, args.runs, 2, batch=batched or None)
    chunk = chunk if batched else 1
    label = f"{path} ({chunk} runs per task)"
    r1, s1, c1 = _rate(cfg, 1, args, chunk, batched)
    print(f"{label}, 1 worker : {r1:.3f} runs/s (start-up {s1:.1f} s; the worker got "
          f"{c1:.0%} of a core)", flush=True)
    r2, s2, c2 = _rate(cfg, 2, args, chunk, batched)
    print(f"{label}, 2 workers: {r2:.3f} runs/s (start-up {s2:.1f} s; each worker got "
          f"{c2:.0%} of a core)")
    print(f"{label}: per CPU-second {r1 / c1:.3f} and {r2 / (2 * c2):.3f} runs (CPU-time "
          f"efficiency {(r2 / (2 * c2)) / (r1 / c1):.0%}); scaling efficiency "
          f"{r2 / (2 * r1):.0%} (speed-up {r2 / r1:.2f}x)", flush=True)
    return r2


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    ap.add_argument("--preset", default="realistic")
    ap.add_argument("--controller", default="fixed-pd")
    ap.add_argument("--case", default="A")
    ap.add_argument("--lanes", type=int, nargs="*", default=[1, 2, 4, 8, 16, 32, 64],
                    help="lane counts of part 1 (none: skip it)")
    ap.add_argument("--paths", nargs="*", default=["scalar", "batched"],
                    choices=["scalar", "batched"], help="paths of part 2 (none: skip it)")
    args = ap.parse_args()
    cfg = apply_preset(Config(), args.preset) if args.preset != "none" else Config()
    print(f"{args.controller}, case {args.case}, preset {args.preset}; load before: "
          f"{os.getloadavg()}  cores: {os.cpu_count()}", flush=True)
    if args.lanes:
        _lanes(cfg, args)
    rates = {path: _dask(cfg, args, path) for path in args.paths}
    if len(rates) == 2:
        print(f"2 workers, batched / scalar: {rates['batched'] / rates['scalar']:.2f}x")
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
