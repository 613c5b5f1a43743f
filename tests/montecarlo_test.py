"""Monte-Carlo studies: seeds, reproducibility, the summary's statistics, outputs, Dask."""

from __future__ import annotations

import csv
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import wmr_design
from wmr_design.cli import main
from wmr_design.config import Config, load_preset
from wmr_design.experiments.montecarlo import (flat_rows, run_montecarlo, run_seeds, summarise)
from wmr_design.experiments.scenario import ExperimentError
from wmr_design.models.realistic import DRAWN_NAMES

_SHORT = 0.6      # simulated seconds per run: enough to move, cheap to repeat


def _study(runs=3, seed=5, case="C", scheduler="serial", **kw):
    return run_montecarlo(load_preset("realistic"), "fixed-pd", case, runs, seed, scheduler,
                          duration=_SHORT, progress=False, **kw)


def test_run_seeds_are_reproducible_distinct_and_extend_as_prefixes():
    a = run_seeds(11, 50)
    assert a == run_seeds(11, 50) and len(set(a)) == 50
    assert run_seeds(11, 20) == a[:20]
    assert run_seeds(12, 5) != a[:5]


def test_the_summary_matches_an_independent_calculation():
    values = [0.1, 0.4, 0.2, 0.7, 0.3]
    runs = [{"seed": i, "e_x": {"ame": v, "rmse": v / 2}, "e_y": {"ame": 0.0, "rmse": 0.0},
             "e_theta": {"ame": v, "rmse": v}, "reached_goal": i % 2 == 0, "params": {}}
            for i, v in enumerate(values)]
    s = summarise(runs)["e_x"]["ame"]
    mean, std = statistics.fmean(values), statistics.stdev(values)
    t_975_4 = 2.7764451051977987          # Student's t, 0.975 quantile, 4 degrees of freedom
    half = t_975_4 * std / np.sqrt(5)
    assert s["mean"] == pytest.approx(mean, rel=1e-12)
    assert s["std"] == pytest.approx(std, rel=1e-12)
    assert s["ci95"] == pytest.approx([mean - half, mean + half], rel=1e-9)
    assert (s["min"], s["max"]) == (0.1, 0.7)
    assert summarise(runs)["reached_goal"]["mean"] == pytest.approx(3 / 5)
    one = summarise(runs[:1])["e_x"]["ame"]
    assert one["std"] is None and one["ci95"] is None and one["mean"] == 0.1
    with pytest.raises(ExperimentError, match="at least one run"):
        summarise([])


def test_a_study_is_bit_identical_from_its_seed_and_each_run_draws_its_own_plant():
    a, b = _study(), _study()
    assert a.runs == b.runs
    assert [r["seed"] for r in a.runs] == run_seeds(5, 3)
    params = [r["params"] for r in a.runs]
    assert all(list(p) == list(DRAWN_NAMES) for p in params)
    assert params[0] != params[1]
    assert len({r["e_theta"]["rmse"] for r in a.runs}) == 3
    assert _study(seed=6).runs != a.runs
    # a shorter study is the prefix of a longer one: the runs are independent
    assert _study(runs=2).runs == a.runs[:2]


def test_the_ideal_plant_draws_nothing_and_varies_only_the_noise():
    res = run_montecarlo(Config(), "fixed-pd", "C", 2, 1, "serial", duration=_SHORT,
                         progress=False)
    assert res.plant == "ideal" and all(r["params"] == {} for r in res.runs)
    assert res.runs[0]["e_y"] != res.runs[1]["e_y"]


def test_runs_are_written_as_csv_and_parquet(tmp_path):
    import pyarrow.parquet as pq

    res = _study(runs=2)
    csv_path, pq_path = res.write(tmp_path / "out")
    rows = flat_rows(res.runs)
    with csv_path.open(encoding="utf-8") as fh:
        read = list(csv.DictReader(fh))
    assert [int(r["seed"]) for r in read] == [r["seed"] for r in res.runs]
    assert float(read[1]["e_theta_rmse"]) == rows[1]["e_theta_rmse"]
    table = pq.read_table(pq_path)
    assert table.column_names == list(rows[0])
    assert table.to_pylist() == rows
    assert table.schema.metadata[b"controller"] == b"fixed-pd"


def test_bad_requests_say_what_was_wrong():
    cfg = Config()
    with pytest.raises(ExperimentError, match="runs: expected an integer >= 1"):
        run_montecarlo(cfg, "fixed-pd", "A", 0, scheduler="serial")
    with pytest.raises(ExperimentError, match="controller"):
        run_montecarlo(cfg, "nope", "A", 1, scheduler="serial")
    with pytest.raises(ValueError, match="case"):
        run_montecarlo(cfg, "fixed-pd", "D", 1, scheduler="serial")
    with pytest.raises(ExperimentError, match="scheduler: expected"):
        run_montecarlo(cfg, "fixed-pd", "A", 1, scheduler="localhost:8786")


def test_the_command_prints_runs_and_summary_as_json(capsys, tmp_path):
    code = main(["montecarlo", "--controller", "fixed-pd", "--case", "B", "--runs", "2",
                 "--seed", "3", "--preset", "realistic", "--duration", str(_SHORT),
                 "--scheduler", "serial", "--out", str(tmp_path), "--json"])
    out = capsys.readouterr()
    assert code == 0
    data = json.loads(out.out)
    assert [r["seed"] for r in data["runs"]] == run_seeds(3, 2)
    run = data["runs"][0]
    assert set(run) == {"seed", "e_x", "e_y", "e_theta", "reached_goal", "params"}
    assert set(run["e_theta"]) == {"ame", "rmse"}
    for name in ("e_x", "e_y", "e_theta"):
        for stat in ("ame", "rmse"):
            assert set(data["summary"][name][stat]) == {"mean", "std", "ci95", "min", "max"}
            assert len(data["summary"][name][stat]["ci95"]) == 2
    assert (tmp_path / "runs.csv").exists() and (tmp_path / "runs.parquet").exists()
    assert "runs.parquet" in out.err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_distributed_runs_equal_the_embedded_and_serial_ones():
    """Start ``dask scheduler`` and ``dask worker`` on 127.0.0.1 and run the study there."""
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=str(Path(wmr_design.__file__).parents[1]))
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                                  "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5) as client:
                    if client.scheduler_info()["workers"]:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail("the dask scheduler and worker did not come up within 60 s")
            time.sleep(0.5)
        remote = _study(runs=2, scheduler=address)
        remote_lanes = _study(runs=3, scheduler=address, chunk=3, batch=True)  # one task
    finally:
        worker.terminate()
        scheduler.terminate()
        worker.wait(30)
        scheduler.wait(30)
    embedded = _study(runs=2, scheduler=None, workers=1)
    serial = _study(runs=2)
    assert remote.runs == serial.runs
    assert embedded.runs == serial.runs
    assert _study(runs=2, chunk=2).runs == serial.runs     # tasks of several runs
    scalar = _study(runs=3, batch=False)                   # the lanes of one task, scalar
    assert [r["seed"] for r in remote_lanes.runs] == [r["seed"] for r in scalar.runs]
    for a, b in zip(remote_lanes.runs, scalar.runs):
        assert a["params"] == b["params"] and a["reached_goal"] == b["reached_goal"]
        for name in ("e_x", "e_y", "e_theta"):
            assert a[name] == pytest.approx(b[name], rel=0, abs=1e-9)


def test_a_client_passed_in_runs_several_studies_and_stays_open():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        a = _study(runs=1, case="A", scheduler=client)
        b = _study(runs=1, case="B", scheduler=client)
        assert client.status == "running"
    assert a.runs == _study(runs=1, case="A").runs and b.case == "B"


def test_an_unreachable_scheduler_is_a_clear_error():
    with pytest.raises(RuntimeError, match="cannot connect"):
        run_montecarlo(Config(), "fixed-pd", "A", 1, scheduler=f"tcp://127.0.0.1:{_free_port()}",
                       progress=False, connect_timeout=2.0)


def test_a_runs_drawn_plant_is_the_plant_the_loop_steps():
    import copy

    from wmr_design.experiments.montecarlo import _trajectory
    from wmr_design.experiments.scenario import make_controller
    from wmr_design.sim.closed_loop import plant_for, simulate

    cfg = load_preset("realistic")
    traj = _trajectory(cfg)
    base = plant_for(cfg)
    bent = copy.copy(base)
    r = cfg.geometry.wheel_radius
    bent.params = base.model.params(values={"wheel_radius_r": 1.05 * r})

    def run(plant):
        return simulate(cfg, traj, make_controller("fixed-pd", cfg), seed=4, duration=1.0,
                        plant=plant)

    a, b, again = run(base), run(bent), run(base)
    assert np.array_equal(a.theta, again.theta)
    # the larger right wheel turns the robot left (CCW) on the same commands
    assert b.theta[-1] > a.theta[-1] + 1e-3


def test_the_plot_shows_one_box_per_statistic_and_metric():
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    res = _study(runs=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = res.plot()
    assert [ax.get_title() for ax in fig.axes] == ["e_x", "e_y", "e_theta"]
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["ame", "rmse"]
