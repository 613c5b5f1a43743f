"""Speed of the closed-loop simulator (issue 4 targets).

Run with ``python3 -m pytest -m benchmark --benchmark-enable tests/sim_benchmark_test.py -s``.
The machine's 2 cores are shared by several engineers, so wall-clock numbers are
noisy; the assertions use the process's CPU clock (``time.process_time``, the cost on
one core), and the printed lines give both.

Targets asserted (issue 11): the full two-layer loop (AFT-PD, LLC, dynamics, camera and
encoder models) >= 60x faster than real time on one core; the whole ``simulate`` command,
start-up included, >= 40x; our plant stepping against python-control's
``input_output_response`` on the same unicycle model and horizon (20 s at 1 ms), ratio
printed.  PSO tuning (30 particles x 50 iterations on the step-response cost, memoized as
``pso_tuning`` runs it) <= 8 s; the printed line also gives the same swarm with every
evaluation simulated and the part of that the plant's step alone costs.
"""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import numpy as np
import pytest

from wmr_design.config import Config
from wmr_design.experiments.scenario import default_trajectory, make_controller
from wmr_design.sim.closed_loop import simulate

pytestmark = pytest.mark.benchmark
CFG = Config()


def _timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def test_benchmark_closed_loop_real_time_factor(benchmark):
    traj = default_trajectory(CFG)
    ctrl = make_controller("aft-pd", CFG)
    simulate(CFG, traj, ctrl, duration=1.0)            # build and compile once
    cpu = []

    def run():
        res, _, c = _timed(lambda: simulate(CFG, traj, ctrl, duration=20.0))
        cpu.append(c)
        return res

    benchmark.pedantic(run, rounds=5, iterations=1)
    factor = 20.0 / min(cpu)
    print(f"\nclosed loop (AFT-PD, 20 s simulated): {min(cpu):.3f} s CPU, "
          f"{factor:.1f}x real time on one core")
    assert factor >= 60.0


def test_benchmark_simulate_command_real_time_factor(benchmark):
    """The whole ``wmr-design simulate`` command, start-up included (interpreter, imports,
    planning, the compiled plant from the cache, the AFT-PD run on the default scenario,
    the metrics), as the CPU time of the child process against the simulated time."""
    import json
    import resource
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    cmd = [sys.executable, "-m", "wmr_design.cli", "simulate", "--json"]
    subprocess.run(cmd, check=True, capture_output=True, cwd=root)   # fills the compile cache
    cpu, out = [], {}

    def run():
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        p = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=root)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
        out.update(json.loads(p.stdout))

    benchmark.pedantic(run, rounds=5, iterations=1)   # the minimum: the machine is shared
    factor = out["duration_s"] / min(cpu)
    print(f"\nsimulate command (AFT-PD, {out['duration_s']:.1f} s simulated): {min(cpu):.2f} s CPU "
          f"with start-up, {factor:.1f}x real time (issue 11 target: 40x)")
    assert factor >= 40.0


def _load_comparison():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "sim_vs_python_control.py"
    spec = importlib.util.spec_from_file_location("sim_vs_python_control", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmark_ours_vs_python_control(benchmark):
    import control as ct

    m = _load_comparison()
    t = np.linspace(0.0, m.HORIZON, int(round(m.HORIZON / m.DT)) + 1)
    plant = m.ours_plant()
    sys = ct.nlsys(lambda _t, x, u, _p: [u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]],
                   None, states=3, inputs=2, outputs=3)
    u_mid, u_pts = m.inputs(t[:-1] + m.DT / 2), m.inputs(t)
    ours = [_timed(lambda: m.run_ours(plant, t, u_mid))[2] for _ in range(3)]
    theirs = [_timed(lambda: m.run_control(sys, t, u_pts))[2] for _ in range(3)]
    benchmark.pedantic(lambda: m.run_ours(plant, t, u_mid), rounds=3, iterations=1)
    ratio = min(theirs) / min(ours)
    print(f"\nunicycle 20 s at 1 ms: ours {min(ours) * 1e3:.1f} ms CPU, python-control "
          f"input_output_response {min(theirs) * 1e3:.1f} ms CPU, ratio {ratio:.1f}x")
    assert ratio > 1.0


def _plant_cpu_per_robot_sample(n: int = 300, steps: int = 200) -> float:
    """CPU seconds of one robot's plant step alone (the compiled map over ``n`` robots)."""
    from wmr_design.sim.closed_loop import model_for, plant_for

    plant = plant_for(CFG, False, n)
    x = np.repeat(model_for(CFG).initial_state(0.0, 0.0, 0.0)[:, None], n, axis=1)
    u = [np.full(n, 100.0), np.full(n, 120.0)]
    c0 = time.process_time()
    for _ in range(steps):
        x = plant(x, u)
    return (time.process_time() - c0) / (steps * n)


def test_benchmark_pso_tuning_30_by_50(benchmark):
    """Stage 1 of ``pso_tuning``: PD_theta on the step-response cost, the swarm batched and
    memoized as ``pso_tuning`` runs it; then every evaluation simulated, for comparison."""
    from wmr_design.experiments.pso_tuning import step_cost
    from wmr_design.runtime.pso import pso_minimize

    step_cost(CFG, [[1.0, 0.01]])                        # compile the loop once
    out = {}

    def run():
        res, wall, cpu = _timed(lambda: pso_minimize(lambda X: step_cost(CFG, X), 2, CFG.pso,
                                                     memoize=True))
        out.update(wall=wall, cpu=cpu, res=res)
        return res

    benchmark.pedantic(run, rounds=1, iterations=1)
    r = out["res"]
    plain, wall, cpu = _timed(lambda: pso_minimize(lambda X: step_cost(CFG, X), 2, CFG.pso))
    samples = r.n_evaluations * (round(CFG.sim.step_duration / CFG.llc.sample_time) + 1)
    floor = samples * _plant_cpu_per_robot_sample()
    print(f"\nPSO {CFG.pso.n_particles} x {CFG.pso.n_iterations} on the step cost: "
          f"{out['cpu']:.1f} s CPU ({out['wall']:.1f} s wall), {r.n_evaluations} evaluations "
          f"of {r.n_distinct} distinct positions, best J {r.best_cost:.5g} at "
          f"{np.round(r.best_position, 4).tolist()} (issue 11 target: 8 s); every evaluation "
          f"simulated: {cpu:.1f} s CPU ({wall:.1f} s wall), of which the plant's step alone "
          f"over the {samples} robot-samples: {floor:.1f} s")
    s = CFG.pso
    assert r.n_evaluations == plain.n_evaluations == s.n_particles * (s.n_iterations + 1)
    np.testing.assert_array_equal(r.history, plain.history)     # the same swarm
    assert r.n_distinct < r.n_evaluations
    assert out["cpu"] <= 8.0
