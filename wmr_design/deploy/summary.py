"""The content of a run's ``summary.json``: how it ended, the errors, frames, link and timing.

:class:`LoopStats` collects what the loop measures sample by sample; :func:`run_summary`
turns it, with the run's end and counters, into the plain dict written as
``summary.json``.  The errors e_x, e_y, e_theta (eq 5) are those of the pose estimate
against the reference, one per command sent: the robot PC knows no truer pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..runtime.metrics import ame, rmse
from .stops import Stop

__all__ = ["LoopStats", "run_summary"]


@dataclass
class LoopStats:
    """What the loop measured.

    Attributes
    ----------
    errors : list of (e_x, e_y, e_theta)
        Tracking errors, one per command sent.
    step_times : list of float
        Duration of each HLC step [s].
    wake_times : list of float
        Host time of each sample's start [s].
    overruns : int
        Times the loop fell more than ten samples behind and skipped ahead.
    """

    errors: list[tuple[float, float, float]] = field(default_factory=list)
    step_times: list[float] = field(default_factory=list)
    wake_times: list[float] = field(default_factory=list)
    overruns: int = 0


def _median_max(values: list[float] | np.ndarray) -> tuple[float, float]:
    a = np.asarray(values, dtype=float)
    return (float(np.median(a)), float(a.max())) if a.size else (0.0, 0.0)


def _percentile(values: list[float] | np.ndarray, q: float) -> float:
    a = np.asarray(values, dtype=float)
    return float(np.percentile(a, q)) if a.size else 0.0


def run_summary(stop: Stop, stats: LoopStats, *, duration: float, goal: tuple[float, float],
                pose: tuple[float, float, float], frames: dict[str, int],
                vision_times: list[float], link: dict[str, int], faults: list[dict[str, Any]],
                budget: dict[str, float], view: dict[str, Any] | None = None,
                controller: dict[str, Any] | None = None,
                realtime: dict[str, Any] | None = None) -> dict[str, Any]:
    """The ``summary.json`` of a run.

    Parameters
    ----------
    stop : Stop
        How the run ended.
    stats : LoopStats
    duration : float
        Length of the loop [s].
    goal : (x, y)
    pose : (x, y, theta)
        The final pose estimate.
    frames : dict
        ``received``, ``processed``, ``robot_not_found`` and ``ambiguous`` frame counts.
    vision_times : list of float
        Pose detection time of each frame processed [s].
    link : dict
        The link's counters (:class:`~wmr_design.link.client.LinkCounters`).
    faults : list of dict
        The FAULT messages of the robot.
    budget : dict
        The timing budget checked before the run.
    view : dict, optional
        The operator view's address, whether STOP was pressed in it and the frames
        recorded (:meth:`~wmr_design.deploy.operator_view.OperatorView.close`).
    controller : dict, optional
        The high-level controller: its registry ``name`` and, for one that solves an
        optimisation (NMPC), the ``solves`` and the ``failed_solves`` (whose previous plan
        was kept).
    realtime : dict, optional
        The loop thread's scheduling (``timing.realtime``: the ``priority`` asked for,
        whether it was ``granted``, and the ``problem`` if not; the helper threads'
        priority and names, the switch interval; see
        :meth:`~wmr_design.deploy.realtime.RealtimePriority.summary`).

    The loop's period is also given as its standard deviation (the HLC period
    jitter), its median absolute deviation from the median (``loop_period_mad``: a
    spread that a few late samples do not dominate, beside the standard deviation
    they do) and 99th percentile, the HLC step as its 99th percentile; ``exit_reason``
    is the kind of end (a key of :data:`~wmr_design.deploy.stops.EXIT_CODES`).
    """
    e = np.asarray(stats.errors, dtype=float).reshape(-1, 3)
    errors = {name: ({"ame": ame(e[:, i]), "rmse": rmse(e[:, i])} if len(e) else
                     {"ame": None, "rmse": None})
              for i, name in enumerate(("e_x", "e_y", "e_theta"))}
    hlc_median, hlc_max = _median_max(stats.step_times)
    periods = np.diff(stats.wake_times)
    loop_median, loop_max = _median_max(periods)
    vis_median, vis_max = _median_max(vision_times)
    gx, gy = goal
    return {
        "reached_goal": stop.kind == "goal", "reason": stop.reason, "exit_reason": stop.kind,
        "exit_code": stop.exit_code,
        "duration": duration, "goal": [gx, gy], "final_pose_estimate": list(pose),
        "distance_to_goal": math.hypot(pose[0] - gx, pose[1] - gy),
        "errors": errors,
        "frames": {**frames, "lost": frames["received"] - frames["processed"]
                   + frames["robot_not_found"]},
        "link": link, "faults": faults,
        "timing": {"budget": budget, "hlc_step_median": hlc_median, "hlc_step_max": hlc_max,
                   "hlc_step_p99": _percentile(stats.step_times, 99),
                   "loop_period_median": loop_median, "loop_period_max": loop_max,
                   "loop_period_std": float(np.std(periods)) if periods.size else 0.0,
                   "loop_period_mad": (float(np.median(np.abs(periods - loop_median)))
                                       if periods.size else 0.0),
                   "loop_period_p99": _percentile(periods, 99),
                   "vision_median": vis_median, "vision_max": vis_max,
                   "overruns": stats.overruns, "realtime": realtime or {}},
        "view": view or {},
        "controller": controller or {},
    }
