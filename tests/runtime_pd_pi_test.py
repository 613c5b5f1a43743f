"""PD (eq 6) and PI (eq 24) against hand-computed sequences."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from wmr_design.runtime import PD, PI, ControllerError

TOL = 1e-12


def test_pd_hand_sequence():
    pd = PD(kp=2.0, kd=0.5, dt=0.1)
    errors = [1.0, 0.8, 0.5, 0.5, -0.2]
    # u(n) = 2 e(n) + 0.5 (e(n) - e(n-1)) / 0.1, e(-1) = e(0)
    expected = [2.0, 1.6 - 1.0, 1.0 - 1.5, 1.0, -0.4 - 3.5]
    got = [pd.step(e) for e in errors]
    assert got == pytest.approx(expected, abs=TOL)
    assert pd.previous == -0.2


def test_pd_initial_error_and_reset():
    pd = PD(1.0, 0.1, 0.01, initial_error=0.5)
    assert pd.step(1.0) == pytest.approx(1.0 + 0.1 * 0.5 / 0.01, abs=TOL)
    pd.reset()
    assert pd.previous == 0.5
    plain = PD(1.0, 0.1, 0.01)
    assert plain.step(1.0) == pytest.approx(1.0, abs=TOL)   # no derivative kick
    plain.reset()
    assert plain.previous is None


def test_pd_gains_settable_between_steps():
    pd = PD(1.0, 0.0, 1.0)
    pd.step(1.0)
    pd.kp, pd.kd = 3.0, 2.0
    assert pd.step(2.0) == pytest.approx(3.0 * 2.0 + 2.0 * 1.0, abs=TOL)


def test_pd_angular_wraps_the_difference():
    pd = PD(0.0, 1.0, 1.0, angular=True)
    pd.step(math.pi - 0.1)
    # crossing +pi to -pi + 0.1 is a change of +0.2 rad, not -2 pi + 0.2
    assert pd.step(-math.pi + 0.1) == pytest.approx(0.2, abs=1e-9)
    linear = PD(0.0, 1.0, 1.0)
    linear.step(math.pi - 0.1)
    assert linear.step(-math.pi + 0.1) == pytest.approx(-2 * math.pi + 0.2, abs=1e-9)


@pytest.mark.parametrize("kwargs", [dict(kp=-1.0, kd=0.0, dt=0.1),
                                    dict(kp=1.0, kd=float("nan"), dt=0.1),
                                    dict(kp=1.0, kd=0.0, dt=0.0)])
def test_pd_rejects_bad_parameters(kwargs):
    with pytest.raises(ControllerError):
        PD(**kwargs)


def test_pi_hand_sequence_unsaturated():
    pi = PI(kp=2.0, ki=10.0, dt=0.1)
    errors = [1.0, 0.5, -0.5, 0.0]
    # integral includes the current sample: I = 0.1, 0.15, 0.1, 0.1
    expected = [2.0 + 1.0, 1.0 + 1.5, -1.0 + 1.0, 0.0 + 1.0]
    assert [pi.step(e) for e in errors] == pytest.approx(expected, abs=TOL)
    assert pi.integral == pytest.approx(0.1, abs=TOL)


def test_pi_saturation_and_conditional_integration():
    pi = PI(kp=1.0, ki=10.0, dt=0.1, limit=2.5)
    # 1: 1 + 10*0.1 = 2.0 inside -> I = 0.1
    # 2: 1 + 10*0.2 = 3.0 > 2.5, e > 0 -> I only up to (2.5 - 1)/10 = 0.15, u = 2.5
    # 3: e = 2: 2 + 10*0.35 > 2.5 -> bound (2.5 - 2)/10 = 0.05 < I: held at 0.15,
    #    u = 2 + 1.5 = 3.5 -> clipped to 2.5
    # 4: e = -1: -1 + 10*0.05 = -0.5 inside -> I = 0.05
    out = [pi.step(e) for e in (1.0, 1.0, 2.0, -1.0)]
    assert out == pytest.approx([2.0, 2.5, 2.5, -0.5], abs=TOL)
    assert pi.integral == pytest.approx(0.05, abs=TOL)
    # negative side: the P part alone saturates, the integral is held at 0
    pi.reset()
    assert pi.step(-5.0) == -2.5 and pi.saturated
    assert pi.integral == 0.0
    assert pi.step(0.1) == pytest.approx(0.1 + 10 * 0.01, abs=TOL)


def test_pi_large_integral_step_still_reaches_equilibrium():
    """k_I T_s = 41.5 (PI_offset of Table 5): each whole integration step would jump
    past the limit; integrating to the boundary lets the loop settle."""
    pi = PI(kp=6.668, ki=4.153e4, dt=1e-3, limit=10.0)
    y = 0.0
    for _ in range(2000):          # plant y(n+1) = 0.9 y + 0.02 u, set point 1 (u = 5)
        y = 0.9 * y + 0.02 * pi.step(1.0 - y)
    assert y == pytest.approx(1.0, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-100, 100), min_size=1, max_size=200))
def test_pi_output_and_integral_bounded(errors):
    pi = PI(kp=21.283, ki=1.483e4, dt=1e-3, limit=255.0)
    for e in errors:
        u = pi.step(e)
        assert -255.0 <= u <= 255.0
        # the integral never winds beyond what the limit plus the P part needs
        assert abs(pi.ki * pi.integral) <= 255.0 + pi.kp * 100.0 + pi.ki * 1e-3 * 100.0 + 1e-9


def test_pi_rejects_bad_limit():
    with pytest.raises(ControllerError, match="limit"):
        PI(1.0, 1.0, 0.1, limit=0.0)


def test_pd_pi_dict_round_trip():
    pd = PD(1.5, 0.02, 1e-3, angular=True, initial_error=0.1)
    assert PD.from_dict(pd.to_dict()).to_dict() == pd.to_dict()
    for pi in (PI(2.0, 30.0, 1e-3, 255.0), PI(2.0, 30.0, 1e-3)):
        copy = PI.from_dict(pi.to_dict())
        assert copy.to_dict() == pi.to_dict() and copy.limit == pi.limit
