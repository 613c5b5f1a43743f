"""Serial link between the robot PC and the MCU (pure Python + numpy + pyserial + cobs).

- :mod:`~wmr_design.link.protocol`   framed binary messages, bytes <-> messages, no I/O
- :mod:`~wmr_design.link.transport`  pyserial ``serial_for_url`` ports
- :mod:`~wmr_design.link.client`     :class:`RobotClient`: commands out, telemetry in
- :mod:`~wmr_design.link.faults`     a fault-injecting transport for tests

The wire format is specified in ``hardware/PROTOCOL.md``.
"""

from .client import LinkCounters, RobotClient, gains_message
from .protocol import (Ack, Decoder, Drive, Fault, Ping, Pong, ProtocolError, SetGains, Status,
                       Stop, StopReason, Telemetry, decode_frame, encode)
from .transport import LinkError, SerialTransport

__all__ = ["RobotClient", "LinkCounters", "gains_message", "SerialTransport", "LinkError",
           "ProtocolError", "encode", "decode_frame", "Decoder", "Drive", "Stop", "SetGains",
           "Ping", "Pong", "Telemetry", "Ack", "Fault", "Status", "StopReason"]
