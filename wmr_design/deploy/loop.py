"""The robot-PC loop: camera -> vision -> plan -> HLC -> serial link, with a run folder.

:func:`deploy` does, in order (paper 2, Fig 5):

1. open the serial link (:class:`~wmr_design.link.client.RobotClient`), check the
   robot answers a PING and load the LLC gains (SET_GAINS, acknowledged);
2. open the camera (:class:`~wmr_design.deploy.camera.CameraSource`), detect the
   scene in the first frame (:func:`wmr_design.vision.detect.detect_scene`), plan
   (:func:`wmr_design.planning.astar.plan_path`) and build the trajectory
   (:func:`wmr_design.planning.trajectory.build_trajectory`); the controllers that
   follow the trajectory themselves (pure pursuit, NMPC) are bound to it now
   (:func:`make_controller`; the controller file or name was checked, and an NMPC's
   solver built, before the port was opened);
3. measure the HLC step and the pose detection and check the timing budget
   (:func:`~wmr_design.deploy.budget.check_budget`; a controller that solves at its
   own rate, NMPC, is timed over 300 solves against its solve period: their median
   wall time and their worst CPU time);
4. create the run folder and run the high-level controller every ``hlc.sample_time``
   on the pose of :class:`~wmr_design.deploy.fusion.PoseFusion` (telemetry odometry
   reset by latency-compensated camera poses); the newest command is sent at
   ``link.command_rate`` (latest-wins) and logged
   (:class:`~wmr_design.deploy.runlog.TelemetryLog`).  The loop's thread runs under
   ``SCHED_FIFO`` at ``deploy.realtime_priority``, and deploy's other Python threads
   (vision, camera grab, link reader, the view's frame thread) one priority below with
   a short interpreter switch interval, because the loop waits for whichever of them
   holds the interpreter lock (:mod:`~wmr_design.deploy.realtime`);
5. stop by the first of :class:`~wmr_design.deploy.stops.StopRules` that holds (its
   module gives the precedence and the exit codes): send STOP, join the threads,
   close the port and the camera, write ``summary.json``
   (:func:`~wmr_design.deploy.summary.run_summary`, written atomically).

The operator view (:mod:`~wmr_design.deploy.operator_view`) runs in its own
process and reads what the loop publishes (one non-blocking pipe write per command
sent, dropped when the view lags; never a lock or a wait) and records annotated
frames; STOP pressed in it sets a byte of shared memory the stop rules read every
sample (kind "operator") and is sent at once through the same client.

SIGINT and SIGTERM (:class:`~wmr_design.deploy.signals.StopSignals`) interrupt the
start-up at once, leaving no run folder; from the run folder's creation on they end
the loop at its next sample, and the shutdown is never cut short: once the run folder
exists, ``summary.json`` is written whatever arrives (also when the loop fails with
an exception, which is then raised again).

The run folder holds ``config.toml`` (the configuration used), ``plan.json``
(detected obstacles, grown obstacles, path), ``trajectory.csv`` (every 10 ms),
``telemetry.csv`` (one row per command sent, flushed every 100 ms), ``frames.mjpg``
with its index ``frames.csv`` (annotated frames at ``view.record_rate``, at most
``view.record_max_mb``; :mod:`wmr_design.view.recording`) and ``summary.json``.
"""

from __future__ import annotations

import collections
import copy
import json
import math
import shutil
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, to_toml_string
from ..link.client import RobotClient
from ..link.protocol import Drive, Telemetry, field_limit
from ..link.transport import LinkError
from ..planning.astar import plan_path
from ..planning.trajectory import build_trajectory
from ..runtime import ReferenceSelector, load_controller, tracking_error
from ..runtime.registry import ControllerNameError, controller_info, high_level_names, name_of
from ..view.feed import LiveFeed, Sample
from ..view.server import parse_address
from ..vision.detect import (AmbiguousRobot, DetectionError, calibration_for, detect_pose,
                             detect_scene, find_robots)
from .budget import TimingBudget, check_budget
from .camera import CameraSource
from .fusion import PoseFusion
from .operator_view import OperatorView, ViewStartError, start_view
from .runlog import TelemetryLog, write_json
from .realtime import RealtimePriority
from .signals import StopSignals
from .stops import EXIT_CODES, STOP_REASONS, Stop, StopRules
from .summary import LoopStats, run_summary

__all__ = ["DeployError", "DeployInputError", "DeployResult", "EXIT_CODES", "deploy",
           "make_controller"]


#: The largest |v_D| [m/s] and |omega_c| [rad/s] a DRIVE frame carries (PROTOCOL.md).
_V_LIMIT, _OMEGA_LIMIT = field_limit(Drive, "v"), field_limit(Drive, "omega")


class DeployError(RuntimeError):
    """Deploy cannot start (robot not visible, no path, a wrong controller file)."""


class DeployInputError(ValueError):
    """An argument of :func:`deploy` is invalid (refused before anything is opened)."""


@dataclass
class DeployResult:
    """How a run ended.

    Attributes
    ----------
    run_dir : Path
    reached_goal : bool
    kind : str
        Key of :data:`EXIT_CODES`.
    reason : str
        One line for the operator.
    summary : dict
        The content of ``summary.json``.
    """

    run_dir: Path
    reached_goal: bool
    kind: str
    reason: str
    summary: dict = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """Process exit code: 0 for the goal (or a requested duration), non-zero otherwise."""
        return EXIT_CODES[self.kind]

    def to_dict(self) -> dict:
        """The summary with the run folder."""
        return {"run_dir": str(self.run_dir), **self.summary}


#: Registry names of the controllers that follow the planned trajectory themselves.
_PATH_CONTROLLERS = ("pure-pursuit", "nmpc")


def _configured_controller(config: Config) -> Any:
    """The registry entry of ``config.deploy.controller``, checked to be high-level."""
    try:
        info = controller_info(config.deploy.controller)
    except ControllerNameError as exc:
        raise DeployError(f"deploy.{exc}") from None
    if not info.high_level:
        raise DeployError(f"deploy.controller: {info.name!r} is not a high-level controller")
    return info


def _controller_before_plan(config: Config, path: str | None) -> Any:
    """What can be built before the port opens: a controller file's controller (read and
    checked), the configured one, or None for pure pursuit from the configuration (it
    needs the path).  An NMPC's solver library is built here (seconds on first use)."""
    if path is None:
        info = _configured_controller(config)
        return None if info.name == "pure-pursuit" else info.cls.from_config(config)
    controller = load_controller(path)
    if not controller_info(name_of(controller)).high_level:
        raise DeployError(f"{path}: holds a low-level controller; --controller needs a "
                          f"high-level one ({', '.join(high_level_names())})")
    return controller


def _bind(config: Config, controller: Any, trajectory: Any, obstacles: Any) -> Any:
    """``controller`` (of :func:`_controller_before_plan`) on the planned trajectory."""
    if controller is None:
        return controller_info("pure-pursuit").cls.from_config(config, trajectory, obstacles)
    if name_of(controller) in _PATH_CONTROLLERS:
        return controller.on_trajectory(trajectory, obstacles)
    return controller


def make_controller(config: Config, path: str | None = None, trajectory: Any = None,
                    obstacles: Any = ()) -> Any:
    """The high-level controller: from a controller file, or ``config.deploy.controller``
    (a registry name, :mod:`wmr_design.runtime.registry`).

    Pure pursuit and NMPC follow the planned trajectory themselves: they are bound to
    ``trajectory`` (pure pursuit to its path, with ``obstacles`` (polygons) for the
    proximity heuristic; NMPC previews it).  Of a controller file only the settings are
    used: a pure-pursuit file's own path and obstacles are replaced.  The other
    controllers ignore ``trajectory``.

    Raises
    ------
    DeployError
        An unknown or low-level controller, or pure pursuit without a ``trajectory``.
    ControllerFileError
        A bad controller file.
    """
    controller = _controller_before_plan(config, path)
    if trajectory is None:
        if controller is None or name_of(controller) == "pure-pursuit":
            raise DeployError("pure-pursuit follows the planned path: give the trajectory")
        return controller
    return _bind(config, controller, trajectory, obstacles)


def _controller_summary(hlc: Any) -> dict[str, Any]:
    """The controller's entry of ``summary.json``: its registry name (its class's name for
    an unregistered one: the summary is written whatever ran); an NMPC's solves and
    failures."""
    try:
        name = name_of(hlc)
    except ControllerNameError:
        name = type(hlc).__name__
    out: dict[str, Any] = {"name": name}
    if hasattr(hlc, "failures"):
        out["solves"], out["failed_solves"] = hlc.solves, hlc.failures
    return out


def _time_calls(fn: Callable[[], Any], n: int) -> tuple[list[float], list[float]]:
    """``n`` calls of ``fn`` timed by the wall clock and by the thread's CPU clock [s]."""
    wall, cpu = [], []
    for _ in range(n):
        c, t = time.thread_time(), time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.thread_time() - c)
    return wall, cpu


def _new_run_dir(root: Path) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for k in range(1000):
        path = root / (stamp if k == 0 else f"{stamp}-{k}")
        try:
            path.mkdir(parents=True)
            return path
        except FileExistsError:
            continue
    raise DeployError(f"cannot create a run folder under {root}")


class _Vision(threading.Thread):
    """Detects the robot's pose in every new frame (newest first).

    Of several robot markers in a frame the one nearest the previous pose is taken and
    the frame counted in ``ambiguous`` (the summary reports it).
    """

    def __init__(self, camera: CameraSource, config: Config, cal: Any,
                 pose: tuple[float, float, float]) -> None:
        super().__init__(name="deploy-vision", daemon=True)
        self.camera, self.config, self.cal = camera, config, cal
        self.latency = config.camera.latency
        self.results: collections.deque = collections.deque()
        self.times: list[float] = []
        self.processed = self.not_found = self.ambiguous = 0
        self.last_seen = time.monotonic()
        self._near = pose
        self._halt = threading.Event()

    def run(self) -> None:
        last = None
        while not self._halt.is_set() and not self.camera.ended:
            got = self.camera.next_frame(last, 0.2)
            if got is None:
                continue
            last, image = got
            t0 = time.perf_counter()
            try:
                poses = find_robots(image, self.config, self.cal, near=self._near)
            except DetectionError:
                self.not_found += 1
                continue
            finally:
                self.processed += 1
                self.times.append(time.perf_counter() - t0)
            self.ambiguous += len(poses) > 1
            self._near = poses[0]
            self.last_seen = last
            self.results.append((last - self.latency, poses[0]))

    def frames(self) -> dict[str, int]:
        """Frame counts for the summary."""
        return {"received": self.camera.frames, "processed": self.processed,
                "robot_not_found": self.not_found, "ambiguous": self.ambiguous}

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5.0)


def deploy(config: Config, goal: tuple[float, float], *, port: str | None = None,
           camera: str | None = None, controller: str | None = None,
           run_root: str | Path | None = None, max_duration: float | None = None,
           view: str | None = None, out: Callable[[str], None] = print,
           restore_signals: bool = True) -> DeployResult:
    """Run the visual-servoing loop on the robot PC until the goal or a stop.

    Parameters
    ----------
    config : Config
    goal : (x, y)
        Destination in the world frame [m].
    port, camera : str, optional
        Override ``config.link.port`` and ``config.deploy.camera``.
    controller : str, optional
        Controller file (``load_controller``); default ``config.deploy.controller``.
    run_root : path, optional
        Default ``config.deploy.run_root``.
    max_duration : float, optional
        Stop after this long (exit code 0, ``reached_goal`` false) [s]; finite and > 0.
    view : str, optional
        ``[HOST:]PORT`` of the operator view (default ``config.view.address``; "" none).
    out : callable
        Where the run folder's path and progress lines are printed.
    restore_signals : bool
        Whether the SIGINT and SIGTERM handlers are restored when the run ends (True), or
        ignored for the rest of the process (False: the command line, whose exit code is
        the summary's whatever arrives after it).

    Raises
    ------
    DeployInputError
        ``max_duration`` or ``goal`` not finite (at once).
    ViewAddressError
        ``view`` is not ``[HOST:]PORT`` (at once).
    LinkError, CameraError, DeployError, BudgetError, ConfigError
        Before the robot moves, when something is missing or impossible.
    KeyboardInterrupt
        SIGINT or SIGTERM during the start-up (no run folder is left).
    """
    if max_duration is not None and not (math.isfinite(max_duration) and max_duration > 0):
        raise DeployInputError(f"max_duration: expected a finite number of seconds > 0, got "
                               f"{max_duration!r}")
    if not all(math.isfinite(v) for v in goal):
        raise DeployInputError(f"goal: expected finite (x, y) [m], got {tuple(goal)!r}")
    dep = config.deploy
    arena = dep.arena
    unbound = _controller_before_plan(config, controller)
    check_budget(config)  # the configuration's own numbers, before touching the robot
    address = config.view.address if view is None else view
    if address:
        parse_address(address)  # a malformed --view is refused before the robot is touched
    with StopSignals("interrupt", restore=restore_signals) as signals:
        client = cam = None
        try:
            client = RobotClient.connect(config.link, port)
            client.ping(timeout=1.0)
            client.set_gains(config.llc)
            cam = CameraSource(camera or dep.camera, timeout=dep.camera_timeout)
            first = cam.next_frame(None, dep.camera_timeout)
            if first is None:
                raise DeployError(f"camera: no frame within deploy.camera_timeout = "
                                  f"{dep.camera_timeout:g} s; check deploy.camera")
            _, image = first
            cal = calibration_for(config, arena)
            try:
                scene = detect_scene(image, config, cal)
            except AmbiguousRobot as exc:
                raise DeployError(f"first frame: {exc}") from None
            except DetectionError as exc:
                raise DeployError(f"the robot is not visible in the first frame ({exc}); check "
                                  "the camera and the marker thresholds ([vision])") from None
            plan = plan_path(scene.obstacles, start=scene.pose[:2], goal=goal, config=config,
                             arena=arena)
            traj = build_trajectory(plan.path, config, initial_heading=scene.pose[2])
            selector = ReferenceSelector.from_config(traj, config)
            hlc = _bind(config, unbound, traj, scene.obstacles)
            probe = copy.deepcopy(hlc)
            ref0 = selector.select(scene.pose, 0.0)
            selector.reset()
            every = getattr(hlc, "every", 1)   # a controller solving at its own rate (NMPC)
            hlc_times, hlc_cpu = _time_calls(lambda: probe.step(scene.pose, ref0), 300 * every)
            vis_times, _ = _time_calls(lambda: detect_pose(image, config, cal, near=scene.pose),
                                       5)
            budget = check_budget(config, hlc_times, vis_times, every, hlc_cpu)
            signals.check()  # a signal whose KeyboardInterrupt Python swallowed
            signals.mode = "record"  # from the run folder on, a signal ends the loop
            run_dir = _new_run_dir(Path(run_root if run_root is not None else dep.run_root))
            try:
                _write_plan(run_dir, config, scene.pose, goal, scene.obstacles, plan, traj)
                op_view = start_view(config, cam, client, cal, run_dir, goal,
                                     float(traj.t[-1]), address)
            except OSError as exc:
                shutil.rmtree(run_dir, ignore_errors=True)
                raise DeployError(f"the operator view cannot listen on {address} ({exc}); "
                                  "give --view another port") from None
            except ViewStartError as exc:
                shutil.rmtree(run_dir, ignore_errors=True)
                raise DeployError(str(exc)) from None
            except BaseException:
                shutil.rmtree(run_dir, ignore_errors=True)
                raise
        except BaseException:
            signals.mode = "record"
            if client is not None:
                client.close()
            if cam is not None:
                cam.close()
            raise
        out(f"run folder: {run_dir}")
        if op_view.url:
            out(f"view: {op_view.url}")
        return _run(config, client, cam, cal, hlc, selector, traj, scene.pose, goal, budget,
                    run_dir, max_duration, signals, op_view)


def _write_plan(run_dir: Path, config: Config, start: tuple[float, float, float],
                goal: tuple[float, float], obstacles: list, plan: Any, traj: Any) -> None:
    """config.toml, plan.json and trajectory.csv (every 10 ms) of a run."""
    (run_dir / "config.toml").write_text(to_toml_string(config), encoding="utf-8")
    (run_dir / "plan.json").write_text(json.dumps({
        "start": list(start), "goal": list(goal), "length": plan.length,
        "duration": float(traj.t[-1]), "path": plan.path.tolist(),
        "obstacles": [np.asarray(o).tolist() for o in obstacles],
        "grown_obstacles": [p.tolist() for p in plan.polygons]}, indent=1), encoding="utf-8")
    step = max(1, int(round(0.01 / traj.dt)))
    np.savetxt(run_dir / "trajectory.csv",
               np.column_stack([traj.t, traj.x, traj.y, traj.theta, traj.v, traj.omega])[::step],
               delimiter=",", header="t,x,y,theta,v,omega", comments="", fmt="%.6g")


def _command(cmd: Any) -> tuple[float, float]:
    """The command to send: (v, omega) clamped to the DRIVE fields; a non-finite one is an
    error (NaN would pass a clamp)."""
    if not (math.isfinite(cmd.v) and math.isfinite(cmd.omega)):
        raise DeployError(f"the controller gave a non-finite command (v = {cmd.v}, "
                          f"omega = {cmd.omega}); the robot is stopped")
    return (max(-_V_LIMIT, min(_V_LIMIT, cmd.v)),
            max(-_OMEGA_LIMIT, min(_OMEGA_LIMIT, cmd.omega)))


def _send_stop(client: RobotClient, stop: Stop) -> Stop:
    """Send STOP for ``stop``; a link that fails now makes the run's end a link failure."""
    try:
        client.stop(STOP_REASONS[stop.kind])
        return stop
    except LinkError as exc:
        if stop.kind in ("link", "error"):
            return stop
        return Stop("link", f"{stop.reason}; then STOP could not be sent: serial link failed: "
                            f"{exc}")


def _helper_threads(*owners: Any) -> list[threading.Thread]:
    """The Python threads of deploy's process besides the loop (each owner's ``thread``, or
    the owner itself when it is a thread): they share the interpreter lock with the loop,
    so :class:`~wmr_design.deploy.realtime.RealtimePriority` schedules them too."""
    threads = []
    for owner in owners:
        t = owner if isinstance(owner, threading.Thread) else getattr(owner, "thread", None)
        if isinstance(t, threading.Thread):
            threads.append(t)
    return threads


def _run(config: Config, client: RobotClient, cam: CameraSource, cal: Any, hlc: Any,
         selector: Any, traj: Any, start: tuple[float, float, float], goal: tuple[float, float],
         budget: TimingBudget, run_dir: Path, max_duration: float | None,
         signals: StopSignals, op_view: OperatorView | None = None) -> DeployResult:
    """The control loop proper and its shutdown (see the module docstring); without
    ``op_view`` nothing is served or recorded."""
    if op_view is None:
        op_view = OperatorView(LiveFeed())
    period = config.hlc.sample_time
    cmd_every = max(1, int(round(1.0 / (config.link.command_rate * period))))
    fusion = PoseFusion(config, start)
    inbox: collections.deque[tuple[float, Telemetry]] = collections.deque()
    client.on_telemetry = lambda t, m: inbox.append((t, m))
    vision = _Vision(cam, config, cal, start)
    rules = StopRules(config, goal, float(traj.t[-1]), max_duration, camera=cam.source)
    stats = LoopStats()
    log = TelemetryLog(run_dir / "telemetry.csv")
    failure: BaseException | None = None
    stop: Stop | None = None
    feed = op_view.feed
    t_traj = traj.t
    hlc.reset()
    vision.start()
    # after the threads above are started: they are the helpers, one priority below
    realtime = RealtimePriority(config.deploy.realtime_priority,
                                helpers=_helper_threads(vision, cam, client, feed))
    realtime.__enter__()
    t_start = time.monotonic()
    k = 0
    feed.state = "running"
    try:
        while True:
            now = time.monotonic()
            t = now - t_start
            stats.wake_times.append(now)
            while inbox:
                fusion.add_telemetry(*inbox.popleft())
            while vision.results:
                fusion.add_camera(*vision.results.popleft())
            pose = fusion.pose
            ref = selector.select(pose, t)
            stop = rules.check(now=now, t=t, link_error=client.error,
                               signal_reason=signals.reason,
                               operator_stop=feed.stop_requested.is_set(), camera_ended=cam.ended,
                               telemetry_time=fusion.telemetry_time, last_seen=vision.last_seen,
                               at_end=selector.index >= len(selector) - 1, pose=pose)
            if stop is not None:
                break
            t0 = time.perf_counter()
            cmd = hlc.step(pose, ref)
            stats.step_times.append(time.perf_counter() - t0)
            if k % cmd_every == 0:
                v, w = _command(cmd)
                try:
                    sent = client.drive(v, w)  # None: waiting for the ACK of an ARM
                except LinkError as exc:
                    stop = Stop("link", f"serial link failed: {exc}")
                    break
                if sent is not None:
                    e = tracking_error(pose, ref)
                    stats.errors.append(e)
                    log.write(now, t, pose, ref, e, (v, w), fusion.telemetry, cam.frames)
                    feed.publish(Sample(t, pose, ref, e, (v, w), fusion.telemetry,
                                        float(t_traj[-1] - t_traj[selector.index]), now))
            k += 1
            delay = t_start + k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -10 * period:  # far behind: do not run a burst of stale steps
                stats.overruns += 1
                k = int((time.monotonic() - t_start) / period)
    except BaseException as exc:  # a bug or a failure: the run still gets its summary
        failure = exc
        stop = Stop("error", f"{type(exc).__name__}: {exc}")
    finally:
        realtime.__exit__()
        log.close()
        vision.stop()
        assert stop is not None  # every way out of the loop sets it
        stop = _send_stop(client, stop)
        feed.state = f"ended: {stop.reason}"
        view_info = op_view.close()
        summary = run_summary(stop, stats, duration=time.monotonic() - t_start, goal=goal,
                              pose=fusion.pose, frames=vision.frames(),
                              vision_times=vision.times, link=client.counters.to_dict(),
                              faults=[m.to_dict() for _, m in client.faults],
                              budget=budget.to_dict(), view=view_info,
                              controller=_controller_summary(hlc),
                              realtime=realtime.summary())
        client.close(stop=False)
        cam.close()
        write_json(run_dir / "summary.json", summary)
    if failure is not None:
        raise failure
    return DeployResult(run_dir=run_dir, reached_goal=stop.kind == "goal", kind=stop.kind,
                        reason=stop.reason, summary=summary)
