"""Reference (desired posture q_d of eq 1 with its velocities) selected from a trajectory.

A *trajectory* is any object with equal-length one-dimensional arrays ``t, x, y,
theta, v, omega`` (time [s], way-point position [m], path tangent [rad], the
velocity profile v_D [m/s] and omega_D [rad/s]); the planner's ``Trajectory`` is
one, but this module does not import the planner.

Two modes (DESIGN.md, "Reference point"):

``"nearest"`` (default)
    The paper's robot "returns to the nearest desired way-point".  The selected
    way-point is the one nearest (Euclidean, position only) to the robot among the
    ``window`` way-points at and ahead of the last one used, so progress is
    monotone and a step costs O(window), not O(N).  Its theta is the path tangent
    and v_D, omega_D come from the velocity profile.  A profile that starts at
    rest would never move the robot (v_D = 0 at the nearest way-point forever), so
    v_D is raised to at least ``min_speed`` until the last way-point is reached.
``"timed"``
    q_d(t) from the timing law: linear interpolation of the trajectory at time t
    (theta interpolated on the unwrapped tangent), held at the end points.

Examples
--------
>>> import numpy as np
>>> from types import SimpleNamespace
>>> s = np.linspace(0.0, 1.0, 11)
>>> traj = SimpleNamespace(t=s * 10, x=s, y=0 * s, theta=0 * s, v=0 * s + 0.1, omega=0 * s)
>>> sel = ReferenceSelector(traj)
>>> sel.select((0.42, 0.05, 0.0), 0.0).x, sel.index
(0.4, 4)
>>> ReferenceSelector(traj, mode="timed").select((0, 0, 0), 2.5).x
0.25
"""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np

from .tracking import wrap_angle

__all__ = ["Reference", "ReferenceSelector", "TrajectoryError"]


class TrajectoryError(ValueError):
    """A trajectory handed to :class:`ReferenceSelector` is malformed."""


class Reference(NamedTuple):
    """Desired posture q_d (eq 1) with the desired velocities.

    Attributes
    ----------
    x, y : float
        Desired position [m].
    theta : float
        Desired heading (path tangent) [rad].
    v : float
        Desired linear velocity v_D [m/s].
    omega : float
        Desired angular velocity omega_D [rad/s].
    """

    x: float
    y: float
    theta: float
    v: float
    omega: float


_FIELDS = ("t", "x", "y", "theta", "v", "omega")


class ReferenceSelector:
    """Pick the reference q_d for the current pose (mode "nearest") or time ("timed").

    Parameters
    ----------
    trajectory
        Object with equal-length 1-D arrays ``t, x, y, theta, v, omega``
        (at least one way-point; ``t`` non-decreasing).
    mode : {"nearest", "timed"}
        See the module docstring.
    window : int
        Way-points searched at and ahead of the last one used ("nearest").
    min_speed : float
        Least v_D before the last way-point in "nearest" mode [m/s]; 0 disables.

    Attributes
    ----------
    index : int
        The way-point last used ("nearest") or the last one at or before t ("timed").
    finished : bool
        "nearest": the last way-point has been selected; "timed": t >= t[-1].

    Raises
    ------
    TrajectoryError
        On a missing field, unequal lengths, an empty trajectory or decreasing t.
    """

    def __init__(self, trajectory, mode: str = "nearest", *, window: int = 50,
                 min_speed: float = 0.0) -> None:
        if mode not in ("nearest", "timed"):
            raise TrajectoryError(f"mode: expected 'nearest' or 'timed', got {mode!r}")
        if int(window) < 1:
            raise TrajectoryError(f"window: expected an integer >= 1, got {window!r}")
        if not min_speed >= 0.0:
            raise TrajectoryError(f"min_speed: expected a number >= 0, got {min_speed!r}")
        arrays = {}
        for name in _FIELDS:
            if not hasattr(trajectory, name):
                raise TrajectoryError(f"trajectory has no field {name!r}; it needs "
                                      f"equal-length arrays {', '.join(_FIELDS)}")
            a = np.asarray(getattr(trajectory, name), dtype=float)
            if a.ndim != 1:
                raise TrajectoryError(f"trajectory.{name}: expected a 1-D array, "
                                      f"got shape {a.shape}")
            arrays[name] = a
        n = arrays["t"].size
        if n == 0:
            raise TrajectoryError("trajectory is empty: it needs at least one way-point")
        for name, a in arrays.items():
            if a.size != n:
                raise TrajectoryError(f"trajectory.{name}: has {a.size} samples, "
                                      f"expected {n} like trajectory.t")
            if not np.all(np.isfinite(a)):
                raise TrajectoryError(f"trajectory.{name}: contains NaN or inf")
        if np.any(np.diff(arrays["t"]) < 0):
            raise TrajectoryError("trajectory.t: must be non-decreasing")
        self.mode = mode
        self.window = int(window)
        self.min_speed = float(min_speed)
        self._n = n
        self._xa = arrays["x"]
        self._ya = arrays["y"]
        self._t = arrays["t"].tolist()
        self._x = arrays["x"].tolist()
        self._y = arrays["y"].tolist()
        self._theta = arrays["theta"].tolist()
        self._theta_u = np.unwrap(arrays["theta"]).tolist()
        self._v = arrays["v"].tolist()
        self._omega = arrays["omega"].tolist()
        self.reset()

    def reset(self) -> None:
        """Start again from the first way-point."""
        self.index = 0
        self.finished = self._n == 1

    def __len__(self) -> int:
        return self._n

    def select(self, pose, t: float) -> Reference:
        """The reference for the robot at ``pose`` at time ``t``.

        Parameters
        ----------
        pose
            Robot pose: object with ``x, y, theta`` or a sequence ``(x, y, theta)``
            (used by "nearest").
        t : float
            Time since the start of the trajectory [s] (used by "timed").

        Returns
        -------
        Reference
        """
        if self.mode == "timed":
            return self._timed(t)
        try:
            px, py = pose.x, pose.y
        except AttributeError:
            px, py = pose[0], pose[1]
        i = self.index
        j = i + self.window
        if j > self._n:
            j = self._n
        if j - i > 1:
            dx = self._xa[i:j] - px
            dy = self._ya[i:j] - py
            i += int((dx * dx + dy * dy).argmin())
            self.index = i
        last = i == self._n - 1
        self.finished = last
        v = self._v[i]
        if not last and v < self.min_speed:
            v = self.min_speed
        return Reference(self._x[i], self._y[i], self._theta[i], v, self._omega[i])

    def _timed(self, t: float) -> Reference:
        ts = self._t
        n = self._n
        if t >= ts[-1]:
            i = n - 1
            self.index = i
            self.finished = True
            return Reference(self._x[i], self._y[i], self._theta[i], self._v[i], self._omega[i])
        self.finished = False
        if t <= ts[0]:
            self.index = 0
            return Reference(self._x[0], self._y[0], self._theta[0], self._v[0], self._omega[0])
        i = bisect.bisect_right(ts, t, self.index if ts[self.index] <= t else 0) - 1
        self.index = i
        span = ts[i + 1] - ts[i]
        a = (t - ts[i]) / span if span > 0.0 else 1.0
        b = 1.0 - a
        th = self._theta_u
        return Reference(b * self._x[i] + a * self._x[i + 1], b * self._y[i] + a * self._y[i + 1],
                         wrap_angle(b * th[i] + a * th[i + 1]),
                         b * self._v[i] + a * self._v[i + 1],
                         b * self._omega[i] + a * self._omega[i + 1])

    def distance_to_path(self, pose) -> float:
        """Euclidean distance from ``pose`` to the nearest way-point (all of them) [m]."""
        try:
            px, py = pose.x, pose.y
        except AttributeError:
            px, py = pose[0], pose[1]
        return float(math.sqrt(((self._xa - px) ** 2 + (self._ya - py) ** 2).min()))
