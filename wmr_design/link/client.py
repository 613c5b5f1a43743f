"""The robot PC's side of the link: send commands, read telemetry in the background.

Setpoints (:meth:`RobotClient.drive`) are latest-wins and never retransmitted: a
lost DRIVE is replaced by the next one.  Configuration (:meth:`RobotClient.set_gains`)
is acknowledged by sequence number and retried.  A reader thread decodes
everything the robot sends; if the port fails (the peer closed its end, the USB
radio was unplugged) the thread records the :class:`LinkError` in
:attr:`RobotClient.error` and stops, and every later send raises it, so the
caller can stop cleanly.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..config import LinkSettings, LowLevelSettings
from .protocol import (Ack, Decoder, Drive, Fault, Message, Ping, Pong, SequenceTracker,
                       SetGains, Stop, StopReason, Telemetry, encode)
from .transport import LinkError, SerialTransport, Transport

__all__ = ["LinkCounters", "RobotClient", "gains_message"]


@dataclass
class LinkCounters:
    """Frame counters of a :class:`RobotClient`.

    Attributes
    ----------
    sent : int
        Frames written.
    received : int
        Valid frames decoded.
    bad : int
        Rejected frames (COBS, length, version, type or CRC errors).
    missing : int
        Frames the robot sent that never arrived (gaps in its sequence numbers).
    duplicates : int
        Frames received twice.
    retries : int
        Configuration messages sent again for want of an acknowledgement.
    bytes_sent, bytes_received : int
    """

    sent: int = 0
    received: int = 0
    bad: int = 0
    missing: int = 0
    duplicates: int = 0
    retries: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0

    def to_dict(self) -> dict[str, int]:
        """Counters as a dict."""
        return dataclasses.asdict(self)


def gains_message(llc: LowLevelSettings) -> SetGains:
    """The :class:`SetGains` message that loads ``llc``'s Table 5 gains into the MCU."""
    return SetGains(kp_left=llc.pi_left.kp, ki_left=llc.pi_left.ki,
                    kp_right=llc.pi_right.kp, ki_right=llc.pi_right.ki,
                    kp_offset=llc.pi_offset.kp, ki_offset=llc.pi_offset.ki,
                    offset_limit=llc.offset_limit, use_offset=int(llc.use_offset))


class RobotClient:
    """Commands to and telemetry from the robot over a :class:`Transport`.

    Parameters
    ----------
    transport : Transport
        An open byte stream; the client owns it and closes it in :meth:`close`.
    on_telemetry : callable, optional
        Called from the reader thread as ``on_telemetry(host_time, telemetry)``
        for every :class:`Telemetry` (``host_time`` from :func:`time.monotonic`).
        Keep it short; it must not block.

    Examples
    --------
    >>> from wmr_design.link.transport import SerialTransport
    >>> with RobotClient(SerialTransport("loop://")) as client:  # hears itself
    ...     seq = client.drive(0.1, 0.0)
    ...     client.counters.sent
    1
    """

    def __init__(self, transport: Transport,
                 on_telemetry: Callable[[float, Telemetry], None] | None = None) -> None:
        self.transport = transport
        self.on_telemetry = on_telemetry
        self.error: LinkError | None = None
        self.telemetry: Telemetry | None = None
        self.telemetry_time: float | None = None
        self.faults: list[tuple[float, Fault]] = []
        self._counters = LinkCounters()
        self._decoder = Decoder()
        self._tracker = SequenceTracker()
        self._seq = 0
        self._write_lock = threading.Lock()
        self._cond = threading.Condition()
        self._acks: dict[tuple[int, int], int] = {}
        self._pongs: dict[int, float] = {}
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._read_loop, name="robot-link-reader",
                                        daemon=True)
        self._send_raw(b"\x00")  # end any partial frame in the robot's receive buffer
        self._thread.start()

    @classmethod
    def connect(cls, link: LinkSettings, port: str | None = None,
                on_telemetry: Callable[[float, Telemetry], None] | None = None) -> RobotClient:
        """Open ``port`` (default ``link.port``) at ``link.baudrate`` and start a client."""
        return cls(SerialTransport(port or link.port, link.baudrate), on_telemetry)

    # ------------------------------------------------------------------ sending

    @property
    def counters(self) -> LinkCounters:
        """A snapshot of the frame counters."""
        c = dataclasses.replace(self._counters)
        stats = self._decoder.stats
        c.bad, c.bytes_received = stats.bad_frames, stats.bytes
        c.missing, c.duplicates = self._tracker.missing, self._tracker.duplicates
        return c

    def _send_raw(self, data: bytes) -> None:
        if self.error is not None:
            raise self.error
        try:
            self.transport.write(data)
        except LinkError as exc:
            self.error = exc
            raise
        self._counters.bytes_sent += len(data)

    def send(self, message: Message) -> int:
        """Encode and write ``message``; return the sequence number it was sent with.

        Raises
        ------
        LinkError
            If the link has failed (now or earlier).
        """
        with self._write_lock:
            seq = self._seq
            self._seq = (seq + 1) % 256
            self._send_raw(encode(message, seq))
            self._counters.sent += 1
        return seq

    def drive(self, v: float, omega: float) -> int:
        """Send the setpoint (v_D [m/s], omega_c [rad/s]); latest wins, no retransmission."""
        return self.send(Drive(v=v, omega=omega))

    def stop(self, reason: int = StopReason.OPERATOR) -> int:
        """Tell the robot to stop its motors."""
        return self.send(Stop(reason=int(reason)))

    def set_gains(self, message: SetGains | LowLevelSettings, timeout: float = 0.1,
                  retries: int = 5) -> None:
        """Load PI gains into the MCU, retrying until it acknowledges them.

        Parameters
        ----------
        message : SetGains or LowLevelSettings
        timeout : float
            Wait for the :class:`Ack` this long per attempt [s].
        retries : int
            Attempts after the first.

        Raises
        ------
        LinkError
            If no acknowledgement arrives after all attempts, or the MCU rejects the gains.
        """
        if isinstance(message, LowLevelSettings):
            message = gains_message(message)
        for attempt in range(retries + 1):
            if attempt:
                self._counters.retries += 1
            seq = self.send(message)
            key = (SetGains.TYPE, seq)
            with self._cond:
                self._cond.wait_for(lambda: key in self._acks or self.error is not None,
                                    timeout)
                result = self._acks.pop(key, None)
            if self.error is not None:
                raise self.error
            if result is not None:
                if result != 0:
                    raise LinkError(f"the robot rejected the gains (result code {result}); "
                                    "check [llc] in the configuration")
                return
        raise LinkError(f"the robot did not acknowledge SET_GAINS after {retries + 1} attempts "
                        f"of {timeout} s; is the robot on and the port right ({self.transport.name})?")

    def ping(self, timeout: float = 0.5) -> float:
        """Round-trip time to the robot [s].

        Raises
        ------
        LinkError
            If no answer arrives within ``timeout`` [s].
        """
        token = int(time.monotonic_ns() // 1000) & 0xFFFFFFFF
        start = time.monotonic()
        self.send(Ping(token=token))
        with self._cond:
            self._cond.wait_for(lambda: token in self._pongs or self.error is not None, timeout)
            arrived = self._pongs.pop(token, None)
        if self.error is not None:
            raise self.error
        if arrived is None:
            raise LinkError(f"no answer from the robot on {self.transport.name} within "
                            f"{timeout} s; is it powered and is this the right port?")
        return arrived - start

    def wait_telemetry(self, timeout: float) -> Telemetry | None:
        """Block until the next telemetry frame arrives (None after ``timeout`` [s])."""
        with self._cond:
            before = self.telemetry_time
            self._cond.wait_for(lambda: self.telemetry_time != before or self.error is not None,
                                timeout)
            return self.telemetry if self.telemetry_time != before else None

    # ------------------------------------------------------------------ receiving

    def _read_loop(self) -> None:
        while not self._closing.is_set():
            try:
                data = self.transport.read(512)
            except LinkError as exc:
                if not self._closing.is_set():
                    self.error = exc
                with self._cond:
                    self._cond.notify_all()
                return
            if not data:
                continue
            now = time.monotonic()
            for seq, msg in self._decoder.feed(data):
                self._tracker.update(seq)
                self._counters.received += 1
                self._dispatch(now, msg)

    def _dispatch(self, now: float, msg: Message) -> None:
        if isinstance(msg, Telemetry):
            with self._cond:
                self.telemetry, self.telemetry_time = msg, now
                self._cond.notify_all()
            if self.on_telemetry is not None:
                self.on_telemetry(now, msg)
        elif isinstance(msg, Ack):
            with self._cond:
                self._acks[(msg.acked_type, msg.acked_seq)] = msg.result
                self._cond.notify_all()
        elif isinstance(msg, Pong):
            with self._cond:
                self._pongs[msg.token] = now
                self._cond.notify_all()
        elif isinstance(msg, Fault):
            self.faults.append((now, msg))

    # ------------------------------------------------------------------ closing

    def close(self, stop: bool = True) -> None:
        """Send STOP (if ``stop`` and the link still works), end the reader, close the port."""
        if stop and self.error is None and not self._closing.is_set():
            try:
                self.stop()
            except LinkError:
                pass  # the link is gone: the robot's watchdog stops the motors
        self._closing.set()
        self._thread.join(timeout=1.0)
        self.transport.close()

    def __enter__(self) -> RobotClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
