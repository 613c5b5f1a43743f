"""experiments.scenario.planned_path: the planner's path, cached on disk."""

import dataclasses

import numpy as np

from wmr_design.config import Config, default_scenario
from wmr_design.experiments.scenario import planned_path
from wmr_design.planning.astar import plan_path

CFG = Config()


def test_the_cached_path_is_the_planners_and_a_damaged_entry_plans_again(tmp_path,
                                                                           monkeypatch):
    monkeypatch.setenv("WMR_DESIGN_CACHE", str(tmp_path))
    scenario = default_scenario()
    reference = plan_path(scenario, config=CFG).path
    first = planned_path(scenario, CFG)
    entries = list(tmp_path.glob("path_*.npy"))
    assert len(entries) == 1
    np.testing.assert_array_equal(first, reference)
    np.testing.assert_array_equal(planned_path(scenario, CFG), reference)   # from the entry
    entries[0].write_bytes(b"not an array")
    np.testing.assert_array_equal(planned_path(scenario, CFG), reference)
    # another configuration (a wider safety margin) is another entry, another path
    wider = dataclasses.replace(CFG, geometry=dataclasses.replace(
        CFG.geometry, safety_margin=CFG.geometry.safety_margin + 0.01))
    other = planned_path(scenario, wider)
    assert len(list(tmp_path.glob("path_*.npy"))) == 2
    np.testing.assert_array_equal(other, plan_path(scenario, config=wider).path)
    assert not np.array_equal(other, reference)
