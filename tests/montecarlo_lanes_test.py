"""The Monte-Carlo study's batched path: a chunk of runs as the lanes of one batched loop
gives, row for row, the scalar runs of the same seeds (realistic preset, cases A and C)."""

from __future__ import annotations

import json

import pytest

from wmr_design.config import Config, load_preset
from wmr_design.experiments.montecarlo import (BATCHED, MAX_LANES, METRICS, MIN_LANES, lane_runs,
                                               one_run, plan_chunks, run_montecarlo, run_seeds)
from wmr_design.experiments.scenario import ExperimentError

TOL = 1e-9
_SHORT = 1.5      # simulated seconds: the turn in place and the start of the first segment
PSO_GAINS = ((1.2, 0.04), (0.9, 0.02), (1.6, 0.05))


def _assert_rows_equal(batched, scalar):
    assert len(batched) == len(scalar)
    for b, s in zip(batched, scalar):
        assert b["seed"] == s["seed"] and b["params"] == s["params"]
        assert b["reached_goal"] == s["reached_goal"]
        for name in METRICS:
            for stat in ("ame", "rmse"):
                assert b[name][stat] == pytest.approx(s[name][stat], rel=0, abs=TOL), \
                    (b["seed"], name, stat)


@pytest.mark.parametrize("controller,case", [("fixed-pd", "A"), ("fixed-pd", "C"),
                                             ("pso-pd", "C")])
def test_lanes_equal_the_scalar_runs_of_their_seeds_on_the_realistic_plant(controller, case):
    cfg = load_preset("realistic")
    seeds = run_seeds(7, 5)
    gains = PSO_GAINS if controller == "pso-pd" else None
    batched = lane_runs(cfg, controller, case, seeds, gains, _SHORT)
    scalar = [one_run(cfg, controller, case, s, gains, _SHORT) for s in seeds]
    _assert_rows_equal(batched, scalar)
    # five runs, five plants and noise streams: not one run repeated
    assert len({r["e_theta"]["rmse"] for r in batched}) == len(seeds)
    assert len({r["params"]["wheel_radius_l"] for r in batched}) == len(seeds)


def test_lanes_of_several_controllers_and_cases_equal_their_scalar_runs():
    """One chunk for the fixed-gain studies of every case (the Monte-Carlo Table 8's)."""
    cfg = load_preset("realistic")
    seeds = run_seeds(4, 6)
    controllers = ["fixed-pd", "pso-pd", "fixed-pd", "pso-pd", "pso-pd", "fixed-pd"]
    cases = ["A", "B", "C", "A", "C", "B"]
    batched = lane_runs(cfg, controllers, cases, seeds, PSO_GAINS, 1.0)
    _assert_rows_equal(batched, [one_run(cfg, c, k, s, PSO_GAINS, 1.0)
                                 for c, k, s in zip(controllers, cases, seeds)])
    with pytest.raises(ExperimentError, match="one per lane"):
        lane_runs(cfg, controllers[:2], "A", seeds, PSO_GAINS, 1.0)


def test_the_ideal_plant_in_lanes_equals_its_scalar_runs():
    seeds = run_seeds(2, 4)
    _assert_rows_equal(lane_runs(Config(), "fixed-pd", "B", seeds, None, 1.0),
                       [one_run(Config(), "fixed-pd", "B", s, None, 1.0) for s in seeds])


def test_the_study_json_is_the_same_whichever_path_ran():
    cfg = load_preset("realistic")

    def study(**kw):
        return run_montecarlo(cfg, "fixed-pd", "C", 6, 3, "serial", duration=_SHORT,
                              progress=False, **kw).to_dict()

    scalar, batched = study(batch=False), study(chunk=4, batch=True)
    auto = study()                        # 6 runs, one worker: one chunk of 6 lanes
    for other in (batched, auto):
        assert sorted(other) == sorted(scalar) and other["n_runs"] == 6
        assert json.dumps(other["runs"][0]["params"]) == json.dumps(scalar["runs"][0]["params"])
        assert [r["seed"] for r in other["runs"]] == [r["seed"] for r in scalar["runs"]]
        _assert_rows_equal(other["runs"], scalar["runs"])
        for name in METRICS:
            for stat in ("ame", "rmse"):
                assert other["summary"][name][stat]["mean"] == pytest.approx(
                    scalar["summary"][name][stat]["mean"], rel=0, abs=TOL)


def test_the_plan_batches_fixed_gain_controllers_in_chunks_of_lanes():
    assert BATCHED == ("fixed-pd", "pso-pd")
    assert plan_chunks("fixed-pd", 60, 2) == (min(MAX_LANES, 30), True)
    assert plan_chunks("pso-pd", 10_000, 4) == (MAX_LANES, True)
    assert plan_chunks("fixed-pd", 2 * MIN_LANES, 2) == (MIN_LANES, True)
    assert plan_chunks("fixed-pd", 2 * MIN_LANES - 2, 2) == (1, False)   # too few lanes
    assert plan_chunks("fixed-pd", 3, 2, batch=True) == (2, True)
    assert plan_chunks("fixed-pd", 100, 2, batch=False) == (1, False)
    assert plan_chunks("fixed-pd", 100, 2, chunk=8) == (8, True)
    assert plan_chunks("fixed-pd", 100, 2, chunk=8, batch=False) == (8, False)
    for name in ("aft-pd", "nmpc", "kanayama"):
        assert plan_chunks(name, 100, 2) == (1, False)
        assert plan_chunks(name, 100, 2, chunk=16) == (16, False)
    with pytest.raises(ExperimentError, match="'aft-pd' has no batched form"):
        plan_chunks("aft-pd", 100, 2, batch=True)
    with pytest.raises(ExperimentError, match="'kanayama' has no batched form"):
        lane_runs(Config(), "kanayama", "A", [1, 2], None, 0.1)
