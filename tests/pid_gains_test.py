"""PIDGains.transfer_function (wmr_design.tuning.ziegler_nichols) against the runtime PI/PD."""

import math

import control
import numpy as np
import pytest

from wmr_design.runtime.pd import PD
from wmr_design.runtime.pi import PI
from wmr_design.tuning.ziegler_nichols import PIDGains, ZieglerNicholsError

TS = 1e-3
RNG = np.random.default_rng(3)
E = np.concatenate([[0.0], RNG.normal(size=199)])   # e(0) = 0: the PD's first-sample rule is moot


def response(tf, e):
    return np.squeeze(control.forced_response(tf, timepts=np.arange(e.size) * TS, inputs=e).outputs)


def test_discrete_pi_is_eq24_runtime_pi():
    g = PIDGains(21.283, 1.483e4)
    pi = PI(g.kp, g.ki, TS, math.inf)
    np.testing.assert_allclose(response(g.transfer_function(TS), E), [pi.step(e) for e in E],
                               rtol=1e-9, atol=1e-9)


def test_discrete_pd_is_eq6_runtime_pd():
    g = PIDGains(1.736, ki=0.0, kd=10.826e-3)
    pd = PD(g.kp, g.kd, TS)
    np.testing.assert_allclose(response(g.transfer_function(TS), E), [pd.step(e) for e in E],
                               rtol=1e-9, atol=1e-9)


def test_discrete_pid_is_the_sum_and_p_is_static():
    g = PIDGains(2.0, 50.0, 0.01)
    pi = PI(g.kp, g.ki, TS, math.inf)
    pd = PD(0.0, g.kd, TS)
    expected = [pi.step(e) + pd.step(e) for e in E]
    np.testing.assert_allclose(response(g.transfer_function(TS), E), expected, rtol=1e-9, atol=1e-9)
    p = PIDGains(3.0).transfer_function(TS)
    assert p.dt == TS and float(p.dcgain()) == pytest.approx(3.0, rel=1e-12)


@pytest.mark.parametrize("gains", [PIDGains(2.0), PIDGains(2.0, 5.0), PIDGains(2.0, 0.0, 0.3),
                                   PIDGains(2.0, 5.0, 0.3)])
def test_continuous_frequency_response(gains):
    c = gains.transfer_function()
    assert c.isctime(strict=True)
    for w in (0.1, 1.0, 10.0):
        expected = gains.kp + gains.ki / (1j * w) + gains.kd * 1j * w
        assert complex(c(1j * w)) == pytest.approx(expected, rel=1e-12)


def test_bad_sample_time():
    with pytest.raises(ZieglerNicholsError, match="sample_time"):
        PIDGains(1.0, 1.0).transfer_function(0.0)
