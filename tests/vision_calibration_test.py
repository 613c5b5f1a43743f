"""Pixel <-> floor calibration: the default span and a homography from four floor points."""

import numpy as np
import pytest

from wmr_design.config import Arena, CameraSettings, Config, from_toml_string, to_toml_string
from wmr_design.vision.calibration import Calibration, CalibrationError

CAM = CameraSettings(width=640, height=480)


def test_default_maps_image_corners_to_arena_corners_with_v_down():
    cal = Calibration.default(Arena(3.0, 2.4), CAM)
    corners_px = [(-0.5, -0.5), (639.5, -0.5), (639.5, 479.5), (-0.5, 479.5)]
    expected = [(0.0, 2.4), (3.0, 2.4), (3.0, 0.0), (0.0, 0.0)]   # v down, y up
    np.testing.assert_allclose(cal.pixel_to_world(corners_px), expected, atol=1e-12)
    # hand calculation for one pixel centre: x = (u + 0.5) 3/640, y = 2.4 - (v + 0.5) 2.4/480
    np.testing.assert_allclose(cal.pixel_to_world([100.0, 50.0]),
                               [100.5 * 3.0 / 640, 2.4 - 50.5 * 2.4 / 480], atol=1e-12)


def test_round_trip_is_vectorised_over_any_leading_shape():
    cal = Calibration.default(Arena(3.0, 2.4), CAM)
    xy = np.random.default_rng(0).uniform(0, 2.4, (5, 7, 2))
    uv = cal.world_to_pixel(xy)
    assert uv.shape == (5, 7, 2)
    np.testing.assert_allclose(cal.pixel_to_world(uv), xy, atol=1e-12)


def test_metres_per_pixel_of_default_mapping_is_the_geometric_mean_scale():
    cal = Calibration.default(Arena(3.0, 2.4), CAM)
    np.testing.assert_allclose(cal.metres_per_pixel([[10.0, 20.0], [600.0, 400.0]]),
                               np.sqrt(3.0 / 640 * 2.4 / 480), rtol=1e-9)


def test_homography_from_four_points_recovers_a_known_projective_map():
    h_true = np.array([[4.0e-3, 3.0e-4, 0.05], [2.0e-4, -5.0e-3, 2.5], [1.0e-5, 2.0e-5, 1.0]])
    truth = Calibration(h_true, 640, 480)
    pixels = np.array([(40.0, 30.0), (600.0, 50.0), (620.0, 450.0), (20.0, 430.0)])
    world = truth.pixel_to_world(pixels)
    cal = Calibration.from_points(pixels, world, CAM)
    probe = np.random.default_rng(1).uniform([0, 0], [640, 480], (50, 2))
    np.testing.assert_allclose(cal.pixel_to_world(probe), truth.pixel_to_world(probe), atol=1e-9)
    np.testing.assert_allclose(cal.world_to_pixel(cal.pixel_to_world(probe)), probe, atol=1e-7)


def test_homography_is_stored_in_and_read_back_from_the_config_toml():
    pixels = [(0, 0), (639, 0), (639, 479), (0, 479)]
    world = [(0.1, 2.3), (2.9, 2.35), (2.95, 0.05), (0.0, 0.1)]
    cal = Calibration.from_points(pixels, world, CAM)
    cfg = from_toml_string(to_toml_string(cal.to_config(Config())))
    assert len(cfg.camera.homography) == 9
    back = Calibration.from_config(cfg, Arena())
    np.testing.assert_allclose(back.pixel_to_world(pixels), world, atol=1e-9)


def test_config_without_homography_gives_the_default_mapping():
    cal = Calibration.from_config(Config(), Arena(2.0, 1.5))
    np.testing.assert_allclose(cal.pixel_to_world([639.5, -0.5]), [2.0, 1.5], atol=1e-12)


@pytest.mark.parametrize("pixels, world", [
    ([(0, 0), (1, 1), (2, 2)], [(0, 0), (1, 1), (2, 2)]),                 # too few
    ([(0, 0), (1, 0), (2, 0), (3, 0)], [(0, 0), (1, 0), (2, 0), (3, 0)]),  # collinear
    ([(0, 0), (1, 0), (1, 1), (0, 1)], [(0, 0), (1, 0), (1, 1)]),          # mismatched
])
def test_bad_calibration_points_raise_a_clear_error(pixels, world):
    with pytest.raises(CalibrationError, match="points|homography|collinear|degenerate"):
        Calibration.from_points(pixels, world, CAM)


def test_singular_homography_is_rejected():
    with pytest.raises(CalibrationError, match="invertible"):
        Calibration(np.zeros((3, 3)), 640, 480)


def test_wrong_point_shape_is_rejected():
    cal = Calibration.default(Arena(), CAM)
    with pytest.raises(CalibrationError, match=r"\(\.\.\., 2\)"):
        cal.pixel_to_world([1.0, 2.0, 3.0])
