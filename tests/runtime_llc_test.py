"""Low-level controller: eq 4 targets, PI_left/right (eq 24), PI_offset (eq 25-26)."""

import dataclasses

import numpy as np
import pytest

from wmr_design.config import Config, Geometry, LowLevelSettings, PIGains
from wmr_design.runtime import ControllerError, LowLevelController

# The paper's LLC, PI_offset on (the package default runs without it: config.LowLevelSettings).
CFG = dataclasses.replace(Config(), llc=dataclasses.replace(Config().llc, use_offset=True))
R, L = 0.0325, 0.06


def test_wheel_targets_are_eq4():
    llc = LowLevelController.from_config(CFG)
    llc.step(0.1, 0.5, 0.0, 0.0)
    assert llc.last.to_dict()["target_l"] == llc.last.target_l
    m = np.array([[1 / R, -L / R], [1 / R, L / R]]) @ np.array([0.1, 0.5])
    assert (llc.last.target_l, llc.last.target_r) == pytest.approx(tuple(m), abs=1e-12)


def test_offset_error_is_zero_when_the_wheels_track_eq4():
    """Dimensional consistency of eq 25: (2L/R) omega_c is the wheel-speed difference
    eq 4 demands, so wheels at their targets give no offset error."""
    llc = LowLevelController.from_config(CFG)
    rng = np.random.default_rng(0)
    for v, w in rng.uniform(-0.3, 0.3, (20, 2)) * (1, 10):
        wl, wr = (v - L * w) / R, (v + L * w) / R
        llc.step(v, w, wl, wr)
        assert llc.last.e_offset == pytest.approx(0.0, abs=1e-12)


def test_first_step_hand_computed_with_table5_gains():
    llc = LowLevelController(CFG.llc, CFG.geometry, quantize=False)
    v, w, nl, nr = 0.06, 0.02, 1.8, 1.9      # small errors: no PI saturates
    dt = 1e-3
    wl, wr = (v - L * w) / R, (v + L * w) / R
    e_off = 2 * L / R * w + (nl - nr)
    delta = 6.668 * e_off + 4.153e4 * dt * e_off          # eq 24, first sample
    e_l, e_r = (wl - nl) - delta, (wr - nr) + delta
    pl = 21.283 * e_l + 1.483e4 * dt * e_l
    pr = 22.655 * e_r + 1.434e4 * dt * e_r
    assert abs(delta) < 10.0 and abs(pl) < 255 and abs(pr) < 255
    assert llc.step(v, w, nl, nr) == pytest.approx((pl, pr), abs=1e-9)
    assert llc.last.delta == pytest.approx(delta, abs=1e-12)


def test_positive_offset_turns_the_robot_the_commanded_way():
    llc = LowLevelController.from_config(CFG, quantize=False)
    llc.step(0.0, 0.5, 0.0, 0.0)              # CCW turn commanded from rest
    assert llc.last.delta > 0.0
    assert llc.last.e_r > llc.last.target_r - 0.0 > 0.0 > llc.last.target_l > llc.last.e_l
    pl, pr = llc.step(0.0, 0.5, 0.0, 0.0)
    assert pr > 0.0 > pl                      # right wheel forward, left backward: CCW
    # straight run, right wheel lagging: the offset speeds the right wheel up
    llc2 = LowLevelController.from_config(CFG, quantize=False)
    llc2.step(0.0585, 0.0, 1.8, 1.6)
    assert llc2.last.delta > 0.0
    assert llc2.last.e_r - llc2.last.e_l > (1.8 - 1.6) + 1e-9


def test_without_offset_no_delta():
    llc = LowLevelController.from_config(CFG, use_offset=False)
    llc.step(0.05, 1.0, 0.0, 3.0)
    assert llc.last.delta == 0.0 and llc.last.e_offset == 0.0


def test_quantized_bounded_pwm_and_bounded_state():
    llc = LowLevelController.from_config(CFG)
    rng = np.random.default_rng(1)
    for v, w, nl, nr in rng.uniform(-1, 1, (3000, 4)) * (2.0, 20.0, 100.0, 100.0):
        pl, pr = llc.step(v, w, nl, nr)
        assert isinstance(pl, int) and isinstance(pr, int)
        assert -255 <= pl <= 255 and -255 <= pr <= 255
        assert abs(llc.pi_offset.integral) * 4.153e4 <= 10.0 + 6.668 * 2e3
    for pi in (llc.pi_left, llc.pi_right):
        assert abs(pi.ki * pi.integral) <= 255 + pi.kp * 500
    llc.reset()
    assert llc.pi_left.integral == llc.pi_right.integral == llc.pi_offset.integral == 0.0


def test_closed_loop_wheels_reach_their_targets():
    """Two first-order wheels (different gains, as the left and right motors differ)
    under the LLC settle at the eq 4 targets, without and with the offset PI in its
    default "error" mode (eq 26 as printed).  That offset PI has small gains here: in
    series with the wheel PIs the Table 5 pair (k_I T_s = 41.5 per sample) is far too
    fast for this 50 ms wheel and oscillates between its limits (see the "pwm" mode)."""
    slow_offset = dataclasses.replace(CFG.llc, pi_offset=PIGains(kp=0.5, ki=100.0))
    for llc in (LowLevelController(dataclasses.replace(CFG.llc, use_offset=False), CFG.geometry,
                                   quantize=False),
                LowLevelController(slow_offset, CFG.geometry, quantize=False)):
        nl = nr = 0.0
        for _ in range(3000):
            pl, pr = llc.step(0.0585, 0.3, nl, nr)
            nl += 1e-3 / 0.05 * (0.082 * pl - nl)    # ~21 rad/s at full PWM, tau 50 ms
            nr += 1e-3 / 0.05 * (0.078 * pr - nr)
        assert nl == pytest.approx(llc.last.target_l, abs=1e-3)
        assert nr == pytest.approx(llc.last.target_r, abs=1e-3)


def test_round_trip_and_errors():
    llc = LowLevelController.from_config(CFG)
    copy = LowLevelController.from_dict(llc.to_dict())
    assert copy.to_dict() == llc.to_dict()
    assert copy.step(0.1, 0.2, 1.0, 1.0) == llc.step(0.1, 0.2, 1.0, 1.0)
    with pytest.raises(ControllerError, match="pwm_max"):
        LowLevelController(LowLevelSettings(), Geometry(), pwm_max=0)


def test_numpy_scalar_inputs_leave_plain_float_state():
    llc = LowLevelController.from_config(CFG, quantize=False)
    llc.step(np.float64(0.05), np.float64(0.1), np.float64(1.0), np.float64(1.2))
    assert all(type(pi.integral) is float for pi in (llc.pi_left, llc.pi_right, llc.pi_offset))


PWM_MODE = dataclasses.replace(CFG.llc, offset_output="pwm")


def test_pwm_mode_first_step_hand_computed_and_sign():
    llc = LowLevelController(PWM_MODE, CFG.geometry, quantize=False)
    v, w, nl, nr, dt = 0.06, 0.02, 1.8, 1.9, 1e-3
    wl, wr = (v - L * w) / R, (v + L * w) / R
    e_off = 2 * L / R * w + (nl - nr)
    delta = (6.668 + 4.153e4 * dt) * e_off
    pl = (21.283 + 1.483e4 * dt) * (wl - nl) - delta
    pr = (22.655 + 1.434e4 * dt) * (wr - nr) + delta
    assert llc.step(v, w, nl, nr) == pytest.approx((pl, pr), abs=1e-9)
    turn = LowLevelController(PWM_MODE, CFG.geometry, quantize=False)
    turn.step(0.0, 0.5, 0.0, 0.0)
    pl, pr = turn.step(0.0, 0.5, 0.0, 0.0)
    assert turn.last.delta > 0.0 and pr > 0.0 > pl and max(abs(pl), abs(pr)) <= 255


def test_pwm_mode_with_table5_gains_synchronises_the_wheels():
    """With the offset at the PWM outputs the Table 5 PI_offset gains settle on the
    first-order wheels of the test above, and the straight-run wheel-speed difference
    is smaller than without PI_offset."""
    rms = {}
    for name, llc_settings in (("with", PWM_MODE),
                               ("without", dataclasses.replace(CFG.llc, use_offset=False))):
        llc = LowLevelController(llc_settings, CFG.geometry, quantize=False)
        nl = nr = 0.0
        diff = []
        for _ in range(3000):
            pl, pr = llc.step(1.8 * R, 0.0, nl, nr)
            nl += 1e-3 / 0.05 * (0.082 * pl - nl)
            nr += 1e-3 / 0.05 * (0.078 * pr - nr)
            diff.append(nl - nr)
        assert nl == pytest.approx(1.8, abs=1e-3) and nr == pytest.approx(1.8, abs=1e-3)
        rms[name] = float(np.sqrt(np.mean(np.square(diff))))
    assert rms["with"] < rms["without"]
    copy = LowLevelController.from_dict(LowLevelController(PWM_MODE, CFG.geometry).to_dict())
    assert copy.offset_pwm and copy.to_dict()["offset_output"] == "pwm"
