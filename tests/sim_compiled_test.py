"""The compiled loop (``wmr_design.sim.traced``) is the Python loop bit for bit, on random
configurations; its trace is cached on disk and traced again when the entry is unusable."""

import dataclasses
import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wmr_design.config import Arena, Config, load_preset
from wmr_design.planning.trajectory import build_trajectory
from wmr_design.runtime.hlc import AFTPD, PSOPD, FixedPD, SpeedCorrected
from wmr_design.runtime.reference import Reference, ReferenceSelector
from wmr_design.sim import traced
from wmr_design.sim.closed_loop import make_llc, run_loop
from wmr_design.sim.disturbances import angular_perturbation, stream

CFG = Config()
PATH = np.array([[0.5, 0.5], [1.3, 0.5], [1.3, 1.2]])
N = 3


@pytest.fixture(scope="module")
def l_traj():
    return build_trajectory(PATH, CFG, initial_heading=0.0)


def _controller(kind, cfg, batch):
    if kind == "aft-pd":
        return AFTPD.from_config(cfg)
    if kind == "fuzzy-pd":                       # AFT-PD without the LS adaptation
        return AFTPD.from_config(cfg, adapt=False)
    if batch is not None:
        g = np.random.default_rng(4).uniform(0.2, 2.0, (batch, 6))
        g[:, 1::2] *= 0.05
        return PSOPD.from_config(cfg, gains=g, batch=batch)
    return FixedPD.from_config(cfg)


def _run(cfg, kind, reference, n_steps, compiled, *, batch=None, case="A", seed=3,
         arena=None):
    hlc = _controller(kind, cfg, batch)
    llc = make_llc(cfg, batch=batch)
    pert = (angular_perturbation(cfg.disturbance, n_steps, cfg.llc.sample_time,
                                 stream(seed, "case C")) if case == "C" else None)
    rec = run_loop(cfg, (0.5, 0.55, 0.1), n_steps, hlc=hlc, llc=llc, reference=reference(),
                   payload=case == "B", perturbation=pert, seed=seed, arena=arena,
                   batch=batch, compiled=compiled)
    return rec, hlc, llc


def _assert_same(a, b):
    """Bit for bit: the series, the gains, the final state and the objects' state."""
    (ra, ha, la), (rb, hb, lb) = a, b
    for name in ra.series:
        np.testing.assert_array_equal(ra.series[name], rb.series[name], err_msg=name)
    for name in ra.gains:
        np.testing.assert_array_equal(ra.gains[name], rb.gains[name], err_msg=name)
    np.testing.assert_array_equal(ra.final_state, rb.final_state)
    for key, value in ha.last.to_dict().items():
        np.testing.assert_array_equal(np.asarray(value, float),
                                      np.asarray(hb.last.to_dict()[key], float), err_msg=key)
    for key, value in la.last.to_dict().items():
        np.testing.assert_array_equal(value, lb.last.to_dict()[key], err_msg=key)
    np.testing.assert_array_equal(la.pi_left.saturated, lb.pi_left.saturated)
    if isinstance(ha, AFTPD):
        assert ha.centers == hb.centers
        for loop_a, loop_b in zip((ha.loop_x, ha.loop_y, ha.loop_theta),
                                  (hb.loop_x, hb.loop_y, hb.loop_theta)):
            if loop_a.adapter_p is not None:
                np.testing.assert_array_equal(loop_a.adapter_p.rls.covariance,
                                              loop_b.adapter_p.rls.covariance)
                np.testing.assert_array_equal(loop_a.adapter_d.rls.covariance,
                                              loop_b.adapter_d.rls.covariance)


@settings(max_examples=8, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["aft-pd", "fuzzy-pd", "fixed-pd"]),
       quantum=st.sampled_from([1.0, 0.113]), hlc_every=st.sampled_from([1, 2, 5]),
       use_offset=st.booleans(), offset_output=st.sampled_from(["error", "pwm"]),
       mode=st.sampled_from(["nearest", "timed", "step"]), case=st.sampled_from("ABC"),
       adaptive=st.booleans(), arena=st.sampled_from([(3.0, 2.4), (2.0, 1.5)]),
       batch=st.sampled_from([None, N]))
def test_compiled_equals_python(l_traj, kind, quantum, hlc_every, use_offset, offset_output,
                                mode, case, adaptive, arena, batch):
    if batch is not None and kind != "fixed-pd":
        batch = None                          # AFT-PD runs one robot (a batch refuses it)
    cfg = dataclasses.replace(
        CFG, camera=dataclasses.replace(CFG.camera, centroid_quantum_px=quantum),
        hlc=dataclasses.replace(CFG.hlc, sample_time=hlc_every * CFG.llc.sample_time,
                                reference_mode="timed" if mode == "timed" else "nearest",
                                adaptive_fusion=adaptive),
        llc=dataclasses.replace(CFG.llc, use_offset=use_offset, offset_output=offset_output))

    def reference():
        if mode == "step":
            return Reference(0.5, 0.55, 1.1, 0.0, 0.0)
        return ReferenceSelector.from_config(l_traj, cfg, batch=batch)

    runs = [_run(cfg, kind, reference, 700, compiled, batch=batch, case=case,
                 arena=Arena(*arena)) for compiled in (True, False)]
    _assert_same(*runs)


def test_the_realistic_plant_compiles_the_same(l_traj):
    """A model with more states (backlash, slip) and other encoder states: the same runs."""
    cfg = load_preset("realistic")
    runs = [_run(cfg, "aft-pd", lambda: ReferenceSelector.from_config(l_traj, cfg), 1500,
                 compiled) for compiled in (True, False)]
    _assert_same(*runs)
    assert runs[0][0].final_state.size > 7


def test_a_controller_the_trace_cannot_take_runs_in_python(l_traj, monkeypatch):
    """A wrapped controller (SpeedCorrected) is not traced: the loop runs on the objects."""
    def refuse(*args, **kwargs):
        raise AssertionError("traced")

    monkeypatch.setattr(traced.CompiledLoop, "__init__", refuse)
    hlc = SpeedCorrected(FixedPD.from_config(CFG))
    rec = run_loop(CFG, (0.5, 0.55, 0.1), 300, hlc=hlc,
                   reference=ReferenceSelector.from_config(l_traj, CFG))
    assert np.all(np.isfinite(rec.series["x"]))
    assert not traced.traceable(hlc, make_llc(CFG), None)


def _cache_entries(tmp_path):
    return sorted(tmp_path.glob("loop_*.json"))


@pytest.fixture
def traces(tmp_path, monkeypatch):
    """The traces made in this test (one entry each), with an empty disk cache in
    ``tmp_path`` and an empty process cache."""
    monkeypatch.setenv("WMR_DESIGN_CACHE", str(tmp_path))
    monkeypatch.setattr(traced.CompiledLoop, "_cache", {})
    calls = []
    trace = traced.CompiledLoop._trace

    def counting(self, held):
        calls.append(held)
        return trace(self, held)

    monkeypatch.setattr(traced.CompiledLoop, "_trace", counting)
    return calls


def test_the_trace_is_cached_on_disk_and_retraced_when_unusable(l_traj, tmp_path, traces):
    calls = traces

    def run():
        traced.CompiledLoop._cache.clear()       # a new process: only the disk cache
        return _run(CFG, "fixed-pd", lambda: ReferenceSelector.from_config(l_traj, CFG), 200,
                    True)

    first = run()
    assert len(calls) == 1 and len(_cache_entries(tmp_path)) == 1
    second = run()
    assert len(calls) == 1                       # loaded, not traced
    _assert_same(first, second)
    entry = _cache_entries(tmp_path)[0]
    entry.write_text("{not json")                # a damaged entry: traced again
    _assert_same(first, run())
    assert len(calls) == 2
    meta = json.loads(entry.read_text())
    meta["library"] = str(tmp_path / "gone.so")  # its library removed: traced again
    entry.write_text(json.dumps(meta))
    _assert_same(first, run())
    assert len(calls) == 3


def test_a_sweep_of_aft_pd_design_parameters_runs_one_trace(l_traj, traces):
    """The gain range, input scales, fusion scale and LS target are inputs of the trace: a
    sweep of them compiles once, and each run is still the Python loop's."""
    calls = traces
    fuzzy, ls = CFG.hlc.fuzzy, CFG.hlc.least_squares
    variants = [
        dataclasses.replace(fuzzy, gain_low=1.0, gain_high=3.0),
        dataclasses.replace(fuzzy, position_error_scale=0.01, angle_rate_scale=0.7,
                            fusion_error_scale=0.02),
        None]
    for fz in variants:
        target = dataclasses.replace(ls, reference_time_constant=0.1) if fz is None else ls
        cfg = dataclasses.replace(CFG, hlc=dataclasses.replace(CFG.hlc, fuzzy=fz or fuzzy,
                                                               least_squares=target))
        runs = [_run(cfg, "aft-pd", lambda c=cfg: ReferenceSelector.from_config(l_traj, c), 400,
                     compiled) for compiled in (True, False)]
        _assert_same(*runs)
    assert len(calls) == 1


def test_runs_in_threads_equal_the_serial_runs(l_traj):
    """The compiled calls release the interpreter lock: two threads' runs (a Dask worker
    with two threads) each equal their serial run (each thread has its own plant, whose
    compiled call owns its buffers; the loop's call keeps no state of its own)."""
    from concurrent.futures import ThreadPoolExecutor

    def run(kind_seed):
        kind, seed = kind_seed
        return _run(CFG, kind, lambda: ReferenceSelector.from_config(l_traj, CFG), 1500, True,
                    seed=seed)

    jobs = [("aft-pd", 1), ("aft-pd", 2), ("fixed-pd", 3), ("fixed-pd", 4)]
    serial = [run(job) for job in jobs]
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = list(pool.map(run, jobs))
    for a, b in zip(serial, threaded):
        _assert_same(a, b)
