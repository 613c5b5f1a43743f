"""wmr-design deploy: clear errors, timing budget, and runs against the virtual robot."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest

from virtual_support import read_line, start_virtual_robot, stop
from wmr_design.config import Config, default_scenario
from wmr_design.deploy.budget import BudgetError, check_budget
from import_check import loaded_after

ROBOT_TOML = Path(__file__).resolve().parents[1] / "hardware" / "robot.toml"


def cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wmr_design.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_robot_toml_example_is_valid():
    out = cli("config", "--config", str(ROBOT_TOML))
    assert out.returncode == 0, out.stderr


def test_malformed_robot_toml_is_one_line_error(tmp_path):
    bad = tmp_path / "robot.toml"
    bad.write_text("[link]\nbaudrate = 'fast'\n")
    out = cli("deploy", "--config", str(bad), "--goal", "1,1")
    assert out.returncode == 2
    assert "link.baudrate" in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_missing_port_is_one_line_error(tmp_path):
    out = cli("deploy", "--config", str(ROBOT_TOML), "--port", "/dev/no-such-port",
              "--goal", "1,1", "--runs", str(tmp_path))
    assert out.returncode == 1
    assert "/dev/no-such-port" in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_camera_without_frames_is_one_line_error(tmp_path):
    proc, path, _ = start_virtual_robot("--no-camera", "--duration", "60")
    try:
        empty = tmp_path / "empty.avi"
        empty.write_bytes(b"")
        out = cli("deploy", "--config", str(ROBOT_TOML), "--port", path, "--camera", str(empty),
                  "--goal", "1,1", "--runs", str(tmp_path))
    finally:
        stop(proc)
    assert out.returncode == 1, out.stderr
    assert "camera" in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_robot_that_does_not_answer_is_one_line_error(tmp_path):
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        out = cli("deploy", "--config", str(ROBOT_TOML), "--port", os.ttyname(slave),
                  "--goal", "1,1", "--runs", str(tmp_path))
    finally:
        os.close(master)
        os.close(slave)
    assert out.returncode == 1
    assert "no answer from the robot" in out.stderr and "Traceback" not in out.stderr


def _cfg(**changes) -> Config:
    cfg = Config()
    for section, values in changes.items():
        cfg = dataclasses.replace(cfg, **{section: dataclasses.replace(getattr(cfg, section),
                                                                       **values)})
    return cfg


FAST = [1e-5] * 10


@pytest.mark.parametrize("changes,match", [
    ({"link": {"baudrate": 9600}}, "DRIVE at 100/s needs 146 % of 9600 baud"),    # 14*10*100/9600
    ({"link": {"baudrate": 38400}}, "TELEMETRY at 100/s needs 83 % of 38400"),    # 32*10*100/38400
    ({"link": {"command_rate": 2000.0, "watchdog": 0.25}}, "exceeds the HLC rate 1000/s"),
    ({"link": {"command_rate": 10.0, "watchdog": 0.25}}, "shorter than 3 command periods"),
    ({"deploy": {"lost_marker_timeout": 0.05}}, "shorter than 3 camera frames"),
])
def test_budget_refuses_impossible_configurations_with_numbers(changes, match):
    with pytest.raises(BudgetError, match=match):
        check_budget(_cfg(**changes), FAST, FAST)


def test_impossible_configuration_is_refused_before_opening_the_port(tmp_path):
    slow = tmp_path / "robot.toml"
    slow.write_text(ROBOT_TOML.read_text().replace("baudrate = 115200", "baudrate = 9600"))
    out = cli("deploy", "--config", str(slow), "--port", "/dev/no-such-port", "--goal", "1,1")
    assert out.returncode == 2
    assert out.stderr.strip() == ("wmr-design deploy: error: DRIVE at 100/s needs 146 % of 9600 "
                                  "baud (limit 80 %); lower the rate or raise link.baudrate")


def test_budget_measures_hlc_and_vision_against_their_periods():
    b = check_budget(Config(), FAST, FAST)
    assert b.command_share == pytest.approx(14 * 10 * 100 / 115200)
    with pytest.raises(BudgetError, match=r"HLC step takes 0\.600 ms"):
        check_budget(Config(), [6e-4] * 5, FAST)  # 60 % of 1 ms > hlc_budget_share 50 %
    with pytest.raises(BudgetError, match=r"pose detection takes 40\.0 ms"):
        check_budget(Config(), FAST, [0.04] * 5)  # longer than a 33 ms frame
    assert b.to_dict()["hlc_period"] == 1e-3


def test_budget_checks_a_slower_solve_against_its_own_period():
    # a controller that solves every 40 steps (NMPC at 40 ms): 1 step in 40 is a solve
    holds = [2e-6] * 39
    ok = check_budget(Config(), (holds + [1.5e-2]) * 5, FAST, solve_every=40)
    assert ok.solve_period == pytest.approx(0.04) and ok.solve_median == pytest.approx(1.5e-2)
    assert ok.hlc_step_median == pytest.approx(2e-6)
    with pytest.raises(BudgetError, match=r"solve takes 25\.000 ms \(median\)"):
        check_budget(Config(), (holds + [2.5e-2]) * 5, FAST, solve_every=40)   # > 50 % of 40 ms
    with pytest.raises(BudgetError, match=r"45\.000 ms \(worst\)"):
        check_budget(Config(), (holds + [1e-2]) * 4 + holds + [4.5e-2], FAST, solve_every=40)


def test_deploy_imports_nothing_heavy():
    # cv2 is allowed: deploy runs the vision pipeline
    assert loaded_after("import wmr_design.deploy.loop, wmr_design.cli.deploy",
                        ("casadi", "control", "scipy", "matplotlib")) == []


def _deploy_against_virtual_robot(tmp_path, *extra: str, timeout: float) -> tuple:
    log = tmp_path / "truth.csv"
    proc, path, url = start_virtual_robot("--log", str(log), "--duration", str(timeout + 30))
    try:
        deploy, run_dir = _start_deploy(tmp_path, path, url, *extra)
        try:
            rc = deploy.wait(timeout)
        finally:
            if deploy.poll() is None:
                deploy.kill()
                deploy.wait(10)
    finally:
        stop(proc)
    summary = json.loads((run_dir / "summary.json").read_text())
    truth = np.genfromtxt(log, delimiter=",", names=True)
    return rc, run_dir, summary, truth


def test_realtime_priority_zero_keeps_the_normal_scheduler(tmp_path):
    text = ROBOT_TOML.read_text()
    assert "\nrealtime_priority = 10 " in text
    robot = tmp_path / "robot.toml"
    robot.write_text(text.replace("\nrealtime_priority = 10 ", "\nrealtime_priority = 0 "))
    rc, _, summary, _ = _deploy_against_virtual_robot(tmp_path, "--duration", "3", "--config",
                                                      str(robot), timeout=90.0)
    assert rc == 0, summary["reason"]
    realtime = summary["timing"]["realtime"]
    assert {k: realtime[k] for k in ("priority", "granted", "problem", "helpers")} == {
        "priority": 0, "granted": False, "problem": "", "helpers": []}


def test_short_deploy_run_drives_the_virtual_robot(tmp_path):
    rc, run_dir, summary, truth = _deploy_against_virtual_robot(tmp_path, "--duration", "6",
                                                                timeout=90.0)
    assert rc == 0 and summary["reason"].startswith("stopped after the requested 6 s")
    assert summary["exit_code"] == 0 and summary["duration"] >= 6.0
    from deploy_realtime_test import _can_fifo

    realtime = summary["timing"]["realtime"]  # robot.toml asks for SCHED_FIFO at 10
    assert realtime["priority"] == 10 and realtime["granted"] == _can_fifo()
    assert (realtime["problem"] == "") == realtime["granted"]
    if realtime["granted"]:  # and 9 for the threads that share the interpreter lock with it
        assert realtime["helper_priority"] == 9
        assert {"deploy-vision", "camera-grab", "robot-link-reader"} <= set(realtime["helpers"])
    for name in ("config.toml", "plan.json", "trajectory.csv", "telemetry.csv"):
        assert (run_dir / name).stat().st_size > 0
    rows = np.genfromtxt(run_dir / "telemetry.csv", delimiter=",", names=True)
    link = summary["link"]
    # every command sent is logged (the first ones ARM the MCU, then DRIVE): all frames sent
    # but the PING, the SET_GAINS (and its retries) and the STOP
    assert len(rows) == link["sent"] - 3 - link["retries"]
    assert np.all(np.diff(rows["t"]) > 0) and rows["t"][-1] <= summary["duration"]
    # telemetry flowed: the MCU's clock advances through the log, and frames came back
    assert np.all(np.diff(rows["mcu_time"]) >= 0) and rows["mcu_time"][-1] > rows["mcu_time"][0]
    # at most one bad frame: the tail of a frame the robot was sending when the port opened
    assert link["received"] > 0 and link["bad"] <= 1
    frames = summary["frames"]
    assert frames["processed"] > 0 and frames["robot_not_found"] == 0 and frames["ambiguous"] == 0
    start = default_scenario().start
    moved = np.hypot(truth["x"] - start.x, truth["y"] - start.y).max()
    turned = np.ptp(truth["theta"])
    assert moved > 0.005 or turned > 0.1         # the robot moved (it first turns in place)
    budget = summary["timing"]["budget"]          # the figures the start-up checked
    assert budget["hlc_period"] == Config().hlc.sample_time
    assert all(math.isfinite(budget[k]) and budget[k] > 0 for k in ("hlc_step_median",
                                                                    "vision_median"))


def _clearance(truth, scenario) -> float:
    from shapely.geometry import Point, Polygon

    polys = [Polygon(o.points) for o in scenario.obstacles]
    return min(min(p.distance(Point(x, y)) for p in polys)
               for x, y in zip(truth["x"][::10], truth["y"][::10]))


@pytest.mark.slow
def test_deploy_reaches_the_goal_of_the_default_scenario(tmp_path):
    """End to end: virtual robot over the pty and the MJPEG camera, the whole default path.

    The robot file is hardware/robot.toml as shipped.
    """
    rc, run_dir, summary, truth = _deploy_against_virtual_robot(tmp_path, timeout=150.0)
    scenario = default_scenario()
    assert rc == 0, summary["reason"]
    assert summary["reached_goal"]
    gx, gy = scenario.goal.x, scenario.goal.y
    assert math.hypot(truth["x"][-1] - gx, truth["y"][-1] - gy) < 0.1
    # the robot's disc never touches an obstacle
    assert _clearance(truth, scenario) > Config().geometry.robot_radius
    assert summary["link"]["bad"] <= 1, summary["link"]  # a partial frame at the port's opening
    assert summary["errors"]["e_x"]["ame"] < 0.05, summary


def _start_deploy(tmp_path, port: str, camera: str, *extra: str) -> tuple[subprocess.Popen, Path]:
    proc = subprocess.Popen([sys.executable, "-m", "wmr_design.cli", "deploy", "--config",
                             str(ROBOT_TOML), "--port", port, "--camera", camera,
                             "--goal", "2.7,2.1", "--runs", str(tmp_path / "runs"), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        line = read_line(proc, 60.0)
    except BaseException:
        proc.kill()
        proc.wait(10)
        raise
    assert line.startswith("run folder: "), line
    return proc, Path(line.split(": ", 1)[1])


def _finish(proc: subprocess.Popen, timeout: float = 30.0) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate(timeout=10)
        raise
    return proc.returncode, err.decode()


def test_ctrl_c_stops_the_robot_and_writes_the_summary(tmp_path):
    import signal

    vr, port, url = start_virtual_robot("--duration", "60")
    try:
        proc, run_dir = _start_deploy(tmp_path, port, url)
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        rc, err = _finish(proc)
        # the robot got STOP: its telemetry says so
        from wmr_design.link import protocol as P
        from wmr_design.link.client import RobotClient
        from wmr_design.link.transport import SerialTransport

        with RobotClient(SerialTransport(port)) as c:
            tel = c.wait_telemetry(2.0)
            c.close(stop=False)
    finally:
        stop(vr)
    assert rc == 130
    assert err.strip().splitlines() == ["wmr-design deploy: interrupted by the operator (Ctrl-C)"]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["reached_goal"] is False and summary["exit_code"] == 130
    assert tel.status & P.Status.STOPPED and tel.pwm_l == tel.pwm_r == 0


def test_lost_marker_stops_with_its_reason(tmp_path):
    from wmr_design.virtual.camera import MjpegServer
    from wmr_design.vision.render import SceneRenderer

    scenario = default_scenario()
    renderer = SceneRenderer(scenario, Config())
    start = (scenario.start.x, scenario.start.y, scenario.start.theta)
    with_robot, without = renderer.render(start), renderer.render(None)
    running = threading.Event()   # the robot leaves the view once the loop runs
    camera = MjpegServer(lambda: without if running.is_set() else with_robot, 30.0)
    vr, port, _ = start_virtual_robot("--no-camera", "--duration", "60")
    try:
        proc, run_dir = _start_deploy(tmp_path, port, camera.url)
        running.set()
        rc, err = _finish(proc)
    finally:
        stop(vr)
        camera.close()
    assert rc == 3, err
    assert "robot marker lost for more than 1 s" in err and "Traceback" not in err
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["exit_code"] == 3 and summary["frames"]["robot_not_found"] > 0


def test_robot_going_away_is_a_link_failure(tmp_path):
    vr, port, url = start_virtual_robot("--duration", "60")
    try:
        proc, run_dir = _start_deploy(tmp_path, port, url)
        time.sleep(1.5)
    finally:
        stop(vr)  # the robot (and its camera) go away mid-run
    rc, err = _finish(proc)
    # the camera (served by the virtual robot) may end first: the link's failure still wins
    assert rc == 4, err
    assert "serial link failed" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["exit_code"] == 4 and summary["reason"].startswith("serial link failed")


@pytest.mark.slow
def test_robot_going_away_is_a_link_failure_every_time(tmp_path):
    for k in range(8):
        test_robot_going_away_is_a_link_failure(tmp_path / str(k))


def test_sigkill_of_deploy_stops_the_wheels(tmp_path):
    """The host killed mid-run: the MCU's watchdog stops the motors (measured)."""
    import signal

    from wmr_design.link import protocol as P
    from wmr_design.link.client import RobotClient
    from wmr_design.link.transport import SerialTransport

    vr, port, url = start_virtual_robot("--duration", "60")
    try:
        proc, _ = _start_deploy(tmp_path, port, url)
        time.sleep(2.0)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        tels: list = []
        with RobotClient(SerialTransport(port), on_telemetry=lambda t, m: tels.append((t, m))) as c:
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline and not (
                    c.faults and tels and tels[-1][1].n_l == tels[-1][1].n_r == 0):
                time.sleep(0.05)
            faults = [f for _, f in c.faults if f.code == P.FaultCode.WATCHDOG]
            c.close(stop=False)
    finally:
        stop(vr)
    wd = Config().link.watchdog
    assert len(faults) == 1
    # on the MCU's own clock: the watchdog trips within a sample of link.watchdog after the
    # last DRIVE, the motors go unpowered and the wheels come to rest within 0.1 s of it
    assert wd <= faults[0].detail * 1e-3 <= wd + 0.005
    after = [m for _, m in tels if m.mcu_time > faults[0].mcu_time]
    assert after and all(m.status & P.Status.WATCHDOG and m.pwm_l == m.pwm_r == 0 for m in after)
    rest = next(m for m in after if m.n_l == m.n_r == 0)
    assert (rest.mcu_time - faults[0].mcu_time) * 1e-6 <= 0.1


def _robot_status(port: str):
    """The virtual robot's newest telemetry, read over its serial port."""
    from wmr_design.link.client import RobotClient
    from wmr_design.link.transport import SerialTransport

    with RobotClient(SerialTransport(port)) as c:
        tel = c.wait_telemetry(2.0)
        c.close(stop=False)
    return tel


def test_a_second_signal_during_the_shutdown_still_writes_the_summary(tmp_path):
    """Two Ctrl-Cs 10-60 ms apart aborted deploy (SIGABRT) without summary.json."""
    import signal

    from wmr_design.link import protocol as P

    vr, port, url = start_virtual_robot("--duration", "60")
    try:
        proc, run_dir = _start_deploy(tmp_path, port, url)
        time.sleep(2.0)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.02)
        proc.send_signal(signal.SIGINT)
        rc, err = _finish(proc)
        tel = _robot_status(port)
    finally:
        stop(vr)
    assert rc == 130, err
    assert err.strip().splitlines() == ["wmr-design deploy: interrupted by the operator (Ctrl-C)"]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["exit_code"] == 130 and summary["reason"].startswith("interrupted")
    assert sorted(p.name for p in run_dir.iterdir()) == [
        "config.toml", "frames.csv", "frames.mjpg", "plan.json", "summary.json", "telemetry.csv",
        "trajectory.csv"]
    assert tel.status & P.Status.STOPPED and tel.pwm_l == tel.pwm_r == 0


def test_an_interrupt_during_the_start_up_leaves_no_run_folder(tmp_path):
    """SIGTERM while deploy waits for the robot's PONG: exit 130 at once, nothing written."""
    import select
    import signal

    master, slave = os.openpty()
    tty.setraw(slave)
    runs = tmp_path / "runs"
    try:
        proc = subprocess.Popen([sys.executable, "-m", "wmr_design.cli", "deploy", "--config",
                                 str(ROBOT_TOML), "--port", os.ttyname(slave), "--goal", "1,1",
                                 "--runs", str(runs)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
        got = b""
        while b"\x00" not in got[1:]:      # the PING frame has arrived: deploy waits for PONG
            ready, _, _ = select.select([master], [], [], 60.0)
            assert ready, "deploy never sent its PING"
            got += os.read(master, 256)
        proc.send_signal(signal.SIGTERM)
        rc, err = _finish(proc)
    finally:
        os.close(master)
        os.close(slave)
    assert rc == 130, err
    assert err.strip() == "wmr-design deploy: interrupted"
    assert not runs.exists() or not any(runs.iterdir())


@pytest.fixture(scope="module")
def shared_robot():
    vr, port, url = start_virtual_robot("--duration", "900")
    yield port, url
    stop(vr)


def _signals_against_deploy(tmp_path, port: str, url: str, schedule) -> None:
    """Deploy with SIGINT/SIGTERM at the scheduled delays after its start: summary.json
    exists whenever the run folder does, and the robot ends stopped."""
    from wmr_design.link import protocol as P

    runs = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-m", "wmr_design.cli", "deploy", "--config",
                             str(ROBOT_TOML), "--port", port, "--camera", url, "--goal", "2.7,2.1",
                             "--runs", str(runs)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    t0 = time.monotonic()
    for delay, sig in sorted(schedule):
        time.sleep(max(0.0, t0 + delay - time.monotonic()))
        if proc.poll() is None:
            proc.send_signal(sig)
    try:
        proc.wait(60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    err = proc.stderr.read().decode()
    assert proc.returncode != -6 and "FATAL" not in err and "terminate called" not in err, err
    folders = [p for p in runs.iterdir()] if runs.exists() else []
    for folder in folders:
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["exit_code"] == proc.returncode == 130, (summary, err)
    tel = _robot_status(port)
    assert tel.pwm_l == tel.pwm_r == 0 and not tel.status & P.Status.DRIVING
    if folders:
        assert tel.status & P.Status.STOPPED


def _schedules():
    import signal

    from hypothesis import strategies as st

    return st.lists(st.tuples(st.floats(0.0, 4.0), st.sampled_from([signal.SIGINT,
                                                                      signal.SIGTERM])),
                    min_size=1, max_size=3)


def test_random_signals_during_start_up_and_shutdown(shared_robot, tmp_path_factory):
    from hypothesis import HealthCheck, given, settings

    @settings(max_examples=3, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(schedule=_schedules())
    def check(schedule):
        _signals_against_deploy(tmp_path_factory.mktemp("sig"), *shared_robot, schedule)

    check()


@pytest.mark.slow
def test_many_random_signals_during_start_up_and_shutdown(shared_robot, tmp_path_factory):
    from hypothesis import HealthCheck, given, settings

    @settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(schedule=_schedules())
    def check(schedule):
        _signals_against_deploy(tmp_path_factory.mktemp("sig"), *shared_robot, schedule)

    check()
