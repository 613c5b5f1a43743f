"""Step-response metrics (Table 7's columns), built on :func:`control.step_info`.

The same definitions serve a python-control system (:func:`step_metrics`) and
a sampled response such as the simulator produces (:func:`response_metrics`):

- overshoot [%] of the peak above the setpoint (0 when it never passes it);
- rise time [s] from 10 % to 90 % of the step (``control.step_info``);
- settling time [s], measured from the step, after which the response stays
  within ``settling_threshold`` (2 %) of the setpoint;
- steady-state error: the band ``max |setpoint - y|`` over the last
  ``window`` seconds (1 s, DESIGN.md), reported as +-;
- peak value and time, and the final value (the last sample).

A sampled response is taken relative to its first sample: the step of size
``setpoint - y[0]`` is applied at ``t[0]`` (``step_info`` assumes a response
from 0 at time 0, so the data are shifted before the call and the results
shifted back).

Examples
--------
>>> import control
>>> m = step_metrics(control.tf([1], [0.1, 1]))
>>> round(m.rise_time, 2), m.overshoot
(0.22, 0.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["StepMetrics", "StepMetricsError", "step_metrics", "response_metrics"]


class StepMetricsError(ValueError):
    """The data cannot be read as a step response (shapes, step size, window)."""


@dataclass(frozen=True)
class StepMetrics:
    """Metrics of one step response (see the module docstring for the definitions).

    Attributes
    ----------
    overshoot : float
        [%] of the step size.
    rise_time : float
        10-90 % [s]; NaN when the response never reaches 90 %.
    settling_time : float
        [s] after the step; NaN when it never settles within the data.
    steady_state_error : float
        Band max|setpoint - y| over the last ``window`` s (report as +-).
    peak : float
        Largest value of y (in the direction of the step).
    peak_time : float
        [s] after the step.
    final_value : float
        Last sample of y.
    setpoint : float
        Value the response should reach.
    window : float
        Length of the steady-state window [s].
    t, y : ndarray
        The response the metrics were computed from (not in ``to_dict``).
    """

    overshoot: float
    rise_time: float
    settling_time: float
    steady_state_error: float
    peak: float
    peak_time: float
    final_value: float
    setpoint: float
    window: float
    t: np.ndarray = field(repr=False, compare=False)
    y: np.ndarray = field(repr=False, compare=False)

    def to_dict(self) -> dict[str, float]:
        """The metrics as plain floats (no arrays)."""
        return {k: float(getattr(self, k)) for k in (
            "overshoot", "rise_time", "settling_time", "steady_state_error", "peak",
            "peak_time", "final_value", "setpoint", "window")}

    def plot(self, ax: Any = None, label: str | None = None) -> Any:
        """Plot the response with its setpoint and steady-state band; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        line, = ax.plot(self.t, self.y, label=label)
        ax.axhline(self.setpoint, color=line.get_color(), linestyle=":", linewidth=0.8)
        t_end = self.t[-1]
        ax.fill_between([t_end - self.window, t_end],
                        self.setpoint - self.steady_state_error,
                        self.setpoint + self.steady_state_error, color=line.get_color(),
                        alpha=0.15)
        ax.set_xlabel("time [s]")
        return ax


def response_metrics(t: ArrayLike, y: ArrayLike, setpoint: float, *,
                     settling_threshold: float = 0.02, window: float = 1.0) -> StepMetrics:
    """Metrics of a sampled step response y(t) towards ``setpoint``.

    Parameters
    ----------
    t, y : array_like
        Sample times [s] (increasing) and values; the step starts at t[0] from y[0].
    setpoint : float
        Final value the response should reach.
    settling_threshold : float
        Relative band of the settling time (0.02 = 2 % of the step size).
    window : float
        Length [s] of the final window of the steady-state error band.
    """
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape or t.size < 2:
        raise StepMetricsError(f"t and y: expected two arrays of equal length >= 2, "
                               f"got {t.shape} and {y.shape}")
    if np.any(np.diff(t) <= 0):
        raise StepMetricsError("t: expected strictly increasing sample times")
    if not window > 0 or window > t[-1] - t[0]:
        raise StepMetricsError(f"window: expected 0 < window <= {t[-1] - t[0]:g} s (the data's "
                               f"length), got {window}; simulate longer or shorten the window")
    step = float(setpoint) - y[0]
    if step == 0:
        raise StepMetricsError("setpoint equals the initial value: there is no step to measure")
    ts, ys = t - t[0], y - y[0]
    reached = np.any(np.sign(step) * (ys - 0.9 * step) >= 0)
    info = control.step_info(ys, timepts=ts, final_output=step,
                             SettlingTimeThreshold=settling_threshold,
                             RiseTimeLimits=(0.1, 0.9) if reached else (0.0, 0.0))
    tail = t >= t[-1] - window
    return StepMetrics(
        overshoot=float(info["Overshoot"]),
        rise_time=float(info["RiseTime"]) if reached else float("nan"),
        settling_time=float(info["SettlingTime"]),
        steady_state_error=float(np.max(np.abs(setpoint - y[tail]))),
        peak=float(info["Peak"]) * np.sign(step) + y[0] if np.isfinite(info["Peak"]) else y[0],
        peak_time=float(info["PeakTime"]),
        final_value=float(y[-1]),
        setpoint=float(setpoint),
        window=float(window),
        t=t, y=y)


def step_metrics(sys: control.LTI, *, setpoint: float | None = None, t_final: float | None = None,
                 settling_threshold: float = 0.02, window: float = 1.0) -> StepMetrics:
    """Metrics of the unit-step response of a SISO python-control system.

    Parameters
    ----------
    sys : control.LTI
        Continuous or discrete, single input and output.
    setpoint : float, optional
        Value the response should reach (default: the DC gain, so the error
        band measures how well it has settled; pass 1.0 for a closed loop whose
        reference is the unit step).
    t_final : float, optional
        Simulation length [s]; by default python-control's choice, extended to
        at least the settling time plus ``window``.  A continuous system is
        sampled at 10 001 points.
    settling_threshold, window : float
        As in :func:`response_metrics`.
    """
    if not sys.issiso():
        raise StepMetricsError(f"sys: expected a SISO system, got {sys.ninputs} inputs and "
                               f"{sys.noutputs} outputs")
    target = float(np.real(sys.dcgain())) if setpoint is None else float(setpoint)
    if t_final is None:
        info = control.step_info(sys, SettlingTimeThreshold=settling_threshold)
        t_auto = control.step_response(sys).time[-1]
        settle = info["SettlingTime"] if np.isfinite(info["SettlingTime"]) else t_auto
        t_final = max(t_auto, settle + window)
    # a continuous system is sampled at 10 001 points, a discrete one at its own samples
    resp = control.step_response(sys, timepts=t_final,
                                 timepts_num=None if sys.isdtime(strict=True) else 10001)
    return response_metrics(resp.time, np.squeeze(resp.outputs), target,
                            settling_threshold=settling_threshold, window=window)
