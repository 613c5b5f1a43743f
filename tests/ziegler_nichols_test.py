"""Ziegler-Nichols on textbook plants with known answers and on the discrete motor loop."""

from __future__ import annotations

import dataclasses
import json
import math

import control
import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from wmr_design import cli
from wmr_design.config import Config
from wmr_design.sim.sensors import WheelEncoders
from wmr_design.tuning import ziegler_nichols as zn

G3 = control.tf([1.0], [1.0, 3.0, 3.0, 1.0])  # 1 / (s + 1)^3


def _ku_by_bisection(sys: control.LTI, hi: float) -> float:
    """Root-locus cross-check: the smallest P gain whose closed loop is unstable."""
    def unstable(k: float) -> bool:
        poles = control.feedback(k * sys, 1).poles()
        return bool(np.any(np.abs(poles) >= 1.0)) if sys.isdtime(strict=True) \
            else bool(np.any(poles.real >= 0.0))

    lo = 0.0
    for _ in range(80):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return hi


def test_textbook_ultimate_gain() -> None:
    r = zn.ultimate_gain(G3)
    assert r.ultimate_gain == pytest.approx(8.0, rel=1e-9)
    assert r.ultimate_frequency == pytest.approx(math.sqrt(3.0), rel=1e-9)
    assert r.ultimate_period == pytest.approx(2 * math.pi / math.sqrt(3.0), rel=1e-9)
    # simulated closed loop at K_u: sustained oscillation with period T_u
    assert r.check.amplitude_ratio == pytest.approx(1.0, abs=0.02)
    assert r.check.period == pytest.approx(r.ultimate_period, rel=0.01)


def test_oscillation_decays_below_and_grows_above_ku() -> None:
    below = zn.simulate_oscillation(G3, 0.9 * 8.0, 20 * 3.63)
    above = zn.simulate_oscillation(G3, 1.1 * 8.0, 20 * 3.63)
    assert below.amplitude_ratio < 0.9 < 1.1 < above.amplitude_ratio


def test_rules() -> None:
    g = zn.ultimate_rules(8.0, 2.0)
    assert g["P"].kp == 4.0
    assert (g["PI"].kp, g["PI"].ki) == pytest.approx((3.6, 3.6 / (2.0 / 1.2)))
    assert (g["PID"].kp, g["PID"].ki, g["PID"].kd) == pytest.approx((4.8, 4.8, 1.2))
    h = zn.reaction_rules(2.0, 0.5, 4.0)
    assert h["P"].kp == pytest.approx(4.0)
    assert (h["PI"].kp, h["PI"].ki) == pytest.approx((3.6, 3.6 * 0.3 / 0.5))
    assert (h["PID"].kp, h["PID"].ki, h["PID"].kd) == pytest.approx((4.8, 4.8, 1.2))


def test_textbook_reaction_curve() -> None:
    # inflection of 1/(s+1)^3 at t = 2: y = 1 - 5 e^-2, slope 2 e^-2
    r = zn.reaction_curve(G3, t_final=40.0)
    s = 2 * math.exp(-2)
    assert r.slope == pytest.approx(s, rel=1e-4)
    assert r.dead_time == pytest.approx(2 - (1 - 5 * math.exp(-2)) / s, rel=1e-3)
    assert r.time_constant == pytest.approx(1 / s, rel=1e-3)
    assert r.gain == pytest.approx(1.0, rel=1e-6)


def test_reaction_curve_of_first_order_with_dead_time() -> None:
    # K e^{-0.3 s} / (2 s + 1), K = 4: the tangent recovers L and T exactly
    t = np.arange(0.0, 30.0, 1e-3)
    y = np.where(t > 0.3, 4.0 * (1 - np.exp(-(t - 0.3) / 2.0)), 0.0)
    r = zn.reaction_curve_from_response(t, y, step_size=2.0)
    assert r.gain == pytest.approx(2.0, rel=1e-4)
    assert r.dead_time == pytest.approx(0.3, abs=2e-3)
    assert r.time_constant == pytest.approx(2.0, rel=1e-3)


def test_discrete_textbook_plant_against_root_locus() -> None:
    gd = control.c2d(G3, 0.1)
    r = zn.ultimate_gain(gd)
    assert r.ultimate_gain == pytest.approx(_ku_by_bisection(gd, 50.0), rel=1e-6)
    assert r.ultimate_gain < 8.0  # the zero-order hold costs phase
    assert r.check.amplitude_ratio == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("measurement", ["window", "exact"])
@pytest.mark.parametrize("side", ["left", "right"])
def test_motor_loop_ultimate_gain(side: str, measurement: str) -> None:
    plant = zn.motor_loop(Config(), side, measurement=measurement)
    assert plant.dt == Config().llc.sample_time
    r = zn.ultimate_gain(plant)
    assert r.ultimate_gain == pytest.approx(_ku_by_bisection(plant, 1e5), rel=1e-6)
    # closed-loop poles at K_u: the critical one on the unit circle at angle w_u T_s
    poles = control.feedback(r.ultimate_gain * plant, 1).poles()
    crit = poles[np.argmax(np.abs(poles))]
    assert abs(crit) == pytest.approx(1.0, abs=1e-6)
    assert abs(np.angle(crit)) == pytest.approx(r.ultimate_frequency * plant.dt, abs=1e-6)
    assert r.check.amplitude_ratio == pytest.approx(1.0, abs=0.02)
    assert r.check.period == pytest.approx(r.ultimate_period, rel=0.01)


def test_no_phase_crossover() -> None:
    with pytest.raises(zn.ZieglerNicholsError, match="-180"):
        zn.ultimate_gain(control.tf([1.0], [1.0, 1.0]))
    with pytest.raises(zn.ZieglerNicholsError, match="unstable"):
        zn.ultimate_gain(control.tf([1.0], [1.0, -1.0]))


def test_cli_zn_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["zn", "--motor", "right", "--method", "ultimate", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    direct = zn.ultimate_gain(zn.motor_loop(Config(), "right"))
    assert res["ku"] == pytest.approx(direct.ultimate_gain)
    assert res["pi"]["kp"] == pytest.approx(0.45 * direct.ultimate_gain)
    assert res["paper_table5"] == {"kp": 22.655, "ki": 1.434e4}
    # the default loop is the encoder-measured one, and the JSON says so
    assert res["loop"]["measurement"] == "window"
    assert res["loop"]["window_samples"] == 2 and res["loop"]["delay_samples"] == 0
    assert res["loop"]["speed_window"] == Config().encoder.speed_window
    assert "2 samples" in res["loop"]["description"]


def test_cli_zn_json_loop_options(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["zn", "--motor", "left", "--method", "ultimate", "--measurement", "exact",
                     "--delay", "3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res) >= {"motor", "loop", "ku", "tu", "wu", "gains", "check", "pi", "paper_table5"}
    assert res["loop"] == {"measurement": "exact", "window_samples": None, "speed_window": None,
                           "delay_samples": 3, "description": res["loop"]["description"]}
    assert "exactly" in res["loop"]["description"] and "3 samples" in res["loop"]["description"]
    direct = zn.ultimate_gain(zn.motor_loop(Config(), "left", measurement="exact", delay=3))
    assert res["ku"] == pytest.approx(direct.ultimate_gain)
    assert res["tu"] == pytest.approx(direct.ultimate_period)
    assert res["pi"]["ki"] == pytest.approx(direct.gains["PI"].ki)
    # the reaction method on the measured loop states its loop too
    assert cli.main(["zn", "--method", "reaction", "--delay", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["method"] == "reaction" and res["loop"]["measurement"] == "window"
    assert res["loop"]["delay_samples"] == 1 and {"K", "L", "T"} <= set(res)


def test_cli_zn_rejects_negative_delay(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["zn", "--delay", "-1"]) != 0
    assert "delay" in capsys.readouterr().err


# --------------------------------------------------------------------------- encoder window

@pytest.mark.parametrize("window", [1, 2, 3, 7])
def test_speed_estimate_filter_frequency_response(window: int) -> None:
    ts = 1e-3
    f = zn.speed_estimate_filter(window, ts)
    assert f.dt == ts
    assert float(f.dcgain()) == pytest.approx(1.0, rel=1e-12)
    theta = np.linspace(1e-3, math.pi - 1e-3, 500)          # w T_s, below Nyquist
    got = np.asarray(f(np.exp(1j * theta))).ravel()
    # hand formula: a lag of W/2 samples times cos(theta/2) sin(W theta/2) / (W sin(theta/2))
    hand = (np.exp(-0.5j * window * theta) * np.cos(theta / 2) * np.sin(window * theta / 2)
            / (window * np.sin(theta / 2)))
    np.testing.assert_allclose(got, hand, rtol=1e-10, atol=1e-12)
    # and scipy's freqz of the FIR (1 + z^-1)/2 * (1 + ... + z^-(W-1))/W built from scratch
    taps = np.convolve([0.5, 0.5], np.ones(window) / window)
    _, h = scipy.signal.freqz(taps, 1.0, worN=theta)
    np.testing.assert_allclose(got, h, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("window", [1, 2, 5])
def test_speed_estimate_filter_is_the_encoder_estimate(window: int) -> None:
    # WheelEncoders with a near-continuous count (1e12 per rev, ~6e-9 rad/s resolution) is the
    # filter applied to the sampled speeds, once the window has filled
    ts = 1e-3
    enc_cfg = dataclasses.replace(Config().encoder, counts_per_wheel_rev=10 ** 12,
                                  speed_window=window * ts)
    enc = WheelEncoders(enc_cfg, ts)
    omega = np.random.default_rng(7).normal(2.0, 1.0, 300)
    enc.reset(omega[0], 0.0)
    est = np.array([enc.step(w, 0.0)[0] for w in omega[1:]])
    f = zn.speed_estimate_filter(window, ts)
    lin = scipy.signal.lfilter(f.num[0][0], f.den[0][0], omega)[1:]
    np.testing.assert_allclose(est[window:], lin[window:], atol=1e-7)


def test_speed_estimate_filter_rejects_bad_arguments() -> None:
    for bad in (0, -2, 1.5, True):
        with pytest.raises(zn.ZieglerNicholsError, match="window"):
            zn.speed_estimate_filter(bad, 1e-3)  # type: ignore[arg-type]
    with pytest.raises(zn.ZieglerNicholsError, match="sample_time"):
        zn.speed_estimate_filter(2, 0.0)


def test_motor_loop_is_plant_then_filter_then_delay() -> None:
    cfg = Config()
    ts = cfg.llc.sample_time
    exact = zn.motor_loop(cfg, "left", measurement="exact")
    window = WheelEncoders(cfg.encoder, ts).window
    assert window == round(cfg.encoder.speed_window / ts)
    w = np.geomspace(1.0, math.pi / ts, 200)
    z = np.exp(1j * w * ts)
    for delay in (0, 2):
        loop = zn.motor_loop(cfg, "left", delay=delay)
        assert loop.output_labels == ["N_l"]
        f = np.asarray(zn.speed_estimate_filter(window, ts)(z)).ravel()
        want = np.asarray(exact(z)).ravel() * f * z ** -delay
        np.testing.assert_allclose(np.asarray(loop(z)).ravel(), want, rtol=1e-9, atol=1e-15)
    # the continuous plant defaults to the exact measurement and has no window
    assert not zn.motor_loop(cfg, "left", discrete=False).isdtime(strict=True)


def test_motor_loop_rejects_bad_options() -> None:
    cfg = Config()
    with pytest.raises(zn.ZieglerNicholsError, match="measurement"):
        zn.motor_loop(cfg, "left", measurement="filtered")  # type: ignore[arg-type]
    for bad in (-1, 0.5, True):
        with pytest.raises(zn.ZieglerNicholsError, match="delay"):
            zn.motor_loop(cfg, "left", delay=bad)  # type: ignore[arg-type]
    with pytest.raises(zn.ZieglerNicholsError, match="discrete"):
        zn.motor_loop(cfg, "left", discrete=False, measurement="window")
    with pytest.raises(zn.ZieglerNicholsError, match="discrete"):
        zn.motor_loop(cfg, "left", discrete=False, delay=1)


@pytest.mark.parametrize("side", ["left", "right"])
def test_windowed_loop_oscillation_cross_check(side: str) -> None:
    # the window's lag moves the phase crossover below Nyquist: T_u > 2 T_s, K_u below the
    # exact loop's; the simulated P loop oscillates with period T_u at K_u, decays below and
    # grows above
    cfg = Config()
    plant = zn.motor_loop(cfg, side)
    r = zn.ultimate_gain(plant)
    exact = zn.ultimate_gain(zn.motor_loop(cfg, side, measurement="exact"))
    ts = cfg.llc.sample_time
    assert exact.ultimate_period == pytest.approx(2 * ts, rel=1e-9)
    assert r.ultimate_period > 2.5 * ts and r.ultimate_gain < 0.8 * exact.ultimate_gain
    # phase -180 deg and |G| = 1 / K_u at w_u, from the transfer function evaluated directly
    g = complex(np.asarray(plant(np.exp(1j * r.ultimate_frequency * ts))).ravel()[0])
    assert abs(np.angle(g)) == pytest.approx(math.pi, abs=1e-8)
    assert abs(g) * r.ultimate_gain == pytest.approx(1.0, rel=1e-9)
    at = zn.simulate_oscillation(plant, r.ultimate_gain, 40 * r.ultimate_period)
    assert at.amplitude_ratio == pytest.approx(1.0, abs=0.02)
    assert at.period == pytest.approx(r.ultimate_period, rel=0.01)
    below = zn.simulate_oscillation(plant, 0.95 * r.ultimate_gain, 20 * r.ultimate_period)
    above = zn.simulate_oscillation(plant, 1.05 * r.ultimate_gain, 20 * r.ultimate_period)
    assert below.amplitude_ratio < 0.8 and above.amplitude_ratio > 1.25


def _with_window(cfg: Config, speed_window: float) -> Config:
    return dataclasses.replace(cfg, encoder=dataclasses.replace(cfg.encoder,
                                                                speed_window=speed_window))


@settings(max_examples=12, deadline=None)
@given(samples=st.integers(min_value=1, max_value=22), extra=st.integers(min_value=1, max_value=8),
       side=st.sampled_from(["left", "right"]))
def test_ku_decreases_as_window_grows(samples: int, extra: int, side: str) -> None:
    # windows up to 30 samples (motor_loop's docstring: beyond ~34 the transfer function's
    # closed-loop poles are too inexact for ultimate_gain's pole confirmation)
    cfg = Config()
    ts = cfg.llc.sample_time
    short, long_ = (zn.ultimate_gain(zn.motor_loop(_with_window(cfg, w * ts), side))
                    for w in (samples, samples + extra))
    assert long_.ultimate_gain < short.ultimate_gain
    assert long_.ultimate_period > short.ultimate_period


def test_ku_decreases_with_delay() -> None:
    ku = [zn.ultimate_gain(zn.motor_loop(Config(), "left", delay=d)).ultimate_gain
          for d in range(5)]
    assert np.all(np.diff(ku) < 0)


def test_cli_zn_reaction_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["zn", "--motor", "left", "--method", "reaction"]) == 0
    out = capsys.readouterr().out
    assert "L =" in out and "Table 5" in out and "21.283" in out
