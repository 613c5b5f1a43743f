"""Ziegler-Nichols of PI_offset's loop (tuning.ziegler_nichols.offset_loop, zn --motor offset)."""

import json

import control
import numpy as np
import pytest

from wmr_design import cli
from wmr_design.config import Config
from wmr_design.tuning import ziegler_nichols as zn

CFG = Config()
TS = CFG.llc.sample_time


def _pi(gains) -> control.TransferFunction:
    return control.tf([gains.kp + gains.ki * TS, -gains.kp], [1.0, -1.0], TS)  # kp + ki Ts z/(z-1)


def _llc_interconnect(mode: str, offset: control.LTI) -> control.LTI:
    """The LLC's linear loop assembled signal by signal (eq 25-26, runtime.llc), from the
    reference r added to PI_offset's error to the output Delta."""
    blocks = []
    for s, gains, sign in (("l", CFG.llc.pi_left, "-"), ("r", CFG.llc.pi_right, "")):
        plant = control.ss(zn.motor_loop(CFG, "left" if s == "l" else "right"))
        blocks.append(control.ss(plant, inputs=f"u_{s}", outputs=f"N_{s}", name=f"P_{s}"))
        pi = control.ss(_pi(gains), inputs=f"e_{s}", outputs=f"c_{s}", name=f"C_{s}")
        blocks.append(pi)
        if mode == "error":       # e = -N -+ Delta, u = C e
            blocks.append(control.summing_junction([f"-N_{s}", f"{sign}D"], f"e_{s}", dt=TS))
            blocks.append(control.summing_junction([f"c_{s}"], f"u_{s}", dt=TS))
        else:                     # e = -N, u = C e -+ Delta
            blocks.append(control.summing_junction([f"-N_{s}"], f"e_{s}", dt=TS))
            blocks.append(control.summing_junction([f"c_{s}", f"{sign}D"], f"u_{s}", dt=TS))
    blocks.append(control.summing_junction(["r", "N_l", "-N_r"], "eo", dt=TS))
    blocks.append(control.ss(offset, inputs="eo", outputs="D", name="C_off"))
    return control.interconnect(blocks, inplist=["r"], outlist=["D"])


def _radius(sys: control.LTI) -> float:
    return float(np.max(np.abs(sys.poles())))


@pytest.mark.parametrize("mode", ["error", "pwm"])
def test_offset_loop_is_the_closed_wheel_loops(mode: str) -> None:
    loop = zn.offset_loop(CFG, mode)
    assert loop.dt == TS and loop.issiso()
    z = np.exp(1j * np.geomspace(1.0, np.pi / TS, 300) * TS)
    want = 0.0
    for side, gains in (("left", CFG.llc.pi_left), ("right", CFG.llc.pi_right)):
        p = np.asarray(zn.motor_loop(CFG, side)(z)).ravel()
        c = gains.kp + gains.ki * TS * z / (z - 1.0)
        want = want + (c * p / (1.0 + c * p) if mode == "error" else p / (1.0 + c * p))
    np.testing.assert_allclose(np.asarray(loop(z)).ravel(), want, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("mode", ["error", "pwm"])
def test_offset_ultimate_gain_against_the_assembled_llc(mode: str) -> None:
    r = zn.ultimate_gain(zn.offset_loop(CFG, mode))
    # stability of the signal-by-signal LLC changes at K_u, the critical poles at w_u T_s
    gain = lambda k: control.ss([], [], [], [[k]], TS)          # noqa: E731
    below = _llc_interconnect(mode, gain(0.999 * r.ultimate_gain))
    above = _llc_interconnect(mode, gain(1.001 * r.ultimate_gain))
    assert _radius(below) < 1.0 < _radius(above)
    at = _llc_interconnect(mode, gain(r.ultimate_gain)).poles()
    crit = at[np.argmax(np.abs(at))]
    assert abs(crit) == pytest.approx(1.0, abs=1e-5)
    assert abs(np.angle(crit)) == pytest.approx(r.ultimate_frequency * TS, abs=1e-4)
    # the module's own cross-check: a sustained oscillation of period T_u at K_u
    assert r.check.amplitude_ratio == pytest.approx(1.0, abs=0.02)
    assert r.check.period == pytest.approx(r.ultimate_period, rel=0.02)


def test_closed_loop_pole_radius_with_the_zn_pi_matches_the_assembled_llc() -> None:
    loop = zn.offset_loop(CFG, "error")
    pi = zn.ultimate_gain(loop).gains["PI"]
    full = _llc_interconnect("error", control.ss(_pi(pi)))
    assert zn.closed_loop_pole_radius(loop, pi) == pytest.approx(_radius(full), abs=1e-6)
    with pytest.raises(zn.ZieglerNicholsError, match="discrete"):
        zn.closed_loop_pole_radius(control.tf([1.0], [1.0, 1.0]), pi)


def test_offset_loop_rejects_bad_mode() -> None:
    with pytest.raises(zn.ZieglerNicholsError, match="mode"):
        zn.offset_loop(CFG, "torque")  # type: ignore[arg-type]


@pytest.mark.parametrize("output", [None, "pwm"])
def test_cli_zn_offset_json(capsys: pytest.CaptureFixture[str], output) -> None:
    argv = ["zn", "--motor", "offset", "--json"] + (["--offset-output", output] if output else [])
    assert cli.main(argv) == 0
    res = json.loads(capsys.readouterr().out)
    mode = output or CFG.llc.offset_output
    direct = zn.ultimate_gain(zn.offset_loop(CFG, mode))
    assert res["motor"] == "offset" and res["loop"]["offset_output"] == mode
    assert res["ku"] == pytest.approx(direct.ultimate_gain, rel=1e-9)
    assert res["pi"] == pytest.approx({"kp": direct.gains["PI"].kp, "ki": direct.gains["PI"].ki})
    assert res["paper_table5"] == {"kp": CFG.llc.pi_offset.kp, "ki": CFG.llc.pi_offset.ki}
    radius = zn.closed_loop_pole_radius(zn.offset_loop(CFG, mode), direct.gains["PI"])
    assert res["pi_closed_loop"] == {"max_pole_radius": pytest.approx(radius),
                                     "stable": radius < 1.0}
    # the wheel-loop keys are all there
    wheel = cli.main(["zn", "--motor", "left", "--json"])
    assert wheel == 0 and set(json.loads(capsys.readouterr().out)) <= set(res)
