"""Helpers for tests that run the virtual robot or deploy in subprocesses (never hang)."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time


def read_line(proc: subprocess.Popen, timeout: float) -> str:
    """One line of ``proc``'s stdout (binary pipe), or raise TimeoutError after ``timeout`` s."""
    buf = b""
    deadline = time.monotonic() + timeout
    fd = proc.stdout.fileno()
    while not buf.endswith(b"\n"):
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError(f"no line from the subprocess within {timeout} s (got {buf!r})")
        ready, _, _ = select.select([fd], [], [], left)
        if ready:
            b = os.read(fd, 1)
            if not b:
                raise EOFError(f"subprocess exited (rc={proc.poll()}) after {buf!r}: "
                               f"{proc.stderr.read().decode() if proc.stderr else ''}")
            buf += b
    return buf.decode().rstrip("\n")


def start_virtual_robot(*args: str, timeout: float = 60.0) -> tuple[subprocess.Popen, str, str]:
    """Start ``wmr-design virtual-robot ARGS``; return (process, serial path, camera URL)."""
    proc = subprocess.Popen([sys.executable, "-m", "wmr_design.cli", "virtual-robot", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        serial_line = read_line(proc, timeout)
        camera_line = read_line(proc, timeout)
    except BaseException:
        stop(proc)
        raise
    assert serial_line.startswith("serial: ") and camera_line.startswith("camera: ")
    return proc, serial_line.split(": ", 1)[1], camera_line.split(": ", 1)[1]


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> int:
    """Terminate ``proc`` (SIGTERM, then SIGKILL) and return its exit code."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout)
    return proc.returncode
