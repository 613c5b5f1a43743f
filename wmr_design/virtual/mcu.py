"""The MCU's firmware, emulated one low-level sample at a time (no I/O, no clock).

:class:`McuEmulator` does what the robot's 8-bit MCU does every T_s = 1 ms
(paper 3.1): decode the bytes that arrived from the serial line
(:mod:`wmr_design.link.protocol`), run the watchdog, read the wheel encoders
(:class:`wmr_design.sim.sensors.WheelEncoders`, with the speed estimate of ``encoder.estimator``,
N_l, N_r), run the runtime low-level controller (PI_left, PI_right, PI_offset,
eq 24-26) and apply its PWM to the robot dynamics (a :class:`wmr_design.sim.plant.Plant`
of :func:`wmr_design.models.robot.robot_model`), and queue TELEMETRY, PONG, ACK
and FAULT frames.  Real-time pacing and the pseudo-terminal live in
:mod:`wmr_design.virtual.robot`; this class is deterministic, so tests step it
directly.

Watchdog: when no valid DRIVE arrived for ``link.watchdog`` seconds the setpoint
is dropped, the PWM outputs go to zero (the H-bridge shorts the armature: the
back-EMF brakes the motor), the PI integrators are reset and one FAULT WATCHDOG
is sent; the next DRIVE re-arms it.  STOP does the same at once.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..config import Config, ConfigError, LowLevelSettings, PIGains
from ..link import protocol as P
from ..runtime.llc import LowLevelController
from ..sim.sensors import WheelEncoders

__all__ = ["McuEmulator", "llc_settings_from"]

_BAD_FRAME_REPORT = 1.0  # at most one FAULT BAD_FRAMES per second [s]


def llc_settings_from(message: P.SetGains, base: LowLevelSettings) -> LowLevelSettings:
    """``base`` with the gains of a SET_GAINS message.

    Raises
    ------
    ConfigError
        If a gain is out of its valid range.
    """
    return dataclasses.replace(
        base, pi_left=PIGains(kp=message.kp_left, ki=message.ki_left),
        pi_right=PIGains(kp=message.kp_right, ki=message.ki_right),
        pi_offset=PIGains(kp=message.kp_offset, ki=message.ki_offset),
        offset_limit=message.offset_limit, use_offset=bool(message.use_offset))


class McuEmulator:
    """One robot: MCU logic, encoders and dynamics, advanced by :meth:`step`.

    Parameters
    ----------
    config : Config
        Robot, LLC, encoder and link settings.
    plant : callable
        ``plant(x, u) -> x_next`` over one LLC sample, state and input as in
        :mod:`wmr_design.models.robot` (a :class:`wmr_design.sim.plant.Plant`).
    state : array_like
        Initial state (x, y, theta, omega_l, omega_r, i_l, i_r).

    Attributes
    ----------
    time : float
        MCU time [s] (TELEMETRY carries it in microseconds).
    state : ndarray
        True state of the robot after the last step.
    pwm : tuple of int
        PWM outputs applied during the last step.
    """

    def __init__(self, config: Config, plant, state) -> None:
        self.config = config
        self.dt = config.llc.sample_time
        self.plant = plant
        self.state = np.asarray(state, dtype=float).copy()
        self.pwm_max = min(config.motors.left.pwm_max, config.motors.right.pwm_max)
        self.llc_settings = config.llc
        self.llc = LowLevelController(config.llc, config.geometry, self.pwm_max)
        self.encoders = WheelEncoders(config.encoder, self.dt)
        self.decoder = P.Decoder()
        self.time = 0.0
        self.steps = 0
        self.setpoint: tuple[float, float] | None = None
        self.pwm = (0, 0)
        self.status = int(P.Status.OFFSET_ENABLED) if config.llc.use_offset else 0
        self.last_seq = 0
        self.n_l = self.n_r = 0.0
        self._last_drive = -math.inf
        self._seq = 0
        self._out = bytearray()
        self._telemetry_every = max(1, round(1.0 / (config.link.telemetry_rate * self.dt)))
        self._bad_reported = 0
        self._bad_report_time = 0.0

    # ------------------------------------------------------------------ serial side

    def _send(self, message: P.Message) -> None:
        self._out += P.encode(message, self._seq)
        self._seq = (self._seq + 1) % 256

    def outgoing(self) -> bytes:
        """Bytes queued for the serial line since the last call."""
        out = bytes(self._out)
        self._out.clear()
        return out

    def receive(self, data: bytes) -> None:
        """Bytes that arrived from the serial line by the current time."""
        for seq, msg in self.decoder.feed(data):
            self.last_seq = seq
            if isinstance(msg, P.Drive):
                self.setpoint = (msg.v, msg.omega)
                self._last_drive = self.time
                self.status &= ~(P.Status.WATCHDOG | P.Status.STOPPED)
            elif isinstance(msg, P.Stop):
                self._halt(P.Status.STOPPED)
            elif isinstance(msg, P.SetGains):
                self._set_gains(seq, msg)
            elif isinstance(msg, P.Ping):
                self._send(P.Pong(token=msg.token, mcu_time=self.mcu_time_us))
            # frames meant for the PC (a loopback wiring) are ignored

    def _set_gains(self, seq: int, msg: P.SetGains) -> None:
        try:
            settings = llc_settings_from(msg, self.llc_settings)
        except ConfigError:
            self._send(P.Ack(acked_type=P.SetGains.TYPE, acked_seq=seq, result=1))
            self._send(P.Fault(code=P.FaultCode.BAD_GAINS, mcu_time=self.mcu_time_us))
            return
        self.llc_settings = settings
        self.llc = LowLevelController(settings, self.config.geometry, self.pwm_max)
        if settings.use_offset:
            self.status |= P.Status.OFFSET_ENABLED
        else:
            self.status &= ~P.Status.OFFSET_ENABLED
        self._send(P.Ack(acked_type=P.SetGains.TYPE, acked_seq=seq, result=0))

    def _halt(self, flag: int) -> None:
        self.setpoint = None
        self.llc.reset()
        self.status = (self.status | flag) & ~P.Status.DRIVING

    @property
    def mcu_time_us(self) -> int:
        """MCU clock in microseconds, wrapping at 2**32."""
        return int(round(self.time * 1e6)) & 0xFFFFFFFF

    # ------------------------------------------------------------------ one sample

    def step(self) -> None:
        """One LLC sample: watchdog, encoders, PI loops, PWM, dynamics, telemetry."""
        if self.setpoint is not None and self.time - self._last_drive > self.config.link.watchdog:
            self._halt(P.Status.WATCHDOG)
            ms = min(0xFFFF, int(1000 * (self.time - self._last_drive)))
            self._send(P.Fault(code=P.FaultCode.WATCHDOG, detail=ms, mcu_time=self.mcu_time_us))
        x = self.state
        self.n_l, self.n_r, _, _ = self.encoders.step(float(x[3]), float(x[4]))
        if self.setpoint is None:
            pwm_l = pwm_r = 0
        else:
            ul, ur = self.llc.step(self.setpoint[0], self.setpoint[1], self.n_l, self.n_r)
            pwm_l, pwm_r = int(round(ul)), int(round(ur))
            self.status |= P.Status.DRIVING
        self.pwm = (pwm_l, pwm_r)
        if max(abs(pwm_l), abs(pwm_r)) >= self.pwm_max:
            self.status |= P.Status.SATURATED
        else:
            self.status &= ~P.Status.SATURATED
        self.state = self.plant(x, (float(pwm_l), float(pwm_r)))
        self.steps += 1
        self.time = self.steps * self.dt
        self._report_bad_frames()
        if self.steps % self._telemetry_every == 0:
            self._send(self.telemetry())
            self.status &= ~P.Status.RX_ERRORS

    def _report_bad_frames(self) -> None:
        bad = self.decoder.stats.bad_frames
        if bad > self._bad_reported:
            self.status |= P.Status.RX_ERRORS
            if self.time - self._bad_report_time >= _BAD_FRAME_REPORT:
                self._send(P.Fault(code=P.FaultCode.BAD_FRAMES,
                                   detail=min(0xFFFF, bad - self._bad_reported),
                                   mcu_time=self.mcu_time_us))
                self._bad_reported = bad
                self._bad_report_time = self.time

    def telemetry(self) -> P.Telemetry:
        """The TELEMETRY frame for the current sample."""
        lim = 32.767
        return P.Telemetry(mcu_time=self.mcu_time_us,
                           n_l=max(-lim, min(lim, self.n_l)), n_r=max(-lim, min(lim, self.n_r)),
                           pwm_l=self.pwm[0], pwm_r=self.pwm[1],
                           count_l=self.encoders.count_l, count_r=self.encoders.count_r,
                           status=int(self.status), last_seq=self.last_seq)

    @property
    def pose(self) -> tuple[float, float, float]:
        """True pose (x, y, theta) with theta wrapped to (-pi, pi]."""
        x, y, th = self.state[:3]
        th = math.atan2(math.sin(th), math.cos(th))
        return float(x), float(y), th
