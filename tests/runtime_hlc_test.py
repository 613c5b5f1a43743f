"""High-level controllers: FixedPD, AFTPD, PSOPD (eq 5, 6, 21-23, Fig 9-10)."""

import dataclasses
import math

import numpy as np
import pytest

from wmr_design.config import Config, FuzzySettings
from wmr_design.runtime import (AFTPD, KD_RULES, KP_RULES, PSOPD, Command, ControllerError,
                                FixedPD, Fusion, FuzzyGainTuner, Reference)
from wmr_design.runtime.prediction import predict_tracking_cost
from runtime_helpers import run_unicycle, straight_trajectory

CFG = Config()


def _eq5(pose, ref):
    x, y, th = pose
    r = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
    ex, ey = r @ np.array([x - ref.x, y - ref.y])
    return ex, ey, th - ref.theta


def _random_sequence(n=40, seed=0):
    rng = np.random.default_rng(seed)
    poses = [(0.02 * i + rng.normal(0, 0.02), rng.normal(0, 0.03), rng.normal(0, 0.2))
             for i in range(n)]
    refs = [Reference(0.02 * i, 0.0, 0.0, 0.1, 0.05) for i in range(n)]
    return poses, refs


def test_fixed_pd_hand_computed_two_steps():
    ctl = FixedPD([(1.0, 0.01), (2.0, 0.02), (3.0, 0.03)], dt=0.01, fusion=Fusion(0.25),
                  max_angular_velocity=10.0)
    ref = Reference(1.0, 2.0, 0.3, 0.12, 0.4)
    p1, p2 = (1.05, 1.98, 0.5), (1.04, 1.99, 0.45)
    e1, e2 = _eq5(p1, ref), _eq5(p2, ref)
    u1 = [k * e for k, e in zip((1.0, 2.0, 3.0), e1)]                    # first step: de = 0
    u2 = [k * e + kd * (e - ep) / 0.01
          for k, kd, e, ep in zip((1, 2, 3), (0.01, 0.02, 0.03), e2, e1)]
    for pose, u in ((p1, u1), (p2, u2)):
        cmd = ctl.step(pose, ref)
        dw = 0.25 * (u[0] + u[1]) + 0.75 * u[2]
        assert isinstance(cmd, Command)
        assert cmd.v == 0.12                                  # v = v_D (only omega corrected)
        assert cmd.omega == pytest.approx(0.4 - dw, abs=1e-12)
        assert ctl.last.delta_omega == pytest.approx(dw, abs=1e-12)
        assert (ctl.last.u_x, ctl.last.u_y, ctl.last.u_theta) == pytest.approx(u, abs=1e-12)
    assert ctl.last.kp == [1.0, 2.0, 3.0]


def test_fixed_pd_saturates_omega_and_uses_table1():
    ctl = FixedPD.from_config(CFG)
    assert ctl.gains == ((1.347, 7.881e-3), (1.361, 8.134e-3), (1.736, 10.826e-3))
    cmd = ctl.step((0.0, 0.0, 3.0), Reference(0.0, 0.0, 0.0, 0.1, 0.0))
    assert abs(cmd.omega) <= CFG.hlc.max_angular_velocity
    assert ctl.fusion.is_adaptive == CFG.hlc.adaptive_fusion


def test_gain_argument_forms_and_errors():
    a = FixedPD([1, 2, 3, 4, 5, 6]).gains
    assert a == FixedPD(np.array([[1, 2], [3, 4], [5, 6]])).gains == ((1, 2), (3, 4), (5, 6))
    with pytest.raises(ControllerError, match="gains"):
        FixedPD([1, 2, 3])
    with pytest.raises(ControllerError, match="max_angular_velocity"):
        FixedPD([1, 2, 3, 4, 5, 6], max_angular_velocity=0.0)


def test_aft_pd_without_adaptation_is_fuzzy_gain_scheduled_pd():
    fz = FuzzySettings()
    ctl = AFTPD.from_config(CFG, adapt=False, adaptive_fusion=False)
    tkp, tkd = FuzzyGainTuner(KP_RULES), FuzzyGainTuner(KD_RULES)
    table = ((1.347, 7.881e-3), (1.361, 8.134e-3), (1.736, 10.826e-3))
    scales = ((fz.position_error_scale, fz.position_rate_scale),) * 2 + (
        (fz.angle_error_scale, fz.angle_rate_scale),)
    poses, refs = _random_sequence()
    prev = None
    for pose, ref in zip(poses, refs):
        e = _eq5(pose, ref)
        de = [0.0] * 3 if prev is None else [(a - b) / 1e-3 for a, b in zip(e, prev)]
        prev = e
        u = []
        for (kp0, kd0), (es, rs), ei, dei in zip(table, scales, e, de):
            kp = kp0 * (0.5 + tkp.evaluate(ei / es, dei / rs))
            kd = kd0 * (0.5 + tkd.evaluate(ei / es, dei / rs))
            u.append(kp * ei + kd * dei)
        cmd = ctl.step(pose, ref)
        assert cmd.omega == pytest.approx(
            max(-3.0, min(3.0, ref.omega - (0.5 * (u[0] + u[1]) + 0.5 * u[2]))), abs=1e-9)


def test_aft_pd_adapts_within_bounds_and_resets_reproducibly():
    ctl = AFTPD.from_config(CFG)
    poses, refs = _random_sequence(200, seed=1)
    first = [ctl.step(p, r) for p, r in zip(poses, refs)]
    centres = ctl.centers
    assert any(c != (0.0, 0.5, 1.0) for c in centres.values())   # it did adapt
    ls = CFG.hlc.least_squares
    for c in centres.values():
        assert ls.center_low <= c[0] <= c[1] <= c[2] <= ls.center_high
    rec = ctl.last.to_dict()
    for i, (kp, kd) in enumerate(ctl.gains):
        assert rec["kp"][i] == kp and rec["kd"][i] == kd
        assert 0.5 * CFG.hlc.pd_x.kp * 0.9 < kp < 1.5 * CFG.hlc.pd_theta.kp * 1.1
    record = ctl.last
    ctl.reset()
    assert ctl.last is record and record.delta_omega == 0.0   # cleared in place
    assert ctl.centers["kp_x"] == (0.0, 0.5, 1.0)
    again = [ctl.step(p, r) for p, r in zip(poses, refs)]
    assert again == first


def test_aft_pd_closed_loop_converges_from_a_displaced_start():
    cfg = dataclasses.replace(CFG, hlc=dataclasses.replace(CFG.hlc, sample_time=0.01))
    out = run_unicycle(AFTPD.from_config(cfg, adaptive_fusion=False), straight_trajectory(),
                       (0.5, 0.1, 0.0), 40.0, 0.01)
    assert abs(out[-1, 1]) < 0.005 and abs(out[-1, 2]) < 0.02


def test_pso_pd_offline_is_fixed_gains():
    gains = [(0.9, 0.01), (1.1, 0.02), (1.5, 0.0)]
    a = PSOPD.from_config(CFG, gains=gains)
    b = FixedPD.from_config(CFG, gains=gains)
    poses, refs = _random_sequence()
    first = [a.step(p, r) for p, r in zip(poses, refs)]
    assert first == [b.step(p, r) for p, r in zip(poses, refs)]
    assert a.retunes == 0


def test_pso_pd_online_retune_never_predicts_worse():
    cfg = dataclasses.replace(CFG, pso=dataclasses.replace(CFG.pso, online_every=10))
    ctl = PSOPD.from_config(cfg, online=True, adaptive_fusion=False)
    pose, ref = (0.0, 0.05, 0.2), Reference(0.0, 0.0, 0.0, 0.1, 0.0)
    before = np.array([v for pair in ctl.gains for v in pair])
    kwargs = dict(horizon=cfg.pso.online_horizon, steps=cfg.pso.online_steps, fusion=ctl.fusion,
                  max_omega=cfg.hlc.max_angular_velocity)
    cost_before = predict_tracking_cost(before[None], pose, ref, **kwargs)[0]
    ctl.step(pose, ref)
    assert ctl.retunes == 1
    after = np.array([v for pair in ctl.gains for v in pair])
    assert np.all((after >= 0.0) & (after <= 2.0))
    assert predict_tracking_cost(after[None], pose, ref, **kwargs)[0] <= cost_before + 1e-15
    for _ in range(19):
        ctl.step(pose, ref)
    assert ctl.retunes == 2
    ctl.reset()
    assert ctl.retunes == 0 and ctl.gains == PSOPD.from_config(cfg).gains


def test_prediction_matches_a_scalar_simulation():
    """The vectorised prediction equals a scalar Euler loop of FixedPD (first derivative 0)."""
    gains = np.array([[1.0, 0.01, 1.2, 0.02, 1.5, 0.03], [0.3, 0.0, 2.0, 0.0, 0.5, 0.1]])
    pose, ref = (0.01, 0.04, -0.2), Reference(0.0, 0.0, 0.1, 0.1, 0.3)
    h, steps = 0.01, 15
    got = predict_tracking_cost(gains, pose, ref, horizon=h * steps, steps=steps,
                                fusion=Fusion(0.4), max_omega=3.0)
    for g, c in zip(gains, got):
        ctl = FixedPD(g, dt=h, fusion=Fusion(0.4))
        x, y, th = pose
        xd, yd, thd = ref.x, ref.y, ref.theta
        total = 0.0
        for _ in range(steps):
            r = Reference(xd, yd, thd, ref.v, ref.omega)
            cmd = ctl.step((x, y, th), r)
            total += ctl.last.e_x ** 2 + ctl.last.e_y ** 2 + ctl.last.e_theta ** 2
            x, y, th = (x + ref.v * math.cos(th) * h, y + ref.v * math.sin(th) * h,
                        th + cmd.omega * h)
            xd, yd, thd = (xd + ref.v * math.cos(thd) * h, yd + ref.v * math.sin(thd) * h,
                           thd + ref.omega * h)
        assert c == pytest.approx(total / steps, abs=1e-12)


@pytest.mark.parametrize("make", [
    lambda: FixedPD.from_config(CFG),
    lambda: PSOPD.from_config(CFG, gains=[(0.5, 0.1), (0.7, 0.0), (1.9, 0.2)]),
    lambda: AFTPD.from_config(CFG),
    lambda: AFTPD.from_config(CFG, adapt=False, adaptive_fusion=False),
])
def test_dict_round_trip_gives_identical_commands(make):
    a = make()
    poses, refs = _random_sequence(60, seed=2)
    for p, r in zip(poses[:30], refs[:30]):     # adapt a little first (AFT-PD saves its centres)
        a.step(p, r)
    b = type(a).from_dict(a.to_dict())
    a.reset()
    c = type(a).from_dict(a.to_dict())
    a2 = make()
    fresh = [a2.step(p, r) for p, r in zip(poses, refs)]
    assert fresh == [c.step(p, r) for p, r in zip(poses, refs)]
    assert b.to_dict()["type"] == a.to_dict()["type"]


def test_numpy_scalar_inputs_leave_plain_float_state():
    """Poses from a simulator's numpy state must not turn the controller state into numpy
    scalars (which would make every later step several times slower)."""
    ctl = AFTPD.from_config(CFG)
    for p in np.random.default_rng(3).normal(0, 0.05, (20, 3)):
        ctl.step(p, Reference(0.0, 0.0, 0.0, 0.1, 0.0))
    loop = ctl.loop_theta
    assert all(type(v) is float for v in loop.adapter_p.rls.theta + loop.tuner_d.centers)
    assert type(loop.pd.previous) is float


def test_speed_corrected_variant_removes_the_along_track_lag():
    """With the timed reference a robot that starts 0.1 m behind keeps that lag under the
    paper-faithful v = v_D and closes it with SpeedCorrected (v = v_D - u_x)."""
    from types import SimpleNamespace

    from wmr_design.runtime import ReferenceSelector, SpeedCorrected

    s = np.arange(0.0, 4.0, 1e-3)
    traj = SimpleNamespace(t=s / 0.1, x=s, y=0 * s, theta=0 * s, v=0 * s + 0.1, omega=0 * s)
    lag = {}
    for name, ctl in (("faithful", FixedPD.from_config(CFG, adaptive_fusion=False)),
                      ("speed", SpeedCorrected(FixedPD.from_config(CFG, adaptive_fusion=False)))):
        sel = ReferenceSelector(traj, mode="timed")
        x, y, th, dt = -0.1, 0.0, 0.0, 0.01       # 0.1 m behind q_d(0) = (0, 0)
        for n in range(1000):
            ref = sel.select(None, n * dt)
            cmd = ctl.step((x, y, th), ref)
            x, y, th = (x + cmd.v * math.cos(th) * dt, y + cmd.v * math.sin(th) * dt,
                        th + cmd.omega * dt)
        lag[name] = sel.select(None, 1000 * dt).x - x
    # u_x also enters omega (eq 21), so the faithful robot wiggles a little: not exactly 0.1
    assert lag["faithful"] == pytest.approx(0.1, abs=5e-3)
    assert abs(lag["speed"]) < 1e-3
    wrapped = SpeedCorrected(AFTPD.from_config(CFG))
    wrapped.step((0.0, 0.01, 0.0), Reference(0.05, 0.0, 0.0, 0.1, 0.0))
    assert wrapped.last is wrapped.controller.last
    copy = SpeedCorrected.from_dict(wrapped.to_dict())
    assert copy.to_dict()["controller"]["type"] == "aft-pd"
    with pytest.raises(ControllerError, match="controller"):
        SpeedCorrected(object())
