"""The robot PC's side of the link: send commands, read telemetry in the background.

Setpoints (:meth:`RobotClient.drive`) are latest-wins and never retransmitted: a
lost DRIVE is replaced by the next one.  Every DRIVE carries the MCU's arming
epoch (PROTOCOL.md, "Arming"): the client arms on its first :meth:`~RobotClient.drive`
and again whenever it learns that the MCU disarmed (a TELEMETRY with another epoch,
a FAULT WATCHDOG, its own :meth:`~RobotClient.stop`); until the MCU's ACK brings the
new epoch it sends ARM instead of DRIVE, so only commands computed after the re-arm
move the wheels.  Configuration (:meth:`RobotClient.set_gains`, :meth:`RobotClient.arm`)
is acknowledged by sequence number and retried; SET_GAINS carries ``link.watchdog``.
A reader thread decodes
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
from .protocol import (Ack, Arm, Decoder, Drive, Fault, FaultCode, Message, Ping, Pong,
                       SequenceTracker, SetGains, Stop, StopReason, Telemetry, encode)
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
        Frames the robot sent that never arrived (forward gaps in its sequence
        numbers within a window of 128; :class:`~wmr_design.link.protocol.SequenceTracker`).
    duplicates : int
        Frames received twice.
    reordered : int
        Frames that arrived after a later one.
    resyncs : int
        Outages of 128 frames or more (their frames are not counted as missing).
    retries : int
        Configuration messages sent again for want of an acknowledgement.
    arms : int
        ARM frames sent.
    bytes_sent, bytes_received : int
    """

    sent: int = 0
    received: int = 0
    bad: int = 0
    missing: int = 0
    duplicates: int = 0
    reordered: int = 0
    resyncs: int = 0
    retries: int = 0
    arms: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0

    def to_dict(self) -> dict[str, int]:
        """Counters as a dict."""
        return dataclasses.asdict(self)


def gains_message(llc: LowLevelSettings, watchdog: float = LinkSettings.watchdog) -> SetGains:
    """The :class:`SetGains` message that loads ``llc``'s Table 5 gains and the link
    ``watchdog`` [s] into the MCU."""
    return SetGains(kp_left=llc.pi_left.kp, ki_left=llc.pi_left.ki,
                    kp_right=llc.pi_right.kp, ki_right=llc.pi_right.ki,
                    kp_offset=llc.pi_offset.kp, ki_offset=llc.pi_offset.ki,
                    offset_limit=llc.offset_limit, use_offset=int(llc.use_offset),
                    offset_output=1 if llc.offset_output == "pwm" else 0, watchdog=watchdog)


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
    watchdog : float
        The link watchdog sent with every SET_GAINS [s] (``link.watchdog``).

    Attributes
    ----------
    epoch : int or None
        The MCU's arming epoch the client drives with (None: not armed).

    Examples
    --------
    >>> from wmr_design.link.transport import SerialTransport
    >>> with RobotClient(SerialTransport("loop://")) as client:  # hears itself
    ...     seq = client.send(Drive(v=0.1, omega=0.0, epoch=1))
    ...     client.counters.sent
    1
    """

    def __init__(self, transport: Transport,
                 on_telemetry: Callable[[float, Telemetry], None] | None = None,
                 watchdog: float = LinkSettings.watchdog) -> None:
        self.transport = transport
        self.on_telemetry = on_telemetry
        self.watchdog = watchdog
        self.epoch: int | None = None
        self._arm_seq: int | None = None     # seq of the latest ARM awaiting its ACK
        self._arm_sent = -1.0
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
        """Open ``port`` (default ``link.port``) at ``link.baudrate`` and start a client
        that sends ``link.watchdog`` with the gains."""
        return cls(SerialTransport(port or link.port, link.baudrate), on_telemetry, link.watchdog)

    # ------------------------------------------------------------------ sending

    @property
    def thread(self) -> threading.Thread:
        """The thread that reads the link (deploy schedules it with the loop's helpers)."""
        return self._thread

    @property
    def counters(self) -> LinkCounters:
        """A snapshot of the frame counters."""
        c = dataclasses.replace(self._counters)
        stats = self._decoder.stats
        c.bad, c.bytes_received = stats.bad_frames, stats.bytes
        tr = self._tracker
        c.missing, c.duplicates, c.reordered, c.resyncs = (tr.missing, tr.duplicates,
                                                           tr.reordered, tr.resyncs)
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

    def drive(self, v: float, omega: float) -> int | None:
        """Send the setpoint (v_D [m/s], omega_c [rad/s]); latest wins, no retransmission.

        While the client is not armed it sends ARM instead (again after 100 ms
        without its ACK) and no DRIVE; returns the seq of the frame sent (None
        when it is waiting for the ACK of a recent ARM).
        """
        epoch = self.epoch
        if epoch is not None:
            return self.send(Drive(v=v, omega=omega, epoch=epoch))
        now = time.monotonic()
        if now - self._arm_sent < 0.1:
            return None
        return self._send_arm(now)

    def _send_arm(self, now: float) -> int:
        with self._cond:
            seq = self.send(Arm())
            self._arm_seq, self._arm_sent = seq, now
        self._counters.arms += 1
        return seq

    def arm(self, timeout: float = 0.1, retries: int = 5) -> int:
        """Arm the MCU and wait for its epoch (ARM, acknowledged and retried like SET_GAINS).

        Returns
        -------
        int
            The new epoch (also in :attr:`epoch`).

        Raises
        ------
        LinkError
            If no acknowledgement arrives after all attempts.
        """
        for attempt in range(retries + 1):
            if attempt:
                self._counters.retries += 1
            self.epoch = None
            self._send_arm(time.monotonic())
            with self._cond:
                self._cond.wait_for(lambda: self.epoch is not None or self.error is not None,
                                    timeout)
                epoch = self.epoch
            if self.error is not None:
                raise self.error
            if epoch is not None:
                return epoch
        raise LinkError(f"the robot did not acknowledge ARM after {retries + 1} attempts of "
                        f"{timeout} s; is the robot on and the port right "
                        f"({self.transport.name})?")

    def stop(self, reason: int = StopReason.OPERATOR) -> int:
        """Tell the robot to stop its motors (it disarms; the next :meth:`drive` re-arms)."""
        self.epoch = None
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
            message = gains_message(message, self.watchdog)
        for attempt in range(retries + 1):
            if attempt:
                self._counters.retries += 1
            seq = self.send(message)
            key = (SetGains.TYPE, seq)
            with self._cond:
                def acked(key: tuple[int, int] = key) -> bool:
                    return key in self._acks or self.error is not None

                self._cond.wait_for(acked, timeout)
                result = self._acks.pop(key, None)
            if self.error is not None:
                raise self.error
            if result is not None:
                if result != 0:
                    raise LinkError(f"the robot rejected the gains (result code {result}); "
                                    "check [llc] in the configuration")
                return
        raise LinkError(f"the robot did not acknowledge SET_GAINS after {retries + 1} attempts "
                        f"of {timeout} s; is the robot on and the port right "
                        f"({self.transport.name})?")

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
                if self.epoch is not None and msg.epoch != self.epoch:
                    self.epoch = None     # the MCU disarmed (frames arrive in order)
                self._cond.notify_all()
            if self.on_telemetry is not None:
                self.on_telemetry(now, msg)
        elif isinstance(msg, Ack):
            with self._cond:
                if msg.acked_type == Arm.TYPE:
                    if msg.acked_seq == self._arm_seq and msg.result == 0:
                        self.epoch, self._arm_seq = msg.epoch, None
                else:
                    self._acks[(msg.acked_type, msg.acked_seq)] = msg.result
                self._cond.notify_all()
        elif isinstance(msg, Pong):
            with self._cond:
                self._pongs[msg.token] = now
                self._cond.notify_all()
        elif isinstance(msg, Fault):
            if msg.code == FaultCode.WATCHDOG:
                with self._cond:
                    self.epoch = None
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
