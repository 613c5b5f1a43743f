"""Speed of the runtime controllers (issue 3 targets; the simulator runs them every 1 ms).

Run with ``python3 -m pytest -m benchmark --benchmark-enable tests/runtime_benchmark_test.py``.
The machine is shared by several engineers (2 cores), so wall-clock numbers are noisy
(a load of 3 on 2 cores doubles them): the controller benchmarks time with the process's
CPU clock (``time.process_time``, the cost of a step on one core, which is what the
simulator's budget is about) and assert on the median of many rounds, each of N steps on
varying inputs.  The scikit-fuzzy comparison times both sides with the same CPU clock.

Targets: AFT-PD step <= 50 us (issue; aim 20 us), fixed PD <= 5 us, LLC <= 10 us (aim 5 us),
``FuzzyGainTuner.evaluate`` >= 1000x faster than scikit-fuzzy's
``ControlSystemSimulation.compute`` on the same rule base.
"""

from __future__ import annotations

import itertools
import statistics
import time

import numpy as np
import pytest

from wmr_design.config import Config
from wmr_design.runtime import (AFTPD, KP_RULES, PSOPD, FixedPD, FuzzyGainTuner,
                                LowLevelController, Reference, ReferenceSelector)

CFG = Config()
N = 1000
RNG = np.random.default_rng(0)
_WALK = np.cumsum(RNG.normal(0, 1e-4, (N, 3)), axis=0) + (0.0, 0.02, 0.1)
POSES = [tuple(p) for p in _WALK.tolist()]
REF = Reference(0.0, 0.0, 0.0, 0.1, 0.05)


def _per_step(benchmark, name):
    us = benchmark.stats.stats.median / N * 1e6
    benchmark.extra_info[f"{name}_us_per_step"] = round(us, 3)
    return us


@pytest.mark.benchmark(group="hlc", timer=time.process_time)
def test_aft_pd_step(benchmark):
    ctl = AFTPD.from_config(CFG)

    def run():
        step = ctl.step
        for p in POSES:
            step(p, REF)

    benchmark(run)
    us = _per_step(benchmark, "aft_pd")
    assert us <= 50.0, f"AFT-PD step {us:.1f} us > 50 us"


@pytest.mark.benchmark(group="hlc", timer=time.process_time)
def test_fixed_pd_step(benchmark):
    ctl = FixedPD.from_config(CFG, adaptive_fusion=False)

    def run():
        step = ctl.step
        for p in POSES:
            step(p, REF)

    benchmark(run)
    us = _per_step(benchmark, "fixed_pd")
    assert us <= 5.0, f"fixed PD step {us:.2f} us > 5 us"


@pytest.mark.benchmark(group="llc", timer=time.process_time)
def test_llc_step(benchmark):
    llc = LowLevelController.from_config(CFG)
    inputs = [tuple(r) for r in (RNG.uniform(-1, 1, (N, 4)) * (0.1, 1.0, 3.0, 3.0)).tolist()]

    def run():
        step = llc.step
        for v, w, nl, nr in inputs:
            step(v, w, nl, nr)

    benchmark(run)
    us = _per_step(benchmark, "llc")
    assert us <= 10.0, f"LLC step {us:.2f} us > 10 us"


@pytest.mark.benchmark(group="reference", timer=time.process_time)
def test_reference_select_nearest(benchmark):
    s = np.arange(0.0, 5.0, 1e-3)
    traj = type("T", (), dict(t=s / 0.1, x=s, y=0 * s, theta=0 * s, v=0 * s + 0.1, omega=0 * s))
    sel = ReferenceSelector(traj, window=CFG.hlc.reference_window)
    poses = [(1e-4 * i, 0.01, 0.0) for i in range(N)]

    def run():
        sel.reset()
        for p in poses:
            sel.select(p, 0.0)

    benchmark(run)
    _per_step(benchmark, "select_nearest")


def _skfuzzy_simulation():
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    names = ("NB", "NS", "ZE", "PS", "PB")
    e = ctrl.Antecedent(np.linspace(-1, 1, 201), "e")
    de = ctrl.Antecedent(np.linspace(-1, 1, 201), "de")
    u = ctrl.Consequent(np.linspace(0, 1, 101), "u")
    for var in (e, de):
        for name, c in zip(names, (-1.0, -0.5, 0.0, 0.5, 1.0)):
            var[name] = fuzz.trimf(var.universe, [c - 0.5, c, c + 0.5])
    for name, c in zip("SMB", (0.0, 0.5, 1.0)):
        u[name] = fuzz.trimf(u.universe, [c - 0.5, c, c + 0.5])
    rules = [ctrl.Rule(e[a] & de[b], u[KP_RULES[i][j]])
             for (i, a), (j, b) in itertools.product(enumerate(names), repeat=2)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.mark.benchmark(group="fuzzy", timer=time.process_time)
def test_fuzzy_evaluate_vs_scikit_fuzzy(benchmark):
    """Same 25-rule base (Table 2), inputs and sets; scikit-fuzzy infers Mamdani with
    centroid defuzzification, ours zero-order Sugeno (eq 11), so only the speed is compared."""
    sim = _skfuzzy_simulation()
    inputs = [tuple(r) for r in RNG.uniform(-0.99, 0.99, (N, 2))]
    sk = []
    for e, de in inputs[:40]:
        sim.input["e"] = e
        sim.input["de"] = de
        t0 = time.process_time()
        sim.compute()
        sk.append(time.process_time() - t0)
        assert 0.0 <= sim.output["u"] <= 1.0
    tuner = FuzzyGainTuner(KP_RULES)

    def run():
        ev = tuner.evaluate
        for e, de in inputs:
            ev(e, de)

    benchmark(run)
    ours = benchmark.stats.stats.median / N
    theirs = statistics.median(sk)
    benchmark.extra_info["evaluate_us"] = round(ours * 1e6, 3)
    benchmark.extra_info["skfuzzy_compute_us"] = round(theirs * 1e6, 1)
    benchmark.extra_info["speedup"] = round(theirs / ours)
    print(f"\nevaluate {ours * 1e6:.2f} us, scikit-fuzzy compute {theirs * 1e6:.0f} us, "
          f"ratio {theirs / ours:.0f}x")
    assert theirs / ours >= 1000.0, f"only {theirs / ours:.0f}x faster than scikit-fuzzy"


@pytest.mark.benchmark(group="pso-pd", timer=time.process_time)
def test_pso_pd_online_retune(benchmark):
    """One online re-tune: the default 10 x 10 swarm on a 10-step unicycle prediction
    (adaptive fusion, so the Table 4 tuner is evaluated per candidate and step)."""
    ctl = PSOPD.from_config(CFG, online=True)
    pose = (0.0, 0.03, 0.1)
    benchmark(ctl.retune, pose, REF)
    ms = benchmark.stats.stats.median * 1e3
    per_sample = ms * 1e3 / CFG.pso.online_every
    benchmark.extra_info["retune_ms"] = round(ms, 2)
    benchmark.extra_info["amortised_us_per_sample"] = round(per_sample, 1)
    print(f"\nre-tune {ms:.2f} ms, every {CFG.pso.online_every} samples: "
          f"{per_sample:.1f} us per 1 ms sample")
    assert ms <= 50.0
