"""Batched simulation: a whole PSO swarm's step responses in one vectorised run.

The PSO of :mod:`wmr_design.experiments.pso_tuning` scores every particle
(candidate PD gains) on the Table 7 step test.  Running the scalar loop of
:mod:`.closed_loop` once per particle costs ~0.1 s each (1500 runs for 30 x 50),
so this module runs the *same* loop for n candidates at once: every quantity is
a numpy array over candidates, and the dynamics are the robot's compiled
``step.map(n)`` (one C call per sample for the whole swarm).

The computations mirror, operation by operation, the runtime classes the scalar
loop calls: eq 5 (``runtime.tracking``), eq 6 with the first-sample rule and the
wrapped angle difference (``runtime.pd.PD``), the fusion of eq 21-23 with the
Table 4 tuner (``FuzzyGainTuner.evaluate_array``) or a fixed k
(``runtime.fusion``), the LLC of eq 24-26 with conditional-integration
anti-windup and PWM rounding (``runtime.llc``, ``runtime.pi``), and the sensors
of :mod:`.sensors` fed by the same random stream (the camera noise is drawn once
per frame and shared by all candidates, as every scalar run of the same seed
sees it).  ``tests/sim_batch_test.py`` checks the batch against the scalar loop
with the runtime PSO-PD candidate by candidate.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..config import Arena, Config
from ..models.compiled import FastStepper
from ..runtime.fuzzy import K_RULES, FuzzyGainTuner
from .closed_loop import _MODELS, SimulationError
from .disturbances import stream
from .sensors import OverheadCamera, WheelEncoders

__all__ = ["BatchStepper", "step_responses"]

_TWO_PI = 2.0 * math.pi


def _wrap(a: np.ndarray) -> np.ndarray:
    """Wrap to (-pi, pi] as ``runtime.tracking.wrap_angle`` (identity inside the range)."""
    inside = (a > -math.pi) & (a <= math.pi)
    w = np.fmod(a + math.pi, _TWO_PI)
    w = np.where(w <= 0.0, w + _TWO_PI, w) - math.pi
    return np.where(inside, a, w)


class BatchStepper:
    """``step.map(n)`` of the robot model, compiled and called through ctypes.

    ``stepper(X, U)`` advances the states X (n, 7) with inputs U (n, 2) by one
    T_s and returns the new (n, 7) array.
    """

    _cache: dict[tuple[Config, int, bool], "BatchStepper"] = {}

    def __init__(self, config: Config, n: int, payload: bool = False) -> None:
        from ..models.robot import robot_model

        if config not in _MODELS:
            _MODELS[config] = robot_model(config)
        model = _MODELS[config]
        mapped = model.step.map(n)
        xs, us = ca.MX.sym("X", 7 * n), ca.MX.sym("U", 2 * n)
        p = ca.MX.sym("P", 2 * n)
        out = mapped(ca.reshape(xs, 7, n), ca.reshape(us, 2, n), ca.reshape(p, 2, n))
        fn = ca.Function(f"robot_step_batch{n}", [xs, us, p], [ca.reshape(out, 7 * n, 1)])
        self.n = n
        self._fast = FastStepper(fn)
        self._p = np.tile(model.params(payload=payload), n)

    @classmethod
    def get(cls, config: Config, n: int, payload: bool = False) -> "BatchStepper":
        """A cached stepper for (config, n, payload)."""
        key = (config, int(n), bool(payload))
        if key not in cls._cache:
            cls._cache[key] = cls(config, int(n), payload)
        return cls._cache[key]

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self._fast(x.ravel(), u.ravel(), self._p).reshape(self.n, 7)


class _BatchPI:
    """Vectorised ``runtime.pi.PI`` (eq 24, saturation, anti-windup that integrates up to
    the limit and never beyond) for several loops at once: gains and limits have one row
    per loop, values are (rows, n)."""

    def __init__(self, kp, ki, dt: float, limit, n: int) -> None:
        col = lambda v: np.asarray(v, dtype=float).reshape(-1, 1)  # noqa: E731
        self.kp, self.ki, self.limit = col(kp), col(ki), col(limit)
        self.has_ki = self.ki > 0.0
        self.ki_safe = np.where(self.has_ki, self.ki, 1.0)
        self.dt = dt
        self.integral = np.zeros((self.kp.shape[0], n))

    def step(self, e: np.ndarray) -> np.ndarray:
        lim, ki, integral = self.limit, self.ki, self.integral
        kpe = self.kp * e
        trial = integral + e * self.dt
        u = kpe + ki * trial
        up = (u > lim) & (e > 0.0)
        down = ~up & (u < -lim) & (e < 0.0)
        b_up = np.where(self.has_ki, (lim - kpe) / self.ki_safe, integral)
        b_dn = np.where(self.has_ki, (-lim - kpe) / self.ki_safe, integral)
        integral = np.where(up, np.where(b_up > integral, b_up, integral),
                            np.where(down, np.where(b_dn < integral, b_dn, integral), trial))
        self.integral = integral
        u = kpe + ki * integral
        return np.minimum(np.maximum(u, -lim), lim)


def step_responses(config: Config, gains: np.ndarray, *, seed: int | None = None,
                   angle: float | None = None, duration: float | None = None,
                   start: tuple[float, float, float] = (1.5, 1.2, 0.0),
                   adaptive_fusion: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The Table 7 step test for n fixed-gain (PSO-PD) candidates at once.

    Parameters
    ----------
    config : Config
    gains : array_like, shape (n, 6)
        (kp_x, kd_x, kp_y, kd_y, kp_theta, kd_theta) per candidate.
    seed, angle, duration, start
        As :func:`wmr_design.sim.closed_loop.simulate_step`.
    adaptive_fusion : bool, optional
        Override ``config.hlc.adaptive_fusion``.

    Returns
    -------
    t : ndarray, shape (n_steps,)
    theta : ndarray, shape (n, n_steps)
        True (unwrapped) heading of each candidate, as ``LoopRecord.series["theta"]``.
    """
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    if g.ndim != 2 or g.shape[1] != 6 or np.any(g < 0):
        raise SimulationError(f"gains: expected an (n, 6) array of gains >= 0, got shape {g.shape}")
    n = g.shape[0]
    seed = config.disturbance.seed if seed is None else int(seed)
    angle = config.sim.step_angle if angle is None else float(angle)
    duration = config.sim.step_duration if duration is None else float(duration)
    dt = config.llc.sample_time
    n_steps = int(round(duration / dt)) + 1
    hlc_every = max(1, int(round(config.hlc.sample_time / dt)))
    hl, llc, geo = config.hlc, config.llc, config.geometry
    if getattr(llc, "offset_output", "error") != "error":
        raise SimulationError(f"llc.offset_output = {llc.offset_output!r}: the batched simulation "
                              "mirrors the 'error' form of eq 26 only; use the scalar loop")
    adaptive = hl.adaptive_fusion if adaptive_fusion is None else adaptive_fusion
    tuner = FuzzyGainTuner(K_RULES) if adaptive else None
    inv_scale = 1.0 / hl.fuzzy.fusion_error_scale
    target = math.remainder(start[2] + angle, _TWO_PI)
    ref_x, ref_y, ref_th, ref_v, ref_w = start[0], start[1], target, 0.0, 0.0

    cam = OverheadCamera(config.camera, Arena(), config.markings, stream(seed, "camera"), dt)
    enc = WheelEncoders(config.encoder, dt)
    captures = set(cam.capture_steps(n_steps).tolist())
    latency = cam.latency_steps
    stepper = BatchStepper.get(config, n)
    pwm_max = config.motors.left.pwm_max
    pi_lr = _BatchPI((llc.pi_left.kp, llc.pi_right.kp), (llc.pi_left.ki, llc.pi_right.ki), dt,
                     (pwm_max, pwm_max), n)
    pi_o = _BatchPI(llc.pi_offset.kp, llc.pi_offset.ki, dt, llc.offset_limit, n)
    e_lr = np.empty((2, n))
    inv_r, l_over_r, tl_over_r = 1.0 / geo.wheel_radius, geo.half_track / geo.wheel_radius, \
        geo.track_width / geo.wheel_radius
    ds_pc = 0.5 * geo.wheel_radius * enc.rad_per_count
    dth_pc = geo.wheel_radius * enc.rad_per_count / geo.track_width
    cpr = enc.counts_per_rad
    window = enc.window
    kpx, kdx, kpy, kdy, kpt, kdt = (g[:, i] for i in range(6))
    inv_dt = 1.0 / hl.sample_time
    lim_w = hl.max_angular_velocity

    def measure(xv, yv, thv):
        """Vectorised OverheadCamera.measure with one shared noise draw."""
        nz = cam._rng.normal(0.0, cam.noise, 4) if cam.noise > 0.0 else np.zeros(4)
        gx, gy = xv + cam.offset * np.cos(thv), yv + cam.offset * np.sin(thv)
        ur = np.floor(xv * cam.sx + nz[0]) + 0.5
        vr = np.floor((cam.height_m - yv) * cam.sy + nz[1]) + 0.5
        ug = np.floor(gx * cam.sx + nz[2]) + 0.5
        vg = np.floor((cam.height_m - gy) * cam.sy + nz[3]) + 0.5
        return (ur / cam.sx, cam.height_m - vr / cam.sy,
                np.arctan2(-(vg - vr) / cam.sy, (ug - ur) / cam.sx))

    ones = np.ones(n)
    state = np.tile([start[0], start[1], start[2], 0.0, 0.0, 0.0, 0.0], (n, 1))
    ex_, ey_, et_ = measure(start[0] * ones, start[1] * ones, start[2] * ones)
    est_x, est_y, est_th = ex_.copy(), ey_.copy(), et_.copy()
    odo_x, odo_y, odo_th = np.zeros(n), np.zeros(n), np.zeros(n)
    marks: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    pending: list = []
    ang_l, ang_r = np.zeros(n), np.zeros(n)
    prev_l, prev_r = np.zeros(n), np.zeros(n)
    cnt_l, cnt_r = np.zeros(n), np.zeros(n)
    hist_l, hist_r = [np.zeros(n)] * window, [np.zeros(n)] * window
    n_l, n_r = np.zeros(n), np.zeros(n)
    prev_e = None
    v_cmd, w_cmd = np.zeros(n), np.zeros(n)
    theta = np.empty((n, n_steps))
    for k in range(n_steps):
        x, y, th = state[:, 0], state[:, 1], state[:, 2]
        if k in captures:
            pending.append((k + latency, k, measure(x, y, th)))
            marks[k] = (odo_x.copy(), odo_y.copy(), odo_th.copy())
        while pending and pending[0][0] <= k:
            _, kc, (mx, my, mth) = pending.pop(0)
            ox, oy, oth = marks.pop(kc)
            c, s = np.cos(oth), np.sin(oth)                        # sensors.between
            dx, dy = odo_x - ox, odo_y - oy
            bx, by, bth = c * dx + s * dy, -s * dx + c * dy, _wrap_sensor(odo_th - oth)
            c, s = np.cos(mth), np.sin(mth)                        # sensors.compose
            est_x, est_y = mx + c * bx - s * by, my + s * bx + c * by
            est_th = _wrap_sensor(mth + bth)
        if k % hlc_every == 0:
            dx, dy = est_x - ref_x, est_y - ref_y                  # eq 5 (runtime.tracking)
            c, s = np.cos(est_th), np.sin(est_th)
            e_x, e_y, e_t = c * dx + s * dy, c * dy - s * dx, _wrap(est_th - ref_th)
            if prev_e is None:                                      # PD: first sample, rate 0
                r_x = r_y = r_t = np.zeros(n)
            else:
                r_x = (e_x - prev_e[0]) * inv_dt
                r_y = (e_y - prev_e[1]) * inv_dt
                r_t = _wrap(e_t - prev_e[2]) * inv_dt
            prev_e = (e_x, e_y, e_t)
            u_x = kpx * e_x + kdx * r_x
            u_y = kpy * e_y + kdy * r_y
            u_t = kpt * e_t + kdt * r_t
            kf = tuner.evaluate_array(e_x * inv_scale, e_y * inv_scale) if tuner else hl.fusion_k
            dw = kf * (u_x + u_y) + (1.0 - kf) * u_t              # eq 21-22
            w_cmd = np.minimum(np.maximum(ref_w - dw, -lim_w), lim_w)              # eq 23
            v_cmd = ref_v * ones
        a, b = v_cmd * inv_r, w_cmd * l_over_r                      # LLC, eq 4
        wl_t, wr_t = a - b, a + b
        if llc.use_offset:
            delta = pi_o.step(w_cmd * tl_over_r + (n_l - n_r))[0]   # eq 25
        else:
            delta = 0.0
        e_lr[0] = (wl_t - n_l) - delta                              # eq 26
        e_lr[1] = (wr_t - n_r) + delta
        pwm = np.rint(pi_lr.step(e_lr))                             # eq 24, PI_left/right
        theta[:, k] = th
        state = stepper(state, pwm.T)
        wl, wr = state[:, 3], state[:, 4]
        h = 0.5 * dt                                                # WheelEncoders.step
        ang_l = ang_l + h * (prev_l + wl)
        ang_r = ang_r + h * (prev_r + wr)
        prev_l, prev_r = wl, wr
        cl, cr = np.floor(ang_l * cpr), np.floor(ang_r * cpr)
        d_l, d_r = cl - cnt_l, cr - cnt_r
        cnt_l, cnt_r = cl, cr
        i = k % window
        old_l, old_r = hist_l[i], hist_r[i]
        hist_l[i], hist_r[i] = cl, cr
        filled = min(k + 1, window)
        if k + 1 <= window:
            old_l, old_r = 0.0, 0.0
        scale = enc.rad_per_count / (filled * dt)
        n_l, n_r = (cl - old_l) * scale, (cr - old_r) * scale
        ds, dth = (d_r + d_l) * ds_pc, (d_r - d_l) * dth_pc         # PoseEstimator.update
        am = est_th + 0.5 * dth
        est_x = est_x + ds * np.cos(am)          # exact no-op where no count changed (ds = 0)
        est_y = est_y + ds * np.sin(am)
        est_th = np.where((d_l != 0) | (d_r != 0), _wrap_sensor(est_th + dth), est_th)
        ao = odo_th + 0.5 * dth
        odo_x = odo_x + ds * np.cos(ao)
        odo_y = odo_y + ds * np.sin(ao)
        odo_th = odo_th + dth
    if not np.all(np.isfinite(state)):
        raise SimulationError("a candidate's simulated state became NaN or inf")
    return np.arange(n_steps) * dt, np.unwrap(theta, axis=1)


def _wrap_sensor(a: np.ndarray) -> np.ndarray:
    """``sensors._wrap`` vectorised: fmod-based wrap to (-pi, pi] (applied always)."""
    w = np.fmod(a + math.pi, _TWO_PI)
    return np.where(w <= 0.0, w + _TWO_PI, w) - math.pi
