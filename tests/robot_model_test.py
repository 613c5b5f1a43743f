"""Robot dynamics: interface, Radau reference, straight run, payload, batching, fast paths."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_design.config import Config
from wmr_design.models import compiled
from wmr_design.models.robot import robot_model, straight_run_equilibrium

CFG = Config()
MODEL = robot_model(CFG)


def _same_motors() -> Config:
    return dataclasses.replace(CFG, motors=dataclasses.replace(CFG.motors, right=CFG.motors.left))


def _run(model, x, u, p, n):  # type: ignore[no-untyped-def]
    for _ in range(n):
        x = np.asarray(model.step(x, u, p)).ravel()
    return x


def test_interface() -> None:
    assert MODEL.state_names == ("x", "y", "theta", "omega_l", "omega_r", "i_l", "i_r")
    assert MODEL.input_names == ("pwm_l", "pwm_r")
    assert MODEL.param_names[:2] == ("payload_mass", "payload_yaw_inertia")
    assert MODEL.dt == CFG.llc.sample_time
    assert MODEL.f.size1_in(0) == 7 and MODEL.f.size1_in(1) == 2 and MODEL.f.size1_in(2) == 2
    np.testing.assert_array_equal(MODEL.initial_state(1.0, 2.0, 0.5), [1, 2, 0.5, 0, 0, 0, 0])
    np.testing.assert_array_equal(MODEL.params(), [0.0, 0.0])
    ch = CFG.chassis
    np.testing.assert_allclose(MODEL.params(payload=True),
                               [ch.payload_mass,
                                ch.payload_mass * ch.payload_radius_of_gyration ** 2])


def test_step_matches_radau() -> None:
    """8 random PWM samples (harsh: full-scale jumps every ms) against Radau, tight tolerances."""
    rng = np.random.default_rng(0)
    x_sym, u_sym, p_sym = ca.SX.sym("x", 7), ca.SX.sym("u", 2), ca.SX.sym("p", 2)
    jac = ca.Function("jf", [x_sym, u_sym, p_sym],
                      [ca.jacobian(MODEL.f(x_sym, u_sym, p_sym), x_sym)])
    p = MODEL.params(payload=True)
    x = xr = MODEL.initial_state(0.5, 0.4, 0.3)
    worst = np.zeros(7)
    for u in rng.uniform(-300, 300, (8, 2)):
        x = np.asarray(MODEL.step(x, u, p)).ravel()
        sol = solve_ivp(lambda t, z, u=u: np.asarray(MODEL.f(z, u, p)).ravel(), (0.0, MODEL.dt),
                        xr, method="Radau", rtol=1e-10, atol=1e-12,
                        jac=lambda t, z, u=u: np.asarray(jac(z, u, p)))
        assert sol.success
        xr = sol.y[:, -1]
        worst = np.maximum(worst, np.abs(x - xr))
    # pose to 1e-7 m / rad, wheel speeds to 1e-4 rad/s, currents to 1e-4 A (of ~0.6 A)
    assert np.all(worst[:3] < 1e-7), worst
    assert np.all(worst[3:5] < 1e-4), worst
    assert np.all(worst[5:] < 1e-4), worst


def test_step_matches_radau_after_a_pwm_step() -> None:
    """A PWM step from rest, 100 samples of ``step`` against one Radau run."""
    x_sym, u_sym, p_sym = ca.SX.sym("x", 7), ca.SX.sym("u", 2), ca.SX.sym("p", 2)
    jac = ca.Function("jf", [x_sym, u_sym, p_sym],
                      [ca.jacobian(MODEL.f(x_sym, u_sym, p_sym), x_sym)])
    u, p = np.array([150.0, 140.0]), MODEL.params()
    x0 = MODEL.initial_state()
    ref = solve_ivp(lambda t, z: np.asarray(MODEL.f(z, u, p)).ravel(), (0.0, 100 * MODEL.dt), x0,
                    method="Radau", rtol=1e-12, atol=1e-14, t_eval=np.arange(101) * MODEL.dt,
                    jac=lambda t, z: np.asarray(jac(z, u, p))).y
    xs = [x0]
    for _ in range(100):
        xs.append(np.asarray(MODEL.step(xs[-1], u, p)).ravel())
    err = np.abs(np.array(xs).T - ref).max(axis=1)
    assert np.all(err[:3] < 5e-8), err
    assert np.all(err[3:5] < 1e-5), err   # wheel speeds reach ~6 rad/s
    assert np.all(err[5:] < 1e-5), err    # currents peak at ~0.38 A


def test_step_is_stable_over_a_long_run() -> None:
    x = _run(MODEL, MODEL.initial_state(), np.array([200.0, 180.0]), MODEL.params(), 3000)
    assert np.all(np.isfinite(x))
    assert 0 < x[3] < 25 and 0 < x[4] < 25


def test_straight_run_equal_pwm_gives_v_equals_r_omega() -> None:
    model = robot_model(_same_motors())
    x = _run(model, model.initial_state(0.2, 0.3, 0.0), np.array([150.0, 150.0]), model.params(),
             500)
    assert x[3] == pytest.approx(x[4], rel=1e-12)
    assert abs(x[2]) < 1e-12 and x[1] == pytest.approx(0.3, abs=1e-12)
    xdot = np.asarray(model.f(x, [150.0, 150.0], model.params())).ravel()
    assert xdot[0] == pytest.approx(CFG.geometry.wheel_radius * x[3], rel=1e-12)
    assert xdot[1] == pytest.approx(0.0, abs=1e-15)


def test_body_velocity_follows_eq4_inverse() -> None:
    x = np.array([0.0, 0.0, 0.7, 3.0, 5.0, 0.1, 0.2])
    xdot = np.asarray(MODEL.f(x, [0.0, 0.0], MODEL.params())).ravel()
    r, half = CFG.geometry.wheel_radius, CFG.geometry.half_track
    assert np.hypot(xdot[0], xdot[1]) == pytest.approx(r * 4.0, rel=1e-12)
    assert np.arctan2(xdot[1], xdot[0]) == pytest.approx(0.7, rel=1e-12)
    assert xdot[2] == pytest.approx(r * 2.0 / (2 * half), rel=1e-12)


def test_different_motors_turn_the_robot() -> None:
    # the right motor is weaker: equal PWM turns the robot clockwise (theta decreases)
    x = _run(MODEL, MODEL.initial_state(), np.array([150.0, 150.0]), MODEL.params(), 500)
    assert x[3] > x[4] and x[2] < 0


def test_payload_lowers_acceleration_not_final_speed() -> None:
    u = np.array([150.0, 150.0])
    light = _run(MODEL, MODEL.initial_state(), u, MODEL.params(False), 50)
    heavy = _run(MODEL, MODEL.initial_state(), u, MODEL.params(True), 50)
    assert heavy[3] < 0.9 * light[3] and heavy[4] < 0.9 * light[4]
    light = _run(MODEL, light, u, MODEL.params(False), 2950)
    heavy = _run(MODEL, heavy, u, MODEL.params(True), 2950)
    # no rolling resistance: the payload changes the dynamics, not the steady speed
    assert heavy[3] == pytest.approx(light[3], rel=1e-3)


def test_payload_yaw_inertia_slows_turning() -> None:
    u = np.array([-150.0, 150.0])
    base = MODEL.params()
    more = base + np.array([0.0, 2e-3])
    a = _run(MODEL, MODEL.initial_state(), u, base, 30)
    b = _run(MODEL, MODEL.initial_state(), u, more, 30)
    assert abs(b[2]) < abs(a[2])


def test_pwm_saturates_inside_the_model() -> None:
    x = MODEL.initial_state()
    np.testing.assert_array_equal(np.asarray(MODEL.step(x, [900.0, -900.0], MODEL.params())),
                                  np.asarray(MODEL.step(x, [255.0, -255.0], MODEL.params())))


def test_equilibrium_is_steady() -> None:
    x0, u0 = straight_run_equilibrium(MODEL, 1.8, 0.3, 0.2, 0.1)
    xdot = np.asarray(MODEL.f(x0, u0, MODEL.params(True))).ravel()
    np.testing.assert_allclose(xdot[3:], 0.0, atol=1e-9)
    assert u0[1] > u0[0]  # the weaker right motor needs more PWM


def test_map_evaluates_candidates() -> None:
    rng = np.random.default_rng(1)
    n = 6
    xs = rng.uniform(-1, 1, (7, n))
    us = rng.uniform(-255, 255, (2, n))
    ps = np.vstack([rng.uniform(0, 0.3, n), rng.uniform(0, 1e-3, n)])
    batch = np.asarray(MODEL.step.map(n)(xs, us, ps))
    for k in range(n):
        np.testing.assert_allclose(batch[:, k], np.asarray(MODEL.step(xs[:, k], us[:, k],
                                                                        ps[:, k])).ravel(),
                                   rtol=1e-14, atol=1e-14)


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("wmr-cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("WMR_DESIGN_CACHE", str(path))
    yield path
    mp.undo()


needs_cc = pytest.mark.skipif(compiled._compiler() is None, reason="no C compiler")


@needs_cc
def test_compiled_paths_agree(cache: Path) -> None:
    rng = np.random.default_rng(2)
    fast = MODEL.fast_stepper()
    assert fast.compiled
    ext = MODEL.compiled_step()
    assert list(cache.glob("*.so"))
    p = MODEL.params(True)
    x = MODEL.initial_state(0.1, 0.2, 0.3)
    for u in rng.uniform(-255, 255, (5, 2)):
        ref = np.asarray(MODEL.step(x, u, p)).ravel()
        np.testing.assert_allclose(fast(x, u, p), ref, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.asarray(ext(x, u, p)).ravel(), ref, rtol=1e-12, atol=1e-14)
        x = ref
    np.testing.assert_allclose(np.asarray(ext.map(3)(np.tile(x[:, None], 3), np.ones((2, 3)),
                                                      np.zeros((2, 3))))[:, 1],
                               np.asarray(MODEL.step(x, [1, 1], [0, 0])).ravel(), rtol=1e-12)


@needs_cc
def test_fast_stepper_lanes_equal_single_calls_bit_for_bit(cache: Path) -> None:
    """``lanes`` loops the single robot's machine code: each lane is the single call."""
    rng = np.random.default_rng(3)
    fast = MODEL.fast_stepper()
    libraries = set(cache.glob("*.so"))
    for n in (1, 5, 17):
        xs = rng.uniform(-1, 1, (n, 7))
        us = rng.uniform(-255, 255, (n, 2))
        ps = np.column_stack([rng.uniform(0, 0.3, n), rng.uniform(0, 1e-3, n)])
        out = fast.lanes(n, xs, us, ps).reshape(n, 7)
        for k in range(n):
            np.testing.assert_array_equal(out[k], fast(xs[k], us[k], ps[k]))
    assert set(cache.glob("*.so")) == libraries              # one library for any n
    with pytest.raises(ValueError, match="input u of 3 lanes: expected 6 values, got 4"):
        fast.lanes(3, np.zeros(21), np.zeros(4), np.zeros(6))


def test_fallback_without_compiler(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(compiled, "_compiler", lambda: None)
    with pytest.warns(RuntimeWarning, match="compiler"):
        fast = MODEL.fast_stepper()
    assert not fast.compiled
    x, u, p = MODEL.initial_state(), np.array([100.0, 50.0]), MODEL.params()
    np.testing.assert_array_equal(fast(x, u, p), np.asarray(MODEL.step(x, u, p)).ravel())
    two = fast.lanes(2, np.tile(x, 2), np.tile(u, 2), np.tile(p, 2)).reshape(2, -1)
    np.testing.assert_array_equal(two[1], np.asarray(MODEL.step(x, u, p)).ravel())
    with pytest.warns(RuntimeWarning, match="compiler"):
        assert MODEL.compiled_step() is MODEL.step


# --------------------------------------------------------------------------- benchmarks

def _bench_loop(call, n: int = 1000) -> np.ndarray:  # type: ignore[no-untyped-def]
    x, u, p = MODEL.initial_state(), np.array([120.0, 118.0]), MODEL.params()
    for _ in range(n):
        x = call(x, u, p)
    return x


@pytest.mark.benchmark
def test_benchmark_step_plain(benchmark) -> None:  # type: ignore[no-untyped-def]
    """1000 calls of the plain SX Function (numpy in, numpy out)."""
    benchmark(_bench_loop, lambda x, u, p: np.asarray(MODEL.step(x, u, p)).ravel())


@pytest.mark.benchmark
@needs_cc
def test_benchmark_step_external(benchmark, cache: Path) -> None:  # type: ignore[no-untyped-def]
    """1000 calls of the compiled Function loaded by casadi.external."""
    ext = MODEL.compiled_step()
    benchmark(_bench_loop, lambda x, u, p: np.asarray(ext(x, u, p)).ravel())


@pytest.mark.benchmark
@needs_cc
def test_benchmark_step_fast(benchmark, cache: Path) -> None:  # type: ignore[no-untyped-def]
    """1000 calls of the FastStepper (ctypes, preallocated buffers)."""
    fast = MODEL.fast_stepper()
    benchmark(_bench_loop, fast)


@pytest.mark.benchmark
def test_benchmark_step_map(benchmark) -> None:  # type: ignore[no-untyped-def]
    """One call of step.map(100): 100 candidates at once."""
    mapped = MODEL.step.map(100)
    xs, us, ps = np.zeros((7, 100)), np.full((2, 100), 120.0), np.zeros((2, 100))
    benchmark(mapped, xs, us, ps)
