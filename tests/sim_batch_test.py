"""The batched closed loop (``run_loop(..., batch=n)``) equals the scalar loop, candidate by
candidate, on random configurations; what it cannot model is refused by name."""

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wmr_design.config import Arena, Config
from wmr_design.planning.trajectory import build_trajectory
from wmr_design.runtime.hlc import AFTPD, PSOPD, FixedPD
from wmr_design.runtime.reference import ReferenceSelector
from wmr_design.sim.closed_loop import (SimulationError, make_llc, run_loop, simulate,
                                        simulate_batch, simulate_step)

CFG = Config()
TOL = 1e-9
N = 3
PATH = np.array([[0.5, 0.5], [1.3, 0.5], [1.3, 1.2]])
SERIES = ("x", "y", "theta", "x_hat", "y_hat", "theta_hat", "x_d", "y_d", "theta_d", "n_l",
          "n_r", "pwm_l", "pwm_r", "v", "omega", "k")


@pytest.fixture(scope="module")
def l_traj():
    return build_trajectory(PATH, CFG, initial_heading=0.0)


def _gains(rng):
    g = rng.uniform(0.0, 2.0, (N, 6))
    g[:, 1::2] *= 0.05                   # k_D: small, as the PSO finds them
    return g


def _config(quantum, arena, hlc_every, use_offset, offset_output, mode, adaptive, noise):
    return dataclasses.replace(
        CFG,
        camera=dataclasses.replace(CFG.camera, centroid_quantum_px=quantum,
                                   centroid_noise_px=noise),
        hlc=dataclasses.replace(CFG.hlc, sample_time=hlc_every * CFG.llc.sample_time,
                                reference_mode=mode, adaptive_fusion=adaptive),
        llc=dataclasses.replace(CFG.llc, use_offset=use_offset, offset_output=offset_output),
    ), Arena(width=arena[0], height=arena[1])


def _assert_equal(batch_series, scalar_series, i):
    for name in SERIES:
        np.testing.assert_allclose(batch_series[name][i], scalar_series[name], rtol=0, atol=TOL,
                                   err_msg=f"candidate {i}, series {name}")


@settings(max_examples=6, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(quantum=st.sampled_from([1.0, 0.5, 0.25]),
       arena=st.sampled_from([(3.0, 2.4), (2.0, 1.5), (4.5, 3.0)]),
       hlc_every=st.sampled_from([1, 2, 5]),
       use_offset=st.booleans(), offset_output=st.sampled_from(["error", "pwm"]),
       mode=st.sampled_from(["nearest", "timed"]), case=st.sampled_from(["A", "B", "C"]),
       adaptive=st.booleans(), noise=st.sampled_from([0.0, 0.3, 1.0]),
       seed=st.integers(0, 2**16))
def test_batched_path_runs_equal_the_scalar_loop(l_traj, quantum, arena, hlc_every, use_offset,
                                                 offset_output, mode, case, adaptive, noise,
                                                 seed):
    cfg, ar = _config(quantum, arena, hlc_every, use_offset, offset_output, mode, adaptive, noise)
    gains = _gains(np.random.default_rng(seed))
    start = (0.5, 0.56, 0.1)
    swarm = PSOPD.from_config(cfg, gains=gains, batch=N)
    out = simulate_batch(cfg, l_traj, swarm, case=case, seed=seed, start=start, duration=1.2,
                         arena=ar)
    assert out.series["x"].shape == (N, 1201) and out.series["t"].shape == (1201,)
    for i in range(N):
        r = simulate(cfg, l_traj, PSOPD.from_config(cfg, gains=gains[i]), case=case, seed=seed,
                     start=start, duration=1.2, arena=ar)
        _assert_equal(out.series, {name: getattr(r, name) for name in SERIES}, i)
        for name in ("kp_x", "kd_theta"):
            np.testing.assert_allclose(out.gains[name][i], r.gains[name], rtol=0, atol=TOL)


@settings(max_examples=4, deadline=None)
@given(hlc_every=st.sampled_from([1, 3]), use_offset=st.booleans(), adaptive=st.booleans(),
       quantum=st.sampled_from([1.0, 0.5]), seed=st.integers(0, 2**16))
def test_batched_step_tests_equal_the_scalar_loop(hlc_every, use_offset, adaptive, quantum, seed):
    cfg, _ = _config(quantum, (3.0, 2.4), hlc_every, use_offset, "error", "nearest", adaptive, 0.3)
    gains = _gains(np.random.default_rng(seed))
    rec = simulate_step(cfg, FixedPD.from_config(cfg, gains=gains, batch=N), seed=seed,
                        duration=1.0)
    for i in range(N):
        one = simulate_step(cfg, FixedPD.from_config(cfg, gains=gains[i]), seed=seed, duration=1.0)
        _assert_equal(rec.series, one.series, i)
        np.testing.assert_allclose(rec.final_state[:, i], one.final_state, rtol=0, atol=TOL)


def test_batched_selector_equals_one_selector_per_candidate(l_traj):
    rng = np.random.default_rng(1)
    batch = ReferenceSelector.from_config(l_traj, CFG, batch=5)
    singles = [ReferenceSelector.from_config(l_traj, CFG) for _ in range(5)]
    pose = np.array([[0.5] * 5, [0.5] * 5, [0.0] * 5])
    for k in range(400):
        pose = pose + rng.normal(0.0, 3e-3, pose.shape) + [[0.003], [0.0015], [0.004]]
        ref = batch.select(tuple(pose), k * 1e-3)
        for i, sel in enumerate(singles):
            one = sel.select(tuple(pose[:, i]), k * 1e-3)
            assert (ref.index[i], ref.x[i], ref.theta[i], ref.v[i]) == (one.index, one.x,
                                                                        one.theta, one.v)
    assert batch.index.max() > 10          # the robots moved along the path


def test_the_batch_refuses_what_it_cannot_model(l_traj):
    g = np.ones((2, 6))
    swarm = PSOPD.from_config(CFG, gains=g, batch=2)
    fixed = dataclasses.replace(CFG, llc=dataclasses.replace(CFG.llc, arithmetic="fixed"))
    with pytest.raises(SimulationError, match="llc.arithmetic"):
        simulate_step(fixed, PSOPD.from_config(fixed, gains=g, batch=2), duration=0.01)
    edge = dataclasses.replace(CFG, encoder=dataclasses.replace(CFG.encoder,
                                                                estimator="edge_timing"))
    with pytest.raises(SimulationError, match="encoder.estimator"):
        simulate_step(edge, PSOPD.from_config(edge, gains=g, batch=2), duration=0.01)
    with pytest.raises(SimulationError, match="'aft-pd' was not made for a batch"):
        run_loop(CFG, (1.0, 1.0, 0.0), 10, hlc=AFTPD.from_config(CFG),
                 reference=ReferenceSelector.from_config(l_traj, CFG, batch=2), batch=2)
    with pytest.raises(SimulationError, match="'nearest' selector for a batch of 2"):
        run_loop(CFG, (1.0, 1.0, 0.0), 10, hlc=swarm,
                 reference=ReferenceSelector.from_config(l_traj, CFG), batch=2)
    with pytest.raises(SimulationError, match="not a batch"):
        simulate_batch(CFG, l_traj, AFTPD.from_config(CFG), duration=0.01)
    with pytest.raises(Exception, match="online"):
        PSOPD.from_config(CFG, gains=g, batch=2, online=True)
    with pytest.raises(Exception, match=r"\(2, 6\) array"):
        PSOPD.from_config(CFG, gains=np.ones((3, 6)), batch=2)


@pytest.mark.parametrize("hlc_every,use_offset", [(1, False), (2, True)])
def test_the_numpy_batch_and_the_compiled_batch_agree(l_traj, hlc_every, use_offset):
    """Every sample on numpy arrays (compiled=False) or the regular ones as the compiled
    segments of the trace (sim.traced): the same runs (both are the scalar loop's, see above)."""
    cfg, _ = _config(1.0, (3.0, 2.4), hlc_every, use_offset, "pwm", "nearest", True, 0.3)
    gains = _gains(np.random.default_rng(5))

    def run(compiled):
        swarm = PSOPD.from_config(cfg, gains=gains, batch=N)
        llc = make_llc(cfg, batch=N)
        rec = run_loop(cfg, (0.5, 0.56, 0.1), 900, hlc=swarm, llc=llc,
                       reference=ReferenceSelector.from_config(l_traj, cfg, batch=N), seed=3,
                       batch=N, compiled=compiled)
        return rec, swarm.last.to_dict(), llc.last.to_dict(), llc.pi_left.saturated

    (a, hlc_a, llc_a, sat_a), (b, hlc_b, llc_b, sat_b) = run(True), run(False)
    for key in hlc_a:                    # the records of the last sample, written back
        np.testing.assert_allclose(np.asarray(hlc_a[key], float), np.asarray(hlc_b[key], float),
                                   rtol=0, atol=TOL, err_msg=key)
    for key in llc_a:
        np.testing.assert_allclose(llc_a[key], llc_b[key], rtol=0, atol=TOL, err_msg=key)
    assert np.array_equal(sat_a, sat_b) and sat_a.dtype == bool
    for name in SERIES:
        np.testing.assert_allclose(a.series[name], b.series[name], rtol=0, atol=TOL,
                                   err_msg=name)
    np.testing.assert_allclose(a.final_state, b.final_state, rtol=0, atol=TOL)
