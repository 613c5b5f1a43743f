"""Fusion of eq 21-23: values, the Table 4 weight and the sign of eq 23 in closed loop."""

import dataclasses

import numpy as np
import pytest

from wmr_design.config import Config
from wmr_design.runtime import ControllerError, FixedPD, Fusion, K_RULES, FuzzyGainTuner
from wmr_design.runtime import corrected_angular_velocity
from runtime_helpers import run_unicycle, straight_trajectory


def test_eq21_22_fixed_weight():
    f = Fusion(k=0.3)
    # 0.3 * (0.2 - 0.05) + 0.7 * 0.4
    assert f.delta_omega(0.2, -0.05, 0.4, 1.0, 1.0) == pytest.approx(0.045 + 0.28, abs=1e-12)
    assert f.k == 0.3 and not f.is_adaptive


def test_adaptive_weight_is_the_table4_tuner():
    f = Fusion.adaptive(error_scale=0.05)
    ref = FuzzyGainTuner(K_RULES)
    rng = np.random.default_rng(5)
    for ex, ey in rng.uniform(-0.08, 0.08, (50, 2)):
        assert f.weight(ex, ey) == pytest.approx(ref.evaluate(ex / 0.05, ey / 0.05), abs=1e-12)
    assert f.weight(0.0, 0.0) == 0.0          # on the path: orientation first (S)
    assert f.weight(0.05, 0.05) == 1.0        # far off: position first (B)
    f.delta_omega(0.0, 0.0, 0.0, 0.05, 0.0)
    assert f.k == 0.5                          # (PB, ZE) -> M, fixed at 0.5


def test_eq23_sign_and_saturation():
    assert corrected_angular_velocity(0.5, 0.2, 3.0) == pytest.approx(0.3)
    assert corrected_angular_velocity(0.5, 10.0, 3.0) == -3.0
    assert corrected_angular_velocity(0.5, -10.0, 3.0) == 3.0


def test_bad_weight():
    with pytest.raises(ControllerError, match="k"):
        Fusion(k=1.5)


def _cfg(dt=0.01):
    cfg = Config()
    return dataclasses.replace(cfg, hlc=dataclasses.replace(cfg.hlc, sample_time=dt))


def test_minus_sign_brings_a_displaced_robot_back_and_plus_drives_it_away():
    traj = straight_trajectory()
    pose0 = (0.5, 0.1, 0.0)
    good = run_unicycle(FixedPD.from_config(_cfg(), adaptive_fusion=False), traj, pose0, 60.0, 0.01)
    assert abs(good[-1, 1]) < 0.01 and abs(good[-1, 2]) < 0.05
    assert np.max(np.abs(good[:, 1])) <= 0.1 + 1e-12          # never further than the start
    bad = run_unicycle(FixedPD.from_config(_cfg(), adaptive_fusion=False), traj, pose0, 60.0, 0.01,
                       omega_sign=-1.0)
    assert np.max(np.abs(bad[:, 1])) > 0.2                      # it turns away from the path
    # the opposite displacement is corrected as well (no sign luck; not an exact mirror
    # image because u_x, which does not change sign, enters eq 21 with u_y)
    mirror = run_unicycle(FixedPD.from_config(_cfg(), adaptive_fusion=False), traj,
                          (0.5, -0.1, 0.0), 60.0, 0.01)
    assert abs(mirror[-1, 1]) < 0.01 and abs(mirror[-1, 2]) < 0.05


def test_adaptive_fusion_gets_inside_the_table4_orientation_band():
    """With k from Table 4 the position correction fades out inside the ZE band
    (|e_y| < fusion_error_scale / 2 with e_x ~ 0 gives k = 0): the robot is brought
    from 0.1 m to within that band and held parallel to the path."""
    traj = straight_trajectory()
    out = run_unicycle(FixedPD.from_config(_cfg(), adaptive_fusion=True), traj, (0.5, 0.1, 0.0),
                       60.0, 0.01)
    assert abs(out[-1, 1]) <= 0.025 + 1e-3 and abs(out[-1, 2]) < 0.01
