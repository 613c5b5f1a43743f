"""Lanes of the batched loop that are runs of their own: per-lane plant parameters and
per-lane seeds (camera noise, case C perturbation), each lane equal to the scalar run."""

import dataclasses

import numpy as np
import pytest

from wmr_design.config import Arena, Config, load_preset
from wmr_design.models.realistic import draw_parameters
from wmr_design.planning.trajectory import build_trajectory
from wmr_design.runtime.hlc import FixedPD
from wmr_design.sim.closed_loop import (SimulationError, lane_seeds, model_for, plant_for,
                                        run_loop, simulate, simulate_batch)
from wmr_design.sim.disturbances import stream
from wmr_design.sim.plant import Plant
from wmr_design.sim.sensors import OverheadCamera

TOL = 1e-9
PATH = np.array([[0.5, 0.5], [1.3, 0.5], [1.3, 1.2]])
SERIES = ("x", "y", "theta", "x_hat", "y_hat", "theta_hat", "x_d", "y_d", "theta_d", "n_l",
          "n_r", "pwm_l", "pwm_r", "v", "omega", "k")
SEEDS = [3, 17, 40_001]


@pytest.fixture(scope="module")
def realistic():
    return load_preset("realistic")


def _table1(cfg, n):
    one = FixedPD.from_config(cfg)
    row = [one.pd_x.kp, one.pd_x.kd, one.pd_y.kp, one.pd_y.kd, one.pd_theta.kp, one.pd_theta.kd]
    return np.tile(row, (n, 1))


def _drawn(cfg, seeds, payload=False):
    model = model_for(cfg)
    values = [draw_parameters(cfg, stream(s, "plant")) for s in seeds]
    return values, np.column_stack([model.params(payload=payload, values=v) for v in values])


@pytest.mark.parametrize("compiled", [True, False])
def test_a_batched_plant_steps_each_lane_with_its_own_parameters(realistic, compiled):
    model = model_for(realistic)
    _, p = _drawn(realistic, SEEDS, payload=True)
    n = len(SEEDS)
    batch = Plant(model.step, p, compiled=compiled, batch=n, model=model)
    assert np.array_equal(batch.lane_params(), p)
    rng = np.random.default_rng(0)
    x = batch.initial_state(1.0, 1.2, 0.3)
    assert x.shape == (len(model.state_names), n) and np.all(x == x[:, :1])
    singles = [Plant(model.step, p[:, i], compiled=compiled, model=model) for i in range(n)]
    xs = [x[:, i].copy() for i in range(n)]
    for _ in range(30):
        u = rng.uniform(-255, 255, (2, n))
        x = batch(x, [u[0], u[1]])
        xs = [s(xi, u[:, i]) for i, (s, xi) in enumerate(zip(singles, xs))]
    for i in range(n):
        np.testing.assert_allclose(x[:, i], xs[i], rtol=0, atol=TOL)
    # the lanes differ: each stepped its own plant
    assert not np.allclose(x[:, 0], x[:, 1])


def test_with_params_shares_the_step_and_checks_the_shape(realistic):
    base = plant_for(realistic, batch=3)
    _, p = _drawn(realistic, SEEDS)
    lanes = base.with_params(p)
    assert lanes._fast is base._fast and np.array_equal(lanes.lane_params(), p)
    assert np.array_equal(base.lane_params()[:, 0], model_for(realistic).params())  # untouched
    one = lanes.with_params(p[:, 0])                      # one vector: every lane
    assert np.array_equal(one.lane_params(), np.repeat(p[:, :1], 3, axis=1))
    with pytest.raises(ValueError, match=r"\(16, 3\) matrix"):
        base.with_params(p[:, :2])
    with pytest.raises(ValueError, match="16 values"):
        plant_for(realistic).with_params(p)


def test_a_camera_with_a_generator_per_lane_draws_what_each_scalar_camera_draws():
    cfg = Config()
    cam = dataclasses.replace(cfg.camera, centroid_noise_px=0.4, centroid_quantum_px=0.25)
    lanes = OverheadCamera(cam, Arena(), cfg.markings, [stream(s, "camera") for s in SEEDS],
                           1e-3, batch=3)
    singles = [OverheadCamera(cam, Arena(), cfg.markings, stream(s, "camera"), 1e-3)
               for s in SEEDS]
    pose = np.array([[1.0, 1.3, 0.7], [1.2, 0.4, 2.0], [0.1, -2.0, 3.1]])
    for _ in range(5):
        got = lanes.measure(*pose)
        for i, one in enumerate(singles):
            assert tuple(float(g[i]) for g in got) == one.measure(*pose[:, i])
    with pytest.raises(Exception, match="one generator per candidate"):
        OverheadCamera(cam, Arena(), cfg.markings, [stream(1, "camera")] * 2, 1e-3, batch=3)


@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_lanes_with_their_own_plant_and_seed_equal_the_scalar_runs(realistic, case):
    traj = build_trajectory(PATH, realistic, initial_heading=0.0)
    n = len(SEEDS)
    _, p = _drawn(realistic, SEEDS, payload=case == "B")
    plant = plant_for(realistic, payload=case == "B", batch=n).with_params(p)
    start = (0.5, 0.56, 0.1)
    swarm = FixedPD.from_config(realistic, gains=_table1(realistic, n), batch=n)
    out = simulate_batch(realistic, traj, swarm, case=case, seed=SEEDS, start=start,
                         duration=1.0, plant=plant)
    scalar = plant_for(realistic, payload=case == "B")
    runs = [simulate(realistic, traj, FixedPD.from_config(realistic), case=case, seed=s,
                     start=start, duration=1.0, plant=scalar.with_params(p[:, i]))
            for i, s in enumerate(SEEDS)]
    for i, r in enumerate(runs):
        for name in SERIES:
            np.testing.assert_allclose(out.series[name][i], getattr(r, name), rtol=0, atol=TOL,
                                       err_msg=f"lane {i}, series {name}")
    # each lane is its own run: different plants and noise give different runs
    assert not np.allclose(out.series["theta_hat"][0], out.series["theta_hat"][1])


def test_seeds_per_lane_on_the_default_compiled_plant_equal_the_scalar_runs():
    """The ideal plant (no plant given): the compiled core takes the perturbation per lane."""
    cfg = Config()
    traj = build_trajectory(PATH, cfg, initial_heading=0.0)
    n = len(SEEDS)
    out = simulate_batch(cfg, traj, FixedPD.from_config(cfg, gains=_table1(cfg, n), batch=n),
                         case="C", seed=SEEDS, duration=1.0)
    for i, s in enumerate(SEEDS):
        r = simulate(cfg, traj, FixedPD.from_config(cfg), case="C", seed=s, duration=1.0)
        for name in SERIES:
            np.testing.assert_allclose(out.series[name][i], getattr(r, name), rtol=0, atol=TOL,
                                       err_msg=f"lane {i}, series {name}")


def test_seeds_and_perturbations_per_lane_are_checked():
    cfg = Config()
    assert lane_seeds(5, None) == 5 and lane_seeds(np.int64(5), 3) == 5
    assert lane_seeds((1, 2), 2) == [1, 2]
    with pytest.raises(SimulationError, match="needs batch=2"):
        lane_seeds([1, 2], None)
    with pytest.raises(SimulationError, match="needs batch=2"):
        lane_seeds([1, 2], 3)
    ctrl = FixedPD.from_config(cfg, gains=_table1(cfg, 2), batch=2)
    from wmr_design.runtime.reference import Reference

    ref = Reference(1.0, 1.0, 0.0, 0.0, 0.0)
    with pytest.raises(SimulationError, match=r"\(n_steps, 2\)"):
        run_loop(cfg, (1.0, 1.0, 0.0), 10, hlc=ctrl, reference=ref, batch=2,
                 perturbation=np.zeros((10, 3)))
    with pytest.raises(SimulationError, match="expected 10 samples"):
        run_loop(cfg, (1.0, 1.0, 0.0), 10, hlc=ctrl, reference=ref, batch=2,
                 perturbation=np.zeros((9, 2)))
