"""Ziegler-Nichols on textbook plants with known answers and on the discrete motor loop."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from wmr_design import cli
from wmr_design.config import Config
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


@pytest.mark.parametrize("side", ["left", "right"])
def test_motor_loop_ultimate_gain(side: str) -> None:
    plant = zn.motor_loop(Config(), side)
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


def test_cli_zn_reaction_text(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["zn", "--motor", "left", "--method", "reaction"]) == 0
    out = capsys.readouterr().out
    assert "L =" in out and "Table 5" in out and "21.283" in out
