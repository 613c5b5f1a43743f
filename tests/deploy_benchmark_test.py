"""Speed of the deploy loop's two budgets: the HLC step (T_s) and pose detection (a frame).

Run with ``python3 -m pytest -m benchmark --benchmark-enable tests/deploy_benchmark_test.py``.
The budgets are those :func:`wmr_design.deploy.budget.check_budget` enforces:
median HLC step <= ``deploy.hlc_budget_share`` * ``hlc.sample_time`` (0.5 ms), median pose
detection <= one camera period (33 ms at 30 fps).  The machine is shared: numbers are noisy.
"""

from __future__ import annotations

import pytest

from wmr_design.config import Config, default_scenario
from wmr_design.planning.astar import plan_path
from wmr_design.planning.trajectory import build_trajectory
from wmr_design.runtime import AFTPD, PSOPD, FixedPD, ReferenceSelector

CFG = Config()


@pytest.fixture(scope="module")
def trajectory():
    return build_trajectory(plan_path(default_scenario(), config=CFG).path, CFG)


@pytest.mark.benchmark
@pytest.mark.parametrize("cls", [FixedPD, AFTPD, PSOPD], ids=lambda c: c.__name__)
def test_hlc_step_within_budget(benchmark, cls, trajectory):
    """One HLC sample as the deploy loop runs it: reference selection + controller step."""
    hl = CFG.hlc
    selector = ReferenceSelector.from_config(trajectory, CFG)
    hlc = cls.from_config(CFG)
    i = [0]

    def sample():
        k = i[0] = (i[0] + 7) % len(trajectory.t)
        pose = (trajectory.x[k] + 0.01, trajectory.y[k] - 0.01, trajectory.theta[k] + 0.05)
        return hlc.step(pose, selector.select(pose, trajectory.t[k]))

    benchmark(sample)
    s = benchmark.stats.stats
    benchmark.extra_info.update(median_us=s.median * 1e6, max_us=s.max * 1e6)
    assert s.median <= CFG.deploy.hlc_budget_share * hl.sample_time


@pytest.mark.benchmark
@pytest.mark.parametrize("near", [True, False], ids=["near-previous-pose", "whole-frame"])
def test_pose_detection_within_a_frame(benchmark, near):
    from wmr_design.vision.detect import detect_pose
    from wmr_design.vision.render import SceneRenderer

    scenario = default_scenario()
    image = SceneRenderer(scenario, CFG).render((1.2, 1.5, 0.7))
    hint = (1.19, 1.51, 0.7) if near else None
    pose = benchmark(detect_pose, image, CFG, scenario.arena, near=hint)
    assert abs(pose[0] - 1.2) < 0.01 and abs(pose[1] - 1.5) < 0.01
    s = benchmark.stats.stats
    benchmark.extra_info.update(median_ms=s.median * 1e3, max_ms=s.max * 1e3)
    assert s.median <= 1.0 / CFG.camera.fps
