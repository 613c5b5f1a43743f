"""The channel between deploy's control loop and its view process: two pipes and a shared file.

Deploy serves its operator view from another process
(:mod:`~wmr_design.view.process`), so that encoding JPEGs, drawing overlays and
answering HTTP clients never hold the interpreter lock of the process that runs
the 1 ms control loop.  This module is both ends of what joins them:

- the **down pipe** (deploy -> view) carries messages of at most :data:`MAX_MESSAGE`
  bytes.  A pipe write of at most ``PIPE_BUF`` (>= 512) bytes is atomic: written
  whole or not at all, so writers never interleave and the view never reads half
  a message.  Deploy writes it non-blocking: when the pipe is full (a view that
  stopped reading) the message is dropped and counted
  (:attr:`LoopEnd.dropped`); when the view is gone the channel is marked broken
  and nothing more is written.  The loop writes one :class:`~.feed.Sample` per
  command sent (``P``) and the run state (``R``); deploy's frame thread answers
  frame requests (``F``, ``N``); the end is ``C``.
- the **up pipe** (view -> deploy) carries ``H`` (the view is serving), ``F`` +
  number (a frame request), ``S`` (the operator's STOP) and, at the end, ``I``
  + JSON (what the view recorded).  Only deploy's frame thread reads it.
- the **shared file** (``memfd``, in memory): its first page holds the STOP flag,
  byte 0, set by the view and read by the loop from its own mapping once per
  sample, an ordinary memory read: no system call and no lock; after that page,
  the pixels of the camera frame last handed over, written by the frame thread
  (``pwrite``, which releases the interpreter lock) and read by the view
  (``pread``).  At most one frame request is answered at a time and the view
  reads only the pixels of the answer to its newest request, so a frame is never
  read while it is written.

On the loop's side nothing waits: a sample is one non-blocking ``write`` of
:data:`SAMPLE_BYTES` bytes, the STOP flag one byte of memory.  If the view
process crashes, the loop goes on and its own STOP paths are untouched; if it
hangs, the down pipe fills and the samples are dropped.
"""

from __future__ import annotations

import contextlib
import json
import math
import mmap
import os
import struct
import tempfile
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..link.protocol import Telemetry
from .feed import Sample

__all__ = ["FRAME_OFFSET", "LoopEnd", "MAX_MESSAGE", "RESEND", "SAMPLE_BYTES", "ViewEnd",
           "pack_sample", "shared_file", "unpack_sample"]

#: The largest message on the down pipe [bytes]: POSIX's smallest PIPE_BUF, so every
#: write is atomic.
MAX_MESSAGE = 512
#: Where the frame's pixels start in the shared file (the first page holds the STOP flag).
FRAME_OFFSET = mmap.PAGESIZE

_HEAD = struct.Struct("<cH")  # kind, payload length
_TEL_FIELDS = tuple(name for name, *_ in Telemetry.FIELDS)
_COUNTERS = ("sent", "received", "bad", "missing")
# t, pose (3), reference (5), errors (3), command (2), time to goal, clock, has telemetry
# (_FIXED doubles), then the telemetry's fields and the link counters
_FIXED = 17
_SAMPLE = struct.Struct("<" + "d" * (_FIXED + len(_TEL_FIELDS) + len(_COUNTERS)))
_FRAME = struct.Struct("<IdIII")  # request number, camera time, height, width, channels
_NUMBER = struct.Struct("<I")
#: Bytes of one sample message on the down pipe.
SAMPLE_BYTES = _HEAD.size + _SAMPLE.size
#: An unanswered frame request is asked again after this long [s] (its answer was lost).
RESEND = 2.0
_STATE_CHARS = 400  # a run state longer than this is cut (the message must stay atomic)


def shared_file() -> int:
    """A new file descriptor of an anonymous in-memory file, one page long (STOP flag 0)."""
    if hasattr(os, "memfd_create"):
        fd = os.memfd_create("wmr-view")
    else:  # another POSIX system: an unlinked temporary file
        handle = tempfile.TemporaryFile()
        fd = os.dup(handle.fileno())
        handle.close()
    os.ftruncate(fd, FRAME_OFFSET)
    return fd


def pack_sample(sample: Sample, counters: dict[str, int]) -> bytes:
    """The down pipe's ``P`` message of a sample and the link counters."""
    tel = sample.telemetry
    values = (sample.t, *sample.pose[:3], *sample.reference[:5], *sample.errors[:3],
              *sample.command[:2],
              sample.time_to_goal, sample.clock, 0.0 if tel is None else 1.0,
              *(0.0 if tel is None else getattr(tel, name) for name in _TEL_FIELDS),
              *(counters.get(name, 0) for name in _COUNTERS))
    return _HEAD.pack(b"P", _SAMPLE.size) + _SAMPLE.pack(*values)


def unpack_sample(payload: bytes) -> tuple[Sample, dict[str, int]]:
    """The sample and link counters of a ``P`` message's payload."""
    v = _SAMPLE.unpack(payload)
    end = _FIXED + len(_TEL_FIELDS)
    tel = None
    if v[_FIXED - 1]:
        fields: dict[str, Any] = {name: (float(x) if name in ("n_l", "n_r") else int(x))
                                  for name, x in zip(_TEL_FIELDS, v[_FIXED:end])}
        tel = Telemetry(**fields)
    sample = Sample(t=v[0], pose=v[1:4], reference=v[4:9], errors=v[9:12], command=v[12:14],
                    telemetry=tel, time_to_goal=v[14], clock=v[15])
    return sample, {name: int(x) for name, x in zip(_COUNTERS, v[end:])}


def _message(kind: bytes, payload: bytes = b"") -> bytes:
    return _HEAD.pack(kind, len(payload)) + payload


class _SharedFlag:
    """``is_set()`` of the STOP byte in a mapping of the shared file (one memory read)."""

    def __init__(self, page: mmap.mmap) -> None:
        self._page = page

    def is_set(self) -> bool:
        return self._page[0] != 0


class LoopEnd:
    """Deploy's end: the loop's feed, and the thread that hands frames over and relays STOP.

    It has the interface of :class:`~wmr_design.view.feed.LiveFeed` that the loop uses
    (:meth:`publish`, :attr:`state`, :attr:`stop_requested`).

    Parameters
    ----------
    down : int
        Write end of the down pipe (made non-blocking here).
    up : int
        Read end of the up pipe.
    shared : int
        The shared file (:func:`shared_file`).
    counters : callable
        ``counters() -> dict`` of the link counters, sent with each sample.

    Attributes
    ----------
    stop_requested
        ``is_set()`` is True once the view asked for STOP.
    dropped : int
        Messages dropped because the down pipe was full.
    broken : bool
        The view process is gone (a write found no reader).
    ready, reported : threading.Event
        Set when the view said it serves (``H``) and when its final report came (``I``).
    report : dict
        That final report.
    errors : list of str
        What went wrong on this end (a STOP that could not be sent, a camera error).
    """

    def __init__(self, down: int, up: int, shared: int,
                 counters: Callable[[], dict[str, int]]) -> None:
        os.set_blocking(down, False)
        self._down, self._up, self._shared = down, up, shared
        self._page = mmap.mmap(shared, FRAME_OFFSET, mmap.MAP_SHARED, mmap.PROT_READ)
        self._counters = counters
        self.stop_requested = _SharedFlag(self._page)
        self.dropped = 0
        self.broken = False
        self.ready = threading.Event()
        self.reported = threading.Event()
        self.report: dict[str, Any] = {}
        self.errors: list[str] = []
        self._state = "starting"
        self._halt = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ the loop's side

    def _send(self, message: bytes) -> bool:
        if self.broken:
            return False
        try:
            os.write(self._down, message)  # <= MAX_MESSAGE bytes: whole or not at all
            return True
        except BlockingIOError:
            self.dropped += 1
        except OSError:  # BrokenPipeError: the view process is gone
            self.broken = True
        return False

    def publish(self, sample: Sample) -> None:
        """Send the loop's newest sample (never blocks; dropped when the view lags)."""
        self._send(pack_sample(sample, self._counters()))

    @property
    def thread(self) -> threading.Thread | None:
        """The frame thread, once started (deploy schedules it with the loop's helpers)."""
        return self._thread

    @property
    def state(self) -> str:
        """The run state: "starting", "running", then "ended: <reason>"."""
        return self._state

    @state.setter
    def state(self, value: str) -> None:
        self._state = value
        self._send(_message(b"R", value[:_STATE_CHARS].encode()))

    # ------------------------------------------------------------------ the frame thread

    def start(self, camera: Any, send_stop: Callable[[], object]) -> LoopEnd:
        """Start the thread that answers the view's frame requests and relays its STOP.

        Parameters
        ----------
        camera : object
            ``next_frame(after, timeout) -> (time, image) | None``, as
            :class:`~wmr_design.deploy.camera.CameraSource`.
        send_stop : callable
            Sends STOP to the robot at once (called once, on the view's ``S``).
        """
        self._thread = threading.Thread(target=self._serve, args=(camera, send_stop),
                                        name="deploy-view-frames", daemon=True)
        self._thread.start()
        return self

    def _serve(self, camera: Any, send_stop: Callable[[], object]) -> None:
        import select

        buf = b""
        stop_sent = False
        while not self._halt.is_set():
            ready, _, _ = select.select([self._up], [], [], 0.25)
            if not ready:
                continue
            data = os.read(self._up, 65536)
            if not data:
                return  # the view process is gone
            buf += data
            while buf:
                kind = buf[:1]
                if kind == b"F":
                    if len(buf) < 1 + _NUMBER.size:
                        break
                    (number,) = _NUMBER.unpack_from(buf, 1)
                    buf = buf[1 + _NUMBER.size:]
                    self._hand_over(camera, number)
                elif kind == b"S":
                    buf = buf[1:]
                    if not stop_sent:
                        stop_sent = True
                        try:
                            send_stop()
                        except Exception as exc:  # noqa: BLE001 (the loop stops on the flag)
                            self.errors.append(f"STOP from the view: {type(exc).__name__}: {exc}")
                elif kind == b"H":
                    buf = buf[1:]
                    self.ready.set()
                elif kind == b"I":
                    if len(buf) < 1 + _NUMBER.size:
                        break
                    (n,) = _NUMBER.unpack_from(buf, 1)
                    if len(buf) < 1 + _NUMBER.size + n:
                        break
                    body = buf[1 + _NUMBER.size:1 + _NUMBER.size + n]
                    buf = buf[1 + _NUMBER.size + n:]
                    self.report = json.loads(body)
                    self.reported.set()
                else:
                    self.errors.append(f"unknown message {kind!r} from the view")
                    buf = b""

    def _hand_over(self, camera: Any, number: int) -> None:
        try:
            got = camera.next_frame(None, 0.0)
        except Exception as exc:  # noqa: BLE001 (a closed camera at the very end)
            self.errors.append(f"camera: {type(exc).__name__}: {exc}")
            got = None
        if got is None:
            self._send(_message(b"N", _NUMBER.pack(number)))
            return
        t, image = got
        image = np.ascontiguousarray(image, dtype=np.uint8)
        written = os.pwrite(self._shared, image.data.cast("B"), FRAME_OFFSET)
        if written != image.nbytes:
            self.errors.append(f"frame: {written} of {image.nbytes} bytes written")
            self._send(_message(b"N", _NUMBER.pack(number)))
            return
        h, w = image.shape[:2]
        channels = image.shape[2] if image.ndim == 3 else 0
        self._send(_message(b"F", _FRAME.pack(number, t, h, w, channels)))

    def end(self, timeout: float) -> bool:
        """Send the end (``C``) and wait up to ``timeout`` s for the view's report.

        A full pipe (a lagging view) is retried for up to a second.
        """
        deadline = time.monotonic() + timeout
        retry_until = time.monotonic() + min(1.0, timeout)
        while not self._send(_message(b"C")) and not self.broken:
            if time.monotonic() > retry_until:
                break
            time.sleep(0.02)
        return self.reported.wait(max(0.0, deadline - time.monotonic()))

    def close(self) -> None:
        """Stop the frame thread and close this end's descriptors and mapping (once)."""
        if self._halt.is_set():
            return
        self._halt.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._page.close()
        for fd in (self._down, self._up, self._shared):
            with contextlib.suppress(OSError):
                os.close(fd)


class ViewEnd:
    """The view process's end: the feed and the camera of its :class:`~.live.LiveView`.

    It has the interface of :class:`~wmr_design.view.feed.LiveFeed` that a view reads
    (:attr:`sample`, :attr:`state`, :attr:`stop_requested`, :meth:`request_stop`) and a
    camera's ``next_frame``.  A daemon thread reads the down pipe.

    Parameters
    ----------
    down : int
        Read end of the down pipe.
    up : int
        Write end of the up pipe.
    shared : int
        The shared file.

    Attributes
    ----------
    closed : threading.Event
        Set at deploy's end (``C``) or when deploy is gone (end of the pipe).
    """

    def __init__(self, down: int, up: int, shared: int) -> None:
        self._down, self._up, self._shared = down, up, shared
        self._page = mmap.mmap(shared, FRAME_OFFSET, mmap.MAP_SHARED,
                               mmap.PROT_READ | mmap.PROT_WRITE)
        self.sample: Sample | None = None
        self.state = "starting"
        self.stop_requested = threading.Event()
        self.closed = threading.Event()
        self._counters = {name: 0 for name in _COUNTERS}
        self._cond = threading.Condition()  # this process's threads only
        self._answer: tuple[int, bytes, bytes] | None = None
        self._asked = 0  # number of the newest frame request
        self._asked_at = -math.inf  # when it was sent, while unanswered (monotonic)
        self._write_lock = threading.Lock()  # HTTP and view threads of this process
        os.set_blocking(up, False)  # a deploy that stopped reading loses requests, no wait
        self._thread = threading.Thread(target=self._read, name="view-channel", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        buf = b""
        while True:
            try:
                data = os.read(self._down, 65536)
            except OSError:
                data = b""
            if not data:
                if not self.state.startswith("ended"):
                    self.state = "ended: deploy is gone"
                self.closed.set()
                with self._cond:
                    self._cond.notify_all()
                return
            buf += data
            while len(buf) >= _HEAD.size:
                kind, n = _HEAD.unpack_from(buf)
                if len(buf) < _HEAD.size + n:
                    break
                payload = buf[_HEAD.size:_HEAD.size + n]
                buf = buf[_HEAD.size + n:]
                self._take(kind, payload)

    def _take(self, kind: bytes, payload: bytes) -> None:
        if kind == b"P":
            self.sample, self._counters = unpack_sample(payload)
        elif kind == b"R":
            self.state = payload.decode(errors="replace")
        elif kind in (b"F", b"N"):
            with self._cond:
                self._answer = (_NUMBER.unpack_from(payload)[0], kind, payload)
                self._cond.notify_all()
        elif kind == b"C":
            self.closed.set()

    def _write(self, data: bytes) -> bool:
        with self._write_lock:
            try:
                os.write(self._up, data)
                return True
            except OSError:  # deploy is gone (or not reading: then a request is lost)
                return False

    def counters(self) -> dict[str, int]:
        """The link counters sent with the newest sample."""
        return dict(self._counters)

    def next_frame(self, after: float | None, timeout: float) -> tuple[float, np.ndarray] | None:
        """Deploy's newest camera frame, as (time, image), if later than ``after``.

        Asks deploy for it (unless a request younger than :data:`RESEND` s is still
        unanswered) and waits up to ``timeout`` s for the answer; None when none came
        or the frame is not newer.  Deploy writes the pixels only when asked, and only
        the answer to the newest request is read, so they are never read half written.
        """
        with self._cond:
            if time.monotonic() - self._asked_at > RESEND:  # none unanswered (or lost)
                self._asked += 1
                sent = self._write(b"F" + _NUMBER.pack(self._asked))
                self._asked_at = time.monotonic() if sent else -math.inf
            self._cond.wait_for(lambda: (self._answer is not None
                                         and self._answer[0] == self._asked)
                                or self.closed.is_set(), timeout)
            answer = self._answer
            if answer is None or answer[0] != self._asked:
                return None
            self._answer, self._asked_at = None, -math.inf
        if answer[1] == b"N":
            return None
        _, t, h, w, c = _FRAME.unpack(answer[2])
        if after is not None and t <= after:
            return None
        shape = (h, w, c) if c else (h, w)
        size = int(np.prod(shape))
        data = os.pread(self._shared, size, FRAME_OFFSET)
        if len(data) != size:
            raise RuntimeError(f"the shared frame holds {len(data)} bytes, expected {size}")
        return t, np.frombuffer(data, np.uint8).reshape(shape)

    def request_stop(self) -> None:
        """The operator's STOP: the flag the loop reads, then ``S`` for deploy to send it.

        Raises
        ------
        RuntimeError
            If ``S`` cannot be written (deploy is gone); the flag is set first.
        """
        self.stop_requested.set()
        self._page[0] = 1
        if not self._write(b"S"):
            raise RuntimeError("deploy did not take the STOP message")

    def hello(self) -> None:
        """Tell deploy the view serves."""
        self._write(b"H")

    def send_report(self, report: dict[str, Any]) -> None:
        """The final report (what was recorded, the view's errors) to deploy."""
        body = json.dumps(report).encode()
        os.set_blocking(self._up, True)
        self._write(b"I" + _NUMBER.pack(len(body)) + body)
