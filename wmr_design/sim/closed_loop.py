"""The two-layer closed loop of Fig 5 in simulation.

One simulation step is the T_s = 1 ms of the paper's HLC and LLC (section 3):

1. the overhead camera captures a frame every ``1 / fps`` s; it reaches the HLC
   ``latency`` s later and resets the pose estimate (:mod:`.sensors`);
2. the high-level controller (a runtime class: ``FixedPD``, ``AFTPD`` or ``PSOPD``)
   runs at its period on the *estimated* pose and the reference way-point
   (``ReferenceSelector``, or a fixed reference for the step test) and returns
   (v_D, omega_c); case C adds its perturbation to omega_c;
3. the runtime ``LowLevelController`` (PI_left, PI_right, PI_offset, eq 24-26)
   turns (v, omega) and the MCU's encoder speed estimates N_l, N_r into PWM;
4. the robot dynamics (``wmr_design.models.robot``, compiled step, PWM held over
   the step) advance the true state; the encoders count the new wheel angles and
   odometry integrates the counts.

The loop runs the runtime objects themselves.  Between two camera events (a frame
captured, a frame delivered) every sample does the same, so those samples run as one
compiled call (:mod:`.traced`: the sample traced once from the same objects on CasADi
symbols, compiled to C, bit for bit the Python loop) when the controller is a fixed-gain
PD or AFT-PD with the floating-point LLC and the "window" speed estimate
(:func:`.traced.traceable`); any other loop (the firmware's fixed-point LLC, edge timing,
NMPC, Kanayama, pure pursuit, on-line PSO-PD, a wrapped controller) runs sample by sample
on the objects, as does ``compiled=False``.  :func:`run_loop` is the engine;
:func:`simulate` runs a path (Table 8, Fig 16), :func:`simulate_step` the in-place
orientation step (Table 7), and the straight run of Table 6 calls :func:`run_loop` with
a constant command and no HLC.

Batched: the same loop runs n candidates at once (a PSO swarm, each particle a set
of PD gains): ``run_loop(..., batch=n)`` with a controller made with ``batch=n``
(``PSOPD.from_config(cfg, gains=G, batch=n)``).  Every object of the loop is then the
same runtime or sensor class on arrays of n (:mod:`wmr_design.runtime.ops`), the
plant steps the n robots in one compiled call, and every candidate sees the camera
noise of the seed, so candidate i's run equals the scalar run with its gains (a
property test checks 1e-9); the compiled segments run the n robots one after the other.
A Monte-Carlo chunk gives each candidate (lane) its own run instead:
``plant=plant_for(cfg, payload, n).with_params(P)`` with P of shape (n_p, n), one drawn
parameter vector per lane, and ``seed=[s_0, ..., s_{n-1}]``, one seed per lane: lane i's
camera draws from ``stream(s_i, "camera")`` what the scalar camera of seed s_i draws, and
case C's perturbation is (n_steps, n), lane i's that of seed s_i (:func:`lane_seeds`,
:func:`path_run`), so lane i equals the scalar run of seed s_i with its plant
(``tests/sim_lanes_test.py``).  What the batch cannot model is refused by name
(:func:`check_batch`).  :func:`simulate_batch` is :func:`simulate` for a batch.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Arena, Config
from ..models.robot import RobotModel, robot_model
from ..runtime.reference import Reference, ReferenceSelector
from .disturbances import angular_perturbation, check_case, stream
from .plant import Plant
from .result import SimulationResult
from .fixed_encoders import make_encoders
from ..runtime.pose import PoseEstimator
from .pixel_camera import PixelCamera
from .sensors import OverheadCamera
from .traced import RECORDED, CompiledLoop, traceable

__all__ = ["LoopRecord", "run_loop", "simulate", "simulate_batch", "simulate_step",
           "path_vertices", "path_run", "make_llc", "check_batch", "SimulationError",
           "plant_for", "model_for", "lane_seeds"]

_NAN = float("nan")


class SimulationError(RuntimeError):
    """A simulation could not run (inconsistent periods, a state that became NaN)."""


@dataclass(frozen=True)
class LoopRecord:
    """Raw per-step series of :func:`run_loop` (numpy arrays of length ``n_steps``; of shape
    (n, n_steps) for a batch of n candidates, ``final_state`` then (n_x, n))."""

    series: dict[str, np.ndarray]
    gains: dict[str, np.ndarray]
    final_state: np.ndarray


_MODELS: dict[Config, RobotModel] = {}
_PLANTS: dict[tuple[Config, bool, int | None, int], Plant] = {}


def plant_for(config: Config, payload: bool = False, batch: int | None = None) -> Plant:
    """The compiled robot plant of ``config`` (case B: ``payload=True``; ``batch=n``: n
    robots at once), built once per thread (a plant's compiled call owns its buffers, and
    the call releases the interpreter lock: a multi-threaded Dask worker runs several)."""
    key = (config, bool(payload), batch, threading.get_ident())
    if key not in _PLANTS:
        model = model_for(config)
        _PLANTS[key] = Plant(model.step, model.params(payload=payload), batch=batch, model=model)
    return _PLANTS[key]


def model_for(config: Config) -> RobotModel:
    """The robot model of ``config`` (ideal or realistic), built once."""
    if config not in _MODELS:
        _MODELS[config] = robot_model(config)
    return _MODELS[config]


def make_llc(config: Config, use_offset: bool | None = None, batch: int | None = None) -> Any:
    """The runtime LLC of ``config`` (``use_offset`` overrides the config): the float
    ``LowLevelController``, or with ``llc.arithmetic = "fixed"`` the firmware's
    fixed-point ``FixedPointLLC``."""
    if config.llc.arithmetic == "fixed":
        from ..runtime.fixed_point import FixedPointLLC

        return FixedPointLLC.from_config(config, use_offset=use_offset)
    from ..runtime.llc import LowLevelController

    return LowLevelController.from_config(config, use_offset=use_offset, batch=batch)


def check_batch(config: Config, batch: int, hlc: Any = None, llc: Any = None) -> None:
    """Refuse, by name, what the batched loop cannot model.

    Raises
    ------
    SimulationError
        ``batch`` < 1; ``llc.arithmetic = "fixed"`` (the firmware's integer LLC runs one
        robot); ``camera.model = "pixels"`` (the detector on a frame per candidate);
        ``encoder.estimator = "edge_timing"`` (each wheel's edge queue is its own); an
        HLC or LLC not made with the same ``batch`` (AFT-PD's LS-adapted tuners, the
        on-line PSO-PD, NMPC, Kanayama and pure pursuit run one robot).
    """
    if not (isinstance(batch, int) and batch >= 1):
        raise SimulationError(f"batch: expected an integer >= 1, got {batch!r}")
    scalar = "; run the scalar loop (batch=None) or change the field"
    if config.llc.arithmetic != "float":
        raise SimulationError(f"llc.arithmetic = {config.llc.arithmetic!r}: the batched loop runs "
                              "the floating-point LLC only" + scalar)
    if config.camera.model != "noise":
        raise SimulationError(f"camera.model = {config.camera.model!r}: the batched loop models "
                              "the pose camera only (a rendered frame per candidate)" + scalar)
    if config.encoder.estimator != "window":
        raise SimulationError(f"encoder.estimator = {config.encoder.estimator!r}: the batched "
                              "loop models only the 'window' speed estimate" + scalar)
    for role, obj in (("hlc", hlc), ("llc", llc)):
        if obj is not None and getattr(obj, "batch", None) != batch:
            kind = getattr(obj, "kind", type(obj).__name__)
            raise SimulationError(f"{role}: {kind!r} was not made for a batch of {batch} "
                                  f"(got batch={getattr(obj, 'batch', None)!r}); fixed-pd and "
                                  "pso-pd (off line) run batched: "
                                  "PSOPD.from_config(cfg, gains=G, batch=n)")


def loop_core(hlc: Any, llc: Any, plant: Any, enc: Any, est: Any, enc_l: int = 3,
              enc_r: int = 4) -> Any:
    """One sample of the loop after the camera and the reference: the HLC (when
    ``active``), the case C perturbation, the LLC, the plant, the encoders, the odometry.

    ``core(active, pose, ref, pert, v, omega, n_l, n_r, state, k) -> (v, omega, omega_applied,
    pwm_l, pwm_r, state, n_l, n_r, k)``: the commands held between HLC samples, the MCU's
    speed estimates and the fusion weight go in and come out.  :func:`run_loop` calls it
    on floats or arrays, and :mod:`.traced` on CasADi symbols to compile it.
    """
    def core(active: bool, pose: Any, ref: Any, pert: Any, v_cmd: Any, w_cmd: Any, n_l: Any,
             n_r: Any, state: Any, k_fusion: Any) -> tuple[Any, ...]:
        if active:
            cmd = hlc.step(pose, ref)
            v_cmd, w_cmd = cmd.v, cmd.omega
            k_fusion = hlc.last.k
        w_app = w_cmd + pert
        pl, pr = llc.step(v_cmd, w_app, n_l, n_r)
        state = plant(state, [pl, pr])
        n_l, n_r, d_l, d_r = enc.step(state[enc_l], state[enc_r])
        est.update(d_l, d_r)
        return v_cmd, w_cmd, w_app, pl, pr, state, n_l, n_r, k_fusion

    return core


def lane_seeds(seed: int | Sequence[int], batch: int | None) -> int | list[int]:
    """``seed`` as an int, or with ``batch=n`` and a sequence as a list of n ints (one per
    lane); raises :class:`SimulationError` for a sequence of another length or without a
    batch."""
    if isinstance(seed, (int, np.integer)):
        return int(seed)
    seeds = [int(s) for s in seed]
    if batch is None or len(seeds) != batch:
        raise SimulationError(f"seed: a sequence of {len(seeds)} seeds (one per lane) needs "
                              f"batch={len(seeds)}, the loop runs batch={batch!r}")
    return seeds


def _perturbation_rows(perturbation: np.ndarray | None, n_steps: int,
                       batch: int | None) -> list[Any]:
    """Case C's perturbation sample by sample: floats, or rows of n (one per lane)."""
    if perturbation is None:
        return [0.0] * n_steps
    p = np.asarray(perturbation, float)
    if p.ndim == 2 and (batch is None or p.shape[1] != batch):
        raise SimulationError(f"perturbation: expected (n_steps, {batch}) for a batch of "
                              f"{batch}, got shape {p.shape}")
    if p.shape[0] < n_steps:
        raise SimulationError(f"perturbation: expected {n_steps} samples, got {p.shape[0]}")
    return p.tolist() if p.ndim == 1 else list(p)


def run_loop(config: Config, start: tuple[float, float, float], n_steps: int, *,
             hlc: Any = None, reference: Any = None, command: tuple[float, float] = (0.0, 0.0),
             llc: Any = None, payload: bool = False, perturbation: np.ndarray | None = None,
             seed: int | Sequence[int] = 0, arena: Arena | None = None,
             plant: Plant | None = None, batch: int | None = None,
             compiled: bool = True) -> LoopRecord:
    """Run the closed loop for ``n_steps`` samples of T_s (of n candidates with ``batch=n``).

    Parameters
    ----------
    config : Config
    start : tuple of float
        True initial pose ``(x, y, theta)``; the robot is at rest.
    n_steps : int
        Number of samples.
    hlc : object, optional
        High-level controller with ``step(pose, reference) -> Command(v, omega)`` and
        ``last`` (its ``HLCRecord``: gains and fusion k, recorded each step); None runs
        the LLC on the constant ``command``.
    reference : ReferenceSelector or Reference, optional
        Where the reference comes from (required with ``hlc``).
    command : tuple of float
        ``(v, omega)`` sent to the LLC when there is no HLC.
    llc : object, optional
        The low-level controller (default :func:`make_llc`).
    payload : bool
        Case B: the model carries the payload.
    perturbation : ndarray, optional
        Added to omega_c at each sample (case C): (n_steps,), or with ``batch=n``
        (n_steps, n), column i candidate i's.
    seed : int or sequence of int
        Seed of the camera noise; with ``batch=n`` a sequence of n seeds gives each
        candidate its own (candidate i's that of the scalar run of seed i).
    arena : Arena, optional
        The floor the camera image spans (default: the paper's 3.0 m x 2.4 m).
    plant : Plant, optional
        The plant to step (default :func:`plant_for` ``(config, payload, batch)``), e.g.
        one of a Monte-Carlo run's drawn parameters (with a batch, one column of
        parameters per candidate: :meth:`Plant.with_params`); its ``model`` gives the
        initial state and the states the encoders count.
    batch : int, optional
        Run n candidates at once (see the module docstring); ``hlc`` (and ``llc``, if
        given) made with the same ``batch``, ``reference`` a ``Reference`` or a
        selector made with it.
    compiled : bool
        Run the samples between camera events as compiled segments (:mod:`.traced`) when
        the loop's objects allow it (:func:`.traced.traceable`); False runs every sample
        on the runtime objects (floats, or numpy arrays for a batch).

    Returns
    -------
    LoopRecord
    """
    dt = config.llc.sample_time
    if abs(config.hlc.sample_time - dt) > 1e-12 * dt and config.hlc.sample_time < dt:
        raise SimulationError(f"hlc.sample_time {config.hlc.sample_time:g} s is shorter than the "
                              f"simulation step llc.sample_time {dt:g} s")
    hlc_every = max(1, int(round(config.hlc.sample_time / dt)))
    if hlc is not None and reference is None:
        raise SimulationError("an HLC needs a reference: pass a ReferenceSelector or a Reference")
    if batch is not None:
        check_batch(config, batch, hlc, llc)
        if (isinstance(reference, ReferenceSelector) and reference.mode == "nearest"
                and reference.batch != batch):
            raise SimulationError(f"reference: a 'nearest' selector for a batch of {batch} "
                                  f"(ReferenceSelector.from_config(..., batch={batch})), got "
                                  f"batch={reference.batch!r}")
    plant = plant_for(config, payload, batch) if plant is None else plant
    if plant.batch != batch:
        raise SimulationError(f"plant: made for batch={plant.batch!r}, the loop runs "
                              f"batch={batch!r}")
    model = plant.model
    enc_l, enc_r = (3, 4) if model is None else model.encoder_states
    llc = make_llc(config, batch=batch) if llc is None else llc
    seeds = lane_seeds(seed, batch)       # one seed, or one per lane
    rng = (stream(seeds, "camera") if isinstance(seeds, int)
           else [stream(s, "camera") for s in seeds])
    cam: PixelCamera | OverheadCamera
    if config.camera.model == "pixels" and isinstance(rng, np.random.Generator):  # scalar only
        cam = PixelCamera(config, arena or Arena(), rng, dt)
    else:
        cam = OverheadCamera(config.camera, arena or Arena(), config.markings, rng, dt, batch)
    enc = make_encoders(config.encoder, dt, config.llc.arithmetic, batch)
    x0 = plant.initial_state(*start)
    state = x0
    if batch is None:
        x, y, th = start
    else:
        x, y, th = state[0], state[1], state[2]
        x0 = x0[:, 0]
    first = cam.measure(x, y, th)
    if first is None:
        raise SimulationError(f"the camera does not find the robot at its start {start}")
    est = PoseEstimator(config.geometry, enc.rad_per_count, first, batch)
    captures = set(cam.capture_steps(n_steps).tolist())
    latency = cam.latency_steps
    pending: deque[Any] = deque()
    selector = reference if isinstance(reference, ReferenceSelector) else None
    fixed_ref = reference if selector is None else None
    pert = _perturbation_rows(perturbation, n_steps, batch)

    names = ("t", "x", "y", "theta", "x_hat", "y_hat", "theta_hat", "x_d", "y_d", "theta_d",
             "omega_l", "omega_r", "n_l", "n_r", "pwm_l", "pwm_r", "v", "omega", "k")

    def series_buffer(fill: float) -> np.ndarray:
        # one row per sample (a column per candidate of a batch)
        return np.full(n_steps if batch is None else (n_steps, batch), fill)

    rec = {name: series_buffer(0.0) for name in names}
    rec["t"] = np.arange(n_steps) * dt if batch is None else np.repeat(
        (np.arange(n_steps) * dt)[:, None], batch, axis=1)
    r_x, r_y, r_th = rec["x"], rec["y"], rec["theta"]
    r_xh, r_yh, r_thh = rec["x_hat"], rec["y_hat"], rec["theta_hat"]
    r_xd, r_yd, r_thd = rec["x_d"], rec["y_d"], rec["theta_d"]
    r_wl, r_wr, r_nl, r_nr = rec["omega_l"], rec["omega_r"], rec["n_l"], rec["n_r"]
    r_pl, r_pr, r_v, r_w, r_k = rec["pwm_l"], rec["pwm_r"], rec["v"], rec["omega"], rec["k"]
    gain_names = ("kp_x", "kp_y", "kp_theta", "kd_x", "kd_y", "kd_theta")
    gain_rec: list[Any] = [series_buffer(_NAN) for _ in gain_names] if hlc is not None else []
    g_px, g_py, g_pt, g_dx, g_dy, g_dt = gain_rec or ([None] * 6)

    wl = wr = 0.0
    n_l = n_r = 0.0
    v_cmd, w_cmd = command
    ref = fixed_ref if fixed_ref is not None else Reference(_NAN, _NAN, _NAN, 0.0, 0.0)
    k_fusion = _NAN
    core = loop_core(hlc, llc, plant, enc, est, enc_l, enc_r)
    segments = None
    if (compiled and hlc is not None and plant.compiled and plant.model is not None
            and traceable(hlc, llc, enc)):
        segments = CompiledLoop(hlc, llc, enc, est, reference, plant, batch, hlc_every > 1)
        segments.prepare(n_steps, (np.arange(n_steps) % hlc_every == 0), pert)
    capture_list = sorted(captures)
    next_capture = 0
    k = 0
    while k < n_steps:
        if k in captures:
            meas = cam.measure(x, y, th)
            if meas is not None:              # a pixels camera drops a frame without a robot
                pending.append((k + latency, k, meas))
                est.mark(k)
        while pending and pending[0][0] <= k:
            _, k_cap, meas = pending.popleft()
            est.correct(k_cap, meas)
        if segments is not None and segments.ready(k):
            # the samples up to the next camera event, in one compiled call
            while next_capture < len(capture_list) and capture_list[next_capture] <= k:
                next_capture += 1
            k1 = n_steps
            if next_capture < len(capture_list):
                k1 = min(k1, capture_list[next_capture])
            if pending:
                k1 = min(k1, pending[0][0])
            ref, (v_cmd, w_cmd, n_l, n_r, k_fusion), state = segments.run(
                k, k1, ref, dt, (v_cmd, w_cmd, n_l, n_r, k_fusion), state)
            x, y, th, wl, wr = state[0], state[1], state[2], state[3], state[4]
            k = k1
            continue
        if segments is not None:
            segments.flush()
        pose = (est.x, est.y, est.theta)
        active = hlc is not None and k % hlc_every == 0
        if active:
            if selector is not None:
                ref = selector.select(pose, k * dt)
        r_x[k], r_y[k], r_th[k] = x, y, th
        r_xh[k], r_yh[k], r_thh[k] = pose
        r_xd[k], r_yd[k], r_thd[k] = ref.x, ref.y, ref.theta
        r_wl[k], r_wr[k], r_nl[k], r_nr[k] = wl, wr, n_l, n_r
        v_cmd, w_cmd, w_app, pl, pr, state, n_l, n_r, k_fusion = core(
            active, pose, ref, pert[k], v_cmd, w_cmd, n_l, n_r, state, k_fusion)
        if active:
            last = hlc.last                       # HLCRecord: gains and k of this step
            kp, kd = last.kp, last.kd
            g_px[k], g_py[k], g_pt[k] = kp[0], kp[1], kp[2]
            g_dx[k], g_dy[k], g_dt[k] = kd[0], kd[1], kd[2]
        r_pl[k], r_pr[k], r_v[k], r_w[k], r_k[k] = pl, pr, v_cmd, w_app, k_fusion
        x, y, th, wl, wr = state[0], state[1], state[2], state[3], state[4]
        k += 1
    if segments is not None:
        segments.flush()
        steps = segments.compiled_steps
        series_of = {name: rec[name] for name in names} | dict(zip(gain_names, gain_rec))
        for j, name in enumerate(RECORDED):
            values = segments.records[:, steps, j]
            series_of[name][steps] = values[0] if batch is None else values.T
    if not np.all(np.isfinite(state)):
        raise SimulationError("the simulated state became NaN or inf; check the gains and limits")
    series = {name: np.ascontiguousarray(values.T) for name, values in rec.items()}
    if batch is not None:
        series["t"] = series["t"][0].copy()
    series["theta"] = np.unwrap(series["theta"], axis=-1)
    gains = {}
    for name, values in zip(gain_names, gain_rec):
        a = np.asarray(values).T
        # the HLC may run every few samples: hold its gains in between
        idx = np.where(np.isfinite(a), np.arange(n_steps), 0)
        gains[name] = np.take_along_axis(a, np.maximum.accumulate(idx, axis=-1), axis=-1)
    return LoopRecord(series=series, gains=gains, final_state=state)


def path_vertices(trajectory: Any) -> np.ndarray:
    """The poly-line behind a trajectory (m x 2): its ``path`` attribute when it has one
    (the planner's ``Trajectory``), else its first and last way-points and the points
    where its direction of travel changes."""
    path = getattr(trajectory, "path", None)
    if path is not None:
        return np.asarray(path, dtype=float).reshape(-1, 2)
    xy = np.stack([np.asarray(trajectory.x, float), np.asarray(trajectory.y, float)], axis=1)
    keep = np.r_[True, np.any(np.abs(np.diff(xy, axis=0)) > 1e-12, axis=1)]
    xy = xy[keep]
    if xy.shape[0] < 3:
        return xy
    d = np.diff(xy, axis=0)
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading)))) > 1e-6
    return np.vstack([xy[0], xy[1:-1][turn], xy[-1]])


def path_run(config: Config, trajectory: Any, case: str = "A",
             seed: int | Sequence[int] | None = None,
             start: tuple[float, float, float] | None = None,
             duration: float | None = None
             ) -> tuple[str, Any, tuple[Any, ...], int, np.ndarray | None]:
    """The set-up of a path run, shared by :func:`simulate` and :func:`simulate_batch`.

    Returns ``(case, seed, start, n_steps, perturbation)``: the checked case, the
    seed (default ``config.disturbance.seed``), the start pose (default the first
    way-point), the number of T_s samples (default duration: the trajectory's plus
    ``config.sim.settle_time``) and case C's perturbation of omega_c (None otherwise).
    With a sequence of n seeds (one per lane of a batch) the seed comes back as a list
    and the perturbation as (n_steps, n), column i that of seed i.
    """
    case = check_case(case)
    if seed is None:
        seed = config.disturbance.seed
    seed = int(seed) if isinstance(seed, (int, np.integer)) else [int(s) for s in seed]
    dt = config.llc.sample_time
    if start is None:
        start = (float(trajectory.x[0]), float(trajectory.y[0]), float(trajectory.theta[0]))
    if duration is None:
        duration = float(trajectory.t[-1] - trajectory.t[0]) + config.sim.settle_time
    n_steps = int(round(duration / dt)) + 1
    perturbation = None
    if case == "C":
        perturbation = (
            angular_perturbation(config.disturbance, n_steps, dt, stream(seed, "case C"))
            if isinstance(seed, int) else
            np.stack([angular_perturbation(config.disturbance, n_steps, dt, stream(s, "case C"))
                      for s in seed], axis=1))
    return case, seed, start, n_steps, perturbation


def simulate(config: Config, trajectory: Any, controller: Any, *, case: str = "A",
             seed: int | None = None, start: tuple[float, float, float] | None = None,
             duration: float | None = None, name: str | None = None,
             arena: Arena | None = None, plant: Plant | None = None) -> SimulationResult:
    """Track ``trajectory`` with the high-level ``controller`` (Table 8, Fig 16, ``simulate``).

    Parameters
    ----------
    config : Config
    trajectory
        Timed way-points (arrays ``t, x, y, theta, v, omega``), e.g. the planner's.
    controller
        A runtime high-level controller (``FixedPD``, ``AFTPD``, ``PSOPD``); it is
        reset before the run.
    case : {"A", "B", "C"}
        Nominal, payload (model parameters), or angular-velocity perturbations.
    seed : int, optional
        Seed of the camera noise and the case C perturbations (default
        ``config.disturbance.seed``).
    start : tuple of float, optional
        True initial pose (default: the first way-point).
    duration : float, optional
        Simulated time [s] (default: the trajectory's duration plus
        ``config.sim.settle_time``).
    name : str, optional
        Controller name for the result (default: the class name).
    arena : Arena, optional
        The scenario's arena (the camera mapping spans it).
    plant : Plant, optional
        The plant to step (default: the model of ``config``, case B's payload with
        ``case="B"``); a Monte-Carlo run passes one with its drawn parameters.
    """
    case, seed, start, n_steps, perturbation = path_run(config, trajectory, case, seed, start,
                                                        duration)
    selector = ReferenceSelector.from_config(trajectory, config)
    controller.reset()
    rec = run_loop(config, start, n_steps, hlc=controller, reference=selector, payload=case == "B",
                   perturbation=perturbation, seed=seed, arena=arena, plant=plant)
    s = rec.series
    return SimulationResult(**s, gains=rec.gains, path=path_vertices(trajectory),
                            controller=name or type(controller).__name__, case=case, seed=seed,
                            goal_tolerance=config.sim.goal_tolerance,
                            path_tolerance=config.sim.path_tolerance)


def simulate_batch(config: Config, trajectory: Any, controller: Any, *, case: str = "A",
                   seed: int | Sequence[int] | None = None,
                   start: tuple[float, float, float] | None = None,
                   duration: float | None = None, arena: Arena | None = None,
                   plant: Plant | None = None) -> LoopRecord:
    """:func:`simulate` for a batch of candidates: ``controller`` made with ``batch=n``
    (``PSOPD.from_config(cfg, gains=G, batch=n)``); returns the raw :class:`LoopRecord`,
    series of shape (n, n_steps) (``t`` of n_steps).

    ``seed``: one seed for every candidate, or n seeds, one per lane (camera noise and
    case C perturbation of lane i those of seed i); ``plant``: as for :func:`run_loop`
    (e.g. ``plant_for(config, case == "B", n).with_params(P)``, one drawn plant per lane).
    """
    n = getattr(controller, "batch", None)
    if n is None:
        raise SimulationError(f"controller: {getattr(controller, 'kind', controller)!r} is not a "
                              "batch; make it with batch=n or call simulate()")
    case, seed, start, n_steps, perturbation = path_run(config, trajectory, case, seed, start,
                                                        duration)
    selector = ReferenceSelector.from_config(trajectory, config, batch=n)
    controller.reset()
    return run_loop(config, start, n_steps, hlc=controller, reference=selector,
                    payload=case == "B", perturbation=perturbation, seed=seed, arena=arena,
                    batch=n, plant=plant)


def simulate_step(config: Config, controller: Any, *, angle: float | None = None,
                  duration: float | None = None, seed: int | None = None,
                  start: tuple[float, float, float] = (1.5, 1.2, 0.0)) -> LoopRecord:
    """Table 7: a step of ``angle`` rad on the orientation loop, the robot turning in place.

    The reference is the start position with heading ``theta_0 + angle`` and
    v_D = omega_D = 0, held for ``duration`` s; the robot starts at rest.  Returns
    the raw :class:`LoopRecord` (its ``series["theta"]`` is unwrapped).  A controller
    made with ``batch=n`` runs its n candidates at once (series (n, n_steps)).
    """
    seed = config.disturbance.seed if seed is None else int(seed)
    angle = config.sim.step_angle if angle is None else float(angle)
    duration = config.sim.step_duration if duration is None else float(duration)
    n_steps = int(round(duration / config.llc.sample_time)) + 1
    target = math.remainder(start[2] + angle, 2.0 * math.pi)
    controller.reset()
    return run_loop(config, start, n_steps, hlc=controller,
                    reference=Reference(start[0], start[1], target, 0.0, 0.0), seed=seed,
                    batch=getattr(controller, "batch", None))
