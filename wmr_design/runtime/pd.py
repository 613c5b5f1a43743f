"""Discrete PD controller of eq 6.

.. math::

    u(n) = k_p e(n) + k_D \\frac{e(n) - e(n-1)}{T_s}

The first sample after construction or :meth:`PD.reset` takes e(n-1) = e(n)
(zero derivative: no derivative kick from an unknown past) unless an
``initial_error`` is given, which is then used as e(-1).

Examples
--------
>>> pd = PD(kp=2.0, kd=0.01, dt=0.001)
>>> pd.step(0.5)            # first sample: derivative 0
1.0
>>> round(pd.step(0.4), 9)  # 2*0.4 + 0.01*(0.4-0.5)/0.001
-0.2
"""

from __future__ import annotations

import math

__all__ = ["PD", "ControllerError"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi


class ControllerError(ValueError):
    """A controller was given an invalid parameter (gain, sample time, limit, ...)."""


def _check_gain(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0.0):
        raise ControllerError(f"{name}: expected a finite number >= 0, got {value!r}")
    return value


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ControllerError(f"dt: expected a sample time > 0 [s], got {dt!r}")
    return dt


class PD:
    """PD controller of eq 6 with explicit state.

    Parameters
    ----------
    kp : float
        Proportional gain k_p (>= 0).
    kd : float
        Derivative gain k_D [s] (>= 0).
    dt : float
        Sample time T_s [s].
    angular : bool
        The error is an angle: the difference e(n) - e(n-1) is wrapped to
        (-pi, pi], so a heading error crossing +-pi gives no derivative spike.
    initial_error : float, optional
        e(-1) for the first sample; by default e(-1) = e(0).

    Attributes
    ----------
    kp, kd : float
        Settable between steps (the fuzzy tuners set them every sample).
    previous : float or None
        e(n-1), None before the first sample.
    """

    __slots__ = ("kp", "kd", "dt", "angular", "initial_error", "previous", "_inv_dt")

    def __init__(self, kp: float, kd: float, dt: float, *, angular: bool = False,
                 initial_error: float | None = None) -> None:
        self.kp = _check_gain("kp", kp)
        self.kd = _check_gain("kd", kd)
        self.dt = _check_dt(dt)
        self._inv_dt = 1.0 / self.dt
        self.angular = bool(angular)
        self.initial_error = None if initial_error is None else float(initial_error)
        self.reset()

    def reset(self) -> None:
        """Forget the past error (back to ``initial_error`` or none)."""
        self.previous = self.initial_error

    def rate(self, e: float) -> float:
        """The derivative (e(n) - e(n-1)) / T_s that :meth:`step` would use for ``e``."""
        prev = self.previous
        if prev is None:
            return 0.0
        d = e - prev
        if self.angular and not (-_PI < d <= _PI):
            d = math.fmod(d + _PI, _TWO_PI)
            d = (d + _TWO_PI if d <= 0.0 else d) - _PI
        return d * self._inv_dt

    def step(self, e: float) -> float:
        """One sample of eq 6: return u(n) and remember e(n)."""
        u = self.kp * e + self.kd * self.rate(e)
        self.previous = e
        return u

    def to_dict(self) -> dict:
        """Parameters as a plain dict (no state)."""
        d = {"kp": self.kp, "kd": self.kd, "dt": self.dt, "angular": self.angular}
        if self.initial_error is not None:
            d["initial_error"] = self.initial_error
        return d

    @classmethod
    def from_dict(cls, data: dict) -> "PD":
        """Inverse of :meth:`to_dict`."""
        return cls(data["kp"], data["kd"], data["dt"], angular=data.get("angular", False),
                   initial_error=data.get("initial_error"))
