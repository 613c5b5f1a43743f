"""AFT-PD's open parameters: config access, costs, sweep, PSO, cache, report verdict."""

import dataclasses
import json

import numpy as np
import pytest

from wmr_design.config import Config
from wmr_design.experiments import aft_tuning as at
from wmr_design.experiments.scenario import ExperimentError, default_trajectory
from wmr_design.experiments.table7 import step_response


@pytest.fixture(scope="module")
def traj():
    return default_trajectory(Config())


def test_every_open_parameter_is_a_config_field_inside_its_range():
    cfg = Config()
    values = at.parameter_values(cfg)
    assert values == {"position_error_scale": 0.05, "position_rate_scale": 0.2,
                      "angle_error_scale": 0.5, "angle_rate_scale": 2.0, "gain_low": 0.5,
                      "gain_high": 1.5, "fusion_error_scale": 0.05,
                      "reference_time_constant": 0.3, "adaptation_gain": 0.2}
    for p in at.PARAMETERS:
        assert 0 < p.low <= values[p.name] <= p.high


def test_with_parameters_replaces_the_named_fields_only():
    cfg = Config()
    new = at.with_parameters(cfg, {"fusion_error_scale": 0.02, "reference_time_constant": 0.1})
    assert new.hlc.fuzzy.fusion_error_scale == 0.02
    assert new.hlc.least_squares.reference_time_constant == 0.1
    assert dataclasses.replace(new.hlc.fuzzy, fusion_error_scale=0.05) == cfg.hlc.fuzzy
    assert new.llc == cfg.llc and new.hlc.pd_x == cfg.hlc.pd_x
    # a gain_low above gain_high drags gain_high along (the config forbids the inversion)
    up = at.with_parameters(cfg, {"gain_low": 2.0})
    assert up.hlc.fuzzy.gain_low == up.hlc.fuzzy.gain_high == 2.0
    with pytest.raises(ExperimentError, match="AFT-PD parameter: expected names"):
        at.with_parameters(cfg, {"gain_middle": 1.0})


def test_relative_cost_by_hand():
    base = at.AFTCost(path=0.01, step=0.2)
    assert base.relative(base) == 2.0
    assert at.AFTCost(path=0.005, step=0.3).relative(base) == pytest.approx(0.5 + 1.5, abs=1e-15)


def test_step_cost_with_a_unit_gain_range_is_the_fixed_pd_step(traj):
    """gain_low = gain_high = 1 pins AFT-PD's gains to Table 1: its step is then the
    fixed PD's (another class), so J_step is mean e_theta^2 of that response."""
    cfg = at.with_parameters(Config(), {"gain_low": 1.0, "gain_high": 1.0})
    cost = at.aft_costs(cfg, traj, seed=4, duration=0.5, step_duration=2.0)
    ref = step_response(dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim,
                                            step_duration=2.0)), "fixed-pd", seed=4)
    target = ref.theta[0] + cfg.sim.step_angle
    assert cost.step == pytest.approx(np.mean((ref.theta - target) ** 2), rel=1e-12)


def test_sensitivity_includes_the_configured_point(traj):
    res = at.sensitivity(Config(), n_points=2, seed=0, trajectory=traj,
                         names=["fusion_error_scale"], duration=1.0)
    v = res.values["fusion_error_scale"]
    np.testing.assert_allclose(v, [0.005, 0.05, 0.2], rtol=1e-12)
    j = res.relative("fusion_error_scale")
    assert j[1] == 2.0 and np.all(np.isfinite(j))
    assert res.best("fusion_error_scale")[1] == j.min()
    assert set(res.to_dict()["sweeps"]) == {"fusion_error_scale"}
    with pytest.raises(ExperimentError, match="n_points"):
        at.sensitivity(Config(), n_points=1)
    with pytest.raises(ExperimentError, match="gain_middle"):
        at.sensitivity(Config(), names=["gain_middle"])


def test_pso_tuning_never_loses_to_its_start_and_saves_a_controller_file(traj, tmp_path):
    from wmr_design.runtime import load_controller

    swarm = dataclasses.replace(Config().pso, n_particles=2, n_iterations=1)
    res = at.pso_aft_tuning(Config(), seed=0, settings=swarm, trajectory=traj, duration=1.0,
                            names=["gain_high", "fusion_error_scale"])
    assert res.relative_cost <= 2.0 + 1e-12          # particle 0 is the configured AFT-PD
    assert np.all(np.diff(res.history) <= 0)
    assert res.n_evaluations == 2 * 2 and 2 <= res.n_distinct <= 4
    # untuned parameters keep their values; the tuned config carries the tuned ones
    assert res.values["gain_low"] == 0.5
    assert res.config.hlc.fuzzy.gain_high == pytest.approx(res.values["gain_high"])
    path = tmp_path / "pso_aft_pd.toml"
    res.save(path)
    loaded = load_controller(path)
    assert type(loaded).__name__ == "AFTPD"
    assert loaded.fuzzy.fusion_error_scale == pytest.approx(res.values["fusion_error_scale"])
    assert loaded.loop_x.gain_high == pytest.approx(res.values["gain_high"])


def test_tuned_config_comes_from_the_cache(tmp_path, monkeypatch):
    from wmr_design.models import compiled

    monkeypatch.setattr(compiled, "cache_dir", lambda: tmp_path)
    cfg = Config()
    settings = dataclasses.replace(cfg.pso, n_particles=3, n_iterations=2)
    path = at.aft_cache_path(cfg, 5, settings)
    assert path.parent == tmp_path and path != at.aft_cache_path(cfg, 6, settings)
    path.write_text(json.dumps({"gain_high": 2.5}))

    def no_tuning(*a, **k):
        raise AssertionError("tuned although the cache holds the values")

    monkeypatch.setattr(at, "pso_aft_tuning", no_tuning)
    tuned = at.tuned_aft_config(cfg, 5, settings=settings)
    assert tuned.hlc.fuzzy.gain_high == 2.5 and tuned.hlc.fuzzy.gain_low == 0.5


@pytest.mark.parametrize("spread, tuned, best, says", [
    ({"gain_high": 1.0, "gain_low": 0.05}, 1.4, ("gain_high", 4.0, 1.46),
     ["rests on parameters", "`gain_high` (1.00)", "not PSO-optimal"]),
    ({"gain_high": 0.05, "gain_low": 0.01}, 1.97, ("gain_low", 0.4, 1.99),
     ["insensitive", "close to optimal"]),
    ({"gain_high": 0.5}, 1.95, ("gain_high", 4.0, 1.5), ["not PSO-optimal"]),
])
def test_section_verdict_on_constructed_inputs(spread, tuned, best, says):
    from wmr_design.reports.sections.aft_parameters import verdict

    text = verdict(spread, tuned, best)
    for s in says:
        assert s in text
    if "gain_low" in spread and spread["gain_low"] < 0.1:
        assert "`gain_low`" not in text.split("The best")[0]


def test_quick_section_writes_its_tables(tmp_path):
    from wmr_design.reports.build import build_report

    out = build_report(tmp_path / "r", quick=True, progress=False,
                       sections=["wmr_design.reports.sections.aft_parameters"]).out_dir
    text = (out / "README.md").read_text()
    assert "**Verdict:" in text
    rows = (out / "aft_parameters_parameters.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + len(at.PARAMETERS)
    tuned = (out / "aft_parameters_tuned.csv").read_text().strip().splitlines()
    assert tuned[-1].startswith("paper (Table 7),-,-,-,0.32")
    assert (out / "aft_parameters_sensitivity.png").exists()
    # later sections get the same PSO-optimal AFT-PD without tuning again
    from wmr_design.config import default_scenario
    from wmr_design.reports.build import ReportContext
    from wmr_design.reports.sections import aft_parameters as sec

    ctx = ReportContext(config=Config(), scenario=default_scenario(), seed=0, quick=True,
                        out_dir=out)
    cached = sec.report_tuning(ctx)
    assert sec.report_tuning(ctx) is cached
    assert cached[1].config.hlc.fuzzy.gain_high == pytest.approx(
        cached[1].values["gain_high"])
