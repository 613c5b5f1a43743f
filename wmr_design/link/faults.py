"""Fault injection for testing the link: corrupt, drop, duplicate and delay bytes.

:class:`FaultInjector` damages a byte stream with independent per-byte
probabilities (seeded, so a test is reproducible); :class:`FaultyTransport`
wraps a :class:`~wmr_design.link.transport.Transport` and injects faults into
both directions.  A delayed byte holds back itself and everything after it (a
serial line never reorders bytes), as a radio link's retransmission stall does.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from .transport import Transport

__all__ = ["FaultRates", "FaultCounts", "FaultInjector", "FaultyTransport"]


@dataclass(frozen=True)
class FaultRates:
    """Per-byte fault probabilities.

    Attributes
    ----------
    corrupt : float
        A byte is replaced by a different random byte.
    drop : float
        A byte is lost.
    duplicate : float
        A byte arrives twice.
    delay : float
        The stream stalls at this byte for ``delay_time``.
    delay_time : float
        Length of a stall [s].
    """

    corrupt: float = 0.0
    drop: float = 0.0
    duplicate: float = 0.0
    delay: float = 0.0
    delay_time: float = 0.02

    def __post_init__(self) -> None:
        for name in ("corrupt", "drop", "duplicate", "delay"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"FaultRates.{name} = {p!r}: expected a probability in [0, 1]")
        if self.corrupt + self.drop + self.duplicate > 1.0:
            raise ValueError("FaultRates: corrupt + drop + duplicate must not exceed 1 "
                             "(they are exclusive per byte)")
        if self.delay_time < 0:
            raise ValueError(f"FaultRates.delay_time = {self.delay_time!r}: expected >= 0 s")


@dataclass
class FaultCounts:
    """How many faults an injector applied."""

    bytes: int = 0
    corrupted: int = 0
    dropped: int = 0
    duplicated: int = 0
    delayed: int = 0

    def to_dict(self) -> dict[str, int]:
        """Counters as a dict."""
        return dataclasses.asdict(self)


class FaultInjector:
    """Applies :class:`FaultRates` to byte strings.

    Parameters
    ----------
    rates : FaultRates
    seed : int
        Seed of the random generator.
    """

    def __init__(self, rates: FaultRates, seed: int = 0) -> None:
        self.rates = rates
        self.counts = FaultCounts()
        self._rng = np.random.default_rng(seed)

    def apply(self, data: bytes) -> tuple[bytes, int | None]:
        """Damage ``data``.

        Returns
        -------
        damaged : bytes
        stall_at : int or None
            Index in ``damaged`` where the first delay fault stalls the stream
            (None: no stall).
        """
        n = len(data)
        self.counts.bytes += n
        if n == 0:
            return b"", None
        r = self.rates
        u = self._rng.random(n)
        corrupt = u < r.corrupt
        drop = (u >= r.corrupt) & (u < r.corrupt + r.drop)
        dup = (u >= r.corrupt + r.drop) & (u < r.corrupt + r.drop + r.duplicate)
        delay = self._rng.random(n) < r.delay
        if not (corrupt.any() or drop.any() or dup.any() or delay.any()):
            return bytes(data), None
        arr = np.frombuffer(data, dtype=np.uint8).copy()
        flips = self._rng.integers(1, 256, size=int(corrupt.sum()), dtype=np.uint8)
        arr[corrupt] ^= flips  # XOR with a non-zero value: always a different byte
        repeat = np.ones(n, dtype=np.intp)
        repeat[drop] = 0
        repeat[dup] = 2
        out = np.repeat(arr, repeat)
        self.counts.corrupted += int(corrupt.sum())
        self.counts.dropped += int(drop.sum())
        self.counts.duplicated += int(dup.sum())
        stall_at = None
        if delay.any():
            self.counts.delayed += 1
            first = int(np.argmax(delay))
            stall_at = int(repeat[:first].sum())
        return out.tobytes(), stall_at


class FaultyTransport:
    """A transport that injects faults into what it writes and what it reads.

    Parameters
    ----------
    inner : Transport
    tx, rx : FaultRates
        Faults of the outgoing and incoming direction.
    seed : int
    """

    def __init__(self, inner: Transport, tx: FaultRates = FaultRates(),
                 rx: FaultRates = FaultRates(), seed: int = 0) -> None:
        self.inner = inner
        self.name = f"faulty({inner.name})"
        self.tx = FaultInjector(tx, seed)
        self.rx = FaultInjector(rx, seed + 1)
        self._tx_pending = bytearray()
        self._tx_release = 0.0
        self._rx_pending = bytearray()
        self._rx_release = 0.0

    def _flush_tx(self) -> None:
        if self._tx_pending and time.monotonic() >= self._tx_release:
            data = bytes(self._tx_pending)
            self._tx_pending.clear()
            self.inner.write(data)

    def write(self, data: bytes) -> None:
        self._flush_tx()
        damaged, stall = self.tx.apply(data)
        if self._tx_pending:  # still stalled: queue behind the held bytes
            self._tx_pending += damaged
            return
        if stall is None:
            self.inner.write(damaged)
            return
        self.inner.write(damaged[:stall])
        self._tx_pending += damaged[stall:]
        self._tx_release = time.monotonic() + self.tx.rates.delay_time

    def read(self, size: int) -> bytes:
        self._flush_tx()
        data = self.inner.read(size)
        damaged, stall = self.rx.apply(data)
        now = time.monotonic()
        if self._rx_pending:
            self._rx_pending += damaged
        elif stall is not None:
            self._rx_pending += damaged[stall:]
            self._rx_release = now + self.rx.rates.delay_time
            return damaged[:stall]
        else:
            return damaged
        if now >= self._rx_release:
            out = bytes(self._rx_pending)
            self._rx_pending.clear()
            return out
        return b""

    def close(self) -> None:
        self.inner.close()
