"""Speed of the overhead-camera path: detect_scene, detect_pose and the synthetic camera.

Targets (issue 5): ``detect_scene`` on a 640 x 480 frame, median <= 3 ms (a tenth of the
30 fps frame period).  ``detect_pose`` is the per-frame path of the deploy loop; the
renderer feeds the virtual robot's camera at 30 fps.  Run with
``python3 -m pytest -m benchmark --benchmark-enable tests/vision_benchmark_test.py``.
The machine is shared, so the numbers are noisy; the assertions use the median.
"""

from __future__ import annotations

import pytest

from wmr_design.config import Config, default_scenario
from wmr_design.vision.detect import detect_pose, detect_scene
from wmr_design.vision.render import SceneRenderer

CFG = Config()
SCENARIO = default_scenario()
POSE = (1.6, 0.55, 0.7)


@pytest.fixture(scope="module")
def renderer():
    return SceneRenderer(SCENARIO, CFG, blur=0.8, noise=2.0)


@pytest.fixture(scope="module")
def frame(renderer):
    return renderer.render(POSE)


def _median_ms(benchmark):
    ms = benchmark.stats.stats.median * 1e3
    benchmark.extra_info["median_ms"] = ms
    return ms


@pytest.mark.benchmark(group="vision")
def test_detect_scene_640x480(benchmark, frame):
    scene = benchmark(detect_scene, frame, CFG, SCENARIO)
    assert len(scene.obstacles) == len(SCENARIO.obstacles)
    ms = _median_ms(benchmark)
    assert ms <= 3.0, f"detect_scene median {ms:.2f} ms > 3 ms"


@pytest.mark.benchmark(group="vision")
@pytest.mark.parametrize("window", [False, True], ids=["whole-frame", "near-last-pose"])
def test_detect_pose_640x480(benchmark, frame, window):
    near = (POSE[0] + 0.02, POSE[1] - 0.01, POSE[2]) if window else None
    pose = benchmark(detect_pose, frame, CFG, SCENARIO, near=near)
    assert abs(pose[0] - POSE[0]) < 0.01
    ms = _median_ms(benchmark)
    assert ms <= 3.0, f"detect_pose median {ms:.2f} ms > 3 ms"


@pytest.mark.benchmark(group="vision")
def test_render_frame_640x480(benchmark, renderer):
    img = benchmark(renderer.render, POSE)
    assert img.shape == (480, 640, 3)
    ms = _median_ms(benchmark)
    assert ms <= 10.0, f"render median {ms:.2f} ms > 10 ms (a third of a 30 fps frame)"
