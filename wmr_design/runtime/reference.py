"""Reference (desired posture q_d of eq 1 with its velocities) selected from a trajectory.

A *trajectory* is any object with equal-length one-dimensional arrays ``t, x, y,
theta, v, omega`` (time [s], way-point position [m], heading [rad], the velocity
profile v_D [m/s] and omega_D [rad/s]); the planner's ``Trajectory`` is one, but
this module does not import the planner.

Two modes (DESIGN.md, "Reference point"):

``"nearest"`` (default)
    The paper's robot "returns to the nearest desired way-point".  *Nearest* is
    measured in pose space, so that it also works where the planner turns the robot
    in place (all the way-points of such a turn share one position and differ only
    in heading): the distance from the robot q_r to way-point q_i is

    .. math::

        d_i^2 = (x_r - x_i)^2 + (y_r - y_i)^2 + \\left(\\ell\\,(\\theta_r - \\theta_i)\\right)^2,

    with the heading difference taken on the unwrapped way-point headings (the
    robot's heading is unwrapped next to the current way-point's) and the length
    scale :math:`\\ell` = ``heading_scale``, by default the half-track L of eq 4: a
    rotation by :math:`\\Delta\\theta` on the spot moves each wheel by
    :math:`L |\\Delta\\theta|`, a translation by :math:`|\\Delta p|` moves both by
    :math:`|\\Delta p|`, so d_i is the wheel travel that separates the two postures.
    On a straight segment the heading term is the same for every way-point and the
    choice is the position-nearest one, as before.  The search covers the
    ``window`` way-points at and ahead of the last one used, so progress is
    monotone and a step costs O(window), not O(N); of equally near way-points the
    farthest along is taken (a dwell or a repeated way-point is passed, never
    waited at).  Its theta, v_D and omega_D come from the trajectory.

    A profile that starts at rest would never move the robot (v_D = omega_D = 0 at
    the nearest way-point forever), so until the last way-point the velocity of the
    way-point's *motion* is raised to a creep value.  A way-point moves the robot
    by the step to the next distinct way-point; the step is a *turn* when its
    rotation dominates in wheel travel (:math:`\\ell |\\Delta\\theta| > |\\Delta p|`,
    i.e. for :math:`\\ell = L` the centre of rotation lies between the wheels) and a
    *drive* otherwise.  Drives get :math:`|v_D| \\ge` ``min_speed`` along the step,
    turns :math:`|\\omega_D| \\ge` ``min_speed`` / :math:`\\ell` in the turn's
    direction (for :math:`\\ell = L` the same wheel creep speed) with v_D left as
    it is, so an in-place turn is turned, not crept through.  At the last way-point
    (the goal at rest) nothing is raised and ``finished`` becomes True; since the
    search is nearest-first, that happens once the robot reaches or passes the goal.
``"timed"``
    q_d(t) from the timing law: linear interpolation of the trajectory at time t
    (theta interpolated on the unwrapped heading), held at the end points.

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

A quarter turn on the spot is followed by the robot's heading:

>>> a = np.linspace(0.0, np.pi / 2, 11)
>>> turn = SimpleNamespace(t=a, x=0 * a, y=0 * a, theta=a, v=0 * a, omega=0 * a + 1.0)
>>> sel = ReferenceSelector(turn, heading_scale=0.06)
>>> round(sel.select((0.0, 0.0, 0.8), 0.0).theta, 4), sel.index     # a[5] = pi / 4
(0.7854, 5)
"""

from __future__ import annotations

import bisect
import math
from typing import Any, NamedTuple

import numpy as np

from ..config import Geometry
from .ops import ARRAY, Ops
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
    index : int
        The way-point it was selected at ("timed": the last one at or before t), so a
        controller can preview the trajectory from there; -1 for a reference that is
        not on a trajectory (the step test's).
    """

    x: float
    y: float
    theta: float
    v: float
    omega: float
    index: int = -1  # type: ignore[assignment]  # a field, not tuple.index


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
        "nearest": least |v_D| on a drive and, divided by ``heading_scale``, least
        |omega_D| in a turn, before the last way-point [m/s]; 0 disables.
    heading_scale : float, optional
        Length that weighs a heading difference against a position difference in
        "nearest" mode [m] (per rad); default the half-track L of the default
        :class:`~wmr_design.config.Geometry` (use :meth:`from_config` for another
        robot's).
    batch : int, optional
        Select for n candidates at once: poses are arrays of n and "nearest" keeps
        one index per candidate (the same choice as n selectors, one per candidate);
        "timed" does not depend on the pose and returns one reference for all.

    Attributes
    ----------
    index : int or ndarray of int
        The way-point last used ("nearest") or the last one at or before t ("timed").
    finished : bool
        "nearest": the last way-point has been selected; "timed": t >= t[-1].
    min_turn_rate : float
        ``min_speed / heading_scale`` [rad/s].

    Raises
    ------
    TrajectoryError
        On a missing field, unequal lengths, an empty trajectory, decreasing t, or a
        bad ``mode``, ``window``, ``min_speed`` or ``heading_scale``.
    """

    index: Any          # int, or an int array of n for a batch
    finished: Any       # bool, or a bool array of n

    def __init__(self, trajectory: Any, mode: str = "nearest", *, window: int = 50,
                 min_speed: float = 0.0, heading_scale: float | None = None,
                 batch: int | None = None) -> None:
        if mode not in ("nearest", "timed"):
            raise TrajectoryError(f"mode: expected 'nearest' or 'timed', got {mode!r}")
        if int(window) < 1:
            raise TrajectoryError(f"window: expected an integer >= 1, got {window!r}")
        if not min_speed >= 0.0:
            raise TrajectoryError(f"min_speed: expected a number >= 0, got {min_speed!r}")
        scale = Geometry().half_track if heading_scale is None else heading_scale
        if not (math.isfinite(scale) and scale > 0.0):
            raise TrajectoryError(f"heading_scale: expected a length > 0 [m], "
                                  f"got {heading_scale!r}")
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
        self.heading_scale = float(scale)
        self.min_turn_rate = self.min_speed / self.heading_scale
        self._n = n
        theta_u = np.unwrap(arrays["theta"])
        # way-points as pose-space points (x, y, scale * unwrapped theta), one per column
        self._pts = np.stack([arrays["x"], arrays["y"], self.heading_scale * theta_u])
        self._xa, self._ya = self._pts[0], self._pts[1]
        self._q = np.zeros((3, 1))          # the robot's point, reused by every select
        self._t = arrays["t"].tolist()
        self._x = arrays["x"].tolist()
        self._y = arrays["y"].tolist()
        self._theta = arrays["theta"].tolist()
        self._theta_u = theta_u.tolist()
        self._v = arrays["v"].tolist()
        self._omega = arrays["omega"].tolist()
        self._v_near, self._omega_near = self._creep(arrays, theta_u)
        self.batch = None if batch is None or mode == "timed" else int(batch)
        if self.batch is not None:
            self._arrays = {name: np.asarray(getattr(self, f"_{name}"), dtype=float) for name in
                            ("x", "y", "theta", "theta_u", "v_near", "omega_near")}
            self._offsets = np.arange(self.window)
        self.reset()

    @classmethod
    def from_config(cls, trajectory: Any, config: Any, mode: str | None = None,
                    batch: int | None = None) -> ReferenceSelector:
        """The selector of ``config``: ``hlc.reference_*`` and L = ``geometry.half_track``.

        ``mode`` overrides ``config.hlc.reference_mode``.
        """
        hl = config.hlc
        return cls(trajectory, hl.reference_mode if mode is None else mode,
                   window=hl.reference_window, min_speed=hl.reference_min_speed,
                   heading_scale=config.geometry.half_track, batch=batch)

    def _creep(self, arrays: Any, theta_u: np.ndarray) -> tuple[list[Any], list[Any]]:
        """v_D and omega_D of "nearest" mode, raised to the creep values (module docstring)."""
        v, omega = arrays["v"].copy(), arrays["omega"].copy()
        n = self._n
        if n == 1 or self.min_speed == 0.0:
            return v.tolist(), omega.tolist()
        dx, dy, dth = np.diff(arrays["x"]), np.diff(arrays["y"]), np.diff(theta_u)
        # each way-point moves by its step to the next distinct way-point
        still = (dx == 0.0) & (dy == 0.0) & (dth == 0.0)
        nxt = np.minimum.accumulate(np.where(still, n - 2, np.arange(n - 1))[::-1])[::-1]
        dx, dy, dth = dx[nxt], dy[nxt], dth[nxt]
        turn = self.heading_scale * np.abs(dth) > np.hypot(dx, dy)
        th = arrays["theta"][:-1]
        forward = np.where(dx * np.cos(th) + dy * np.sin(th) < 0.0, -1.0, 1.0)
        vi, wi = v[:-1], omega[:-1]
        slow = ~turn & (np.abs(vi) < self.min_speed)
        vi[slow] = forward[slow] * self.min_speed
        slow = turn & (np.abs(wi) < self.min_turn_rate)
        wi[slow] = np.sign(dth[slow]) * self.min_turn_rate
        return v.tolist(), omega.tolist()

    def reset(self) -> None:
        """Start again from the first way-point."""
        if self.batch is not None:
            self.index = np.zeros(self.batch, dtype=np.intp)
            self.finished = np.full(self.batch, self._n == 1)
            return
        self.index = 0
        self.finished = self._n == 1

    def __len__(self) -> int:
        return self._n

    def select(self, pose: Any, t: float) -> Reference:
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
        if self.batch is not None:
            return self._nearest_batch(pose)
        try:
            px, py, pth = pose.x, pose.y, pose.theta
        except AttributeError:
            px, py, pth = pose[0], pose[1], pose[2]
        i = self.index
        j = i + self.window
        if j > self._n:
            j = self._n
        if j - i > 1:
            q = self._q
            q[0, 0] = px
            q[1, 0] = py
            # the robot's heading, unwrapped next to way-point i, in units of length
            q[2, 0] = self.heading_scale * (self._theta_u[i] + wrap_angle(pth - self._theta_u[i]))
            d = self._pts[:, i:j] - q
            d *= d
            i = j - 1 - int(d.sum(0)[::-1].argmin())   # ties: the farthest along
            self.index = i
        self.finished = i == self._n - 1
        return Reference(self._x[i], self._y[i], self._theta[i], self._v_near[i],
                         self._omega_near[i], i)

    def _nearest_batch(self, pose: Any) -> Reference:
        """"nearest" for arrays of candidates: the arithmetic of :meth:`select`, each
        candidate's window padded to ``window`` way-points (the padding never wins)."""
        px, py, pth = pose
        a = self._arrays
        n = self._n
        i = self.index
        cols = i[:, None] + self._offsets
        pad = cols >= n
        cols = np.minimum(cols, n - 1)
        th_i = a["theta_u"][i]
        q2 = self.heading_scale * (th_i + ARRAY.wrap_fast(pth - th_i))
        dx = self._pts[0][cols] - px[:, None]
        dy = self._pts[1][cols] - py[:, None]
        dt = self._pts[2][cols] - q2[:, None]
        dist = dx * dx + dy * dy + dt * dt
        dist[pad] = np.inf
        # ties: the farthest along (argmin over the reversed window)
        i = i + (self.window - 1) - np.argmin(dist[:, ::-1], axis=1)
        self.index = i
        self.finished = i == n - 1
        return Reference(a["x"][i], a["y"][i], a["theta"][i], a["v_near"][i],
                         a["omega_near"][i], i)

    #: Columns of :meth:`window_table`.
    WINDOW_COLUMNS = ("x", "y", "heading", "theta_u", "theta", "v", "omega", "last", "pad")

    def window_table(self) -> np.ndarray:
        """The way-points as rows for :meth:`select_rows`, shape (n + window - 1, 9).

        Columns :attr:`WINDOW_COLUMNS`: position, L times the unwrapped heading (the
        pose-space coordinate searched), the unwrapped and the plain heading, "nearest"
        mode's v_D and omega_D, 1.0 on the last way-point, and ``window - 1`` rows of
        padding (``pad`` = 1.0) at the end, so ``window`` rows start at every index (the
        compiled loop, :mod:`wmr_design.sim.traced`, hands them to :meth:`select_rows`).
        """
        n, w = self._n, self.window
        table = np.zeros((n + w - 1, len(self.WINDOW_COLUMNS)))
        table[:n, 0], table[:n, 1], table[:n, 2] = self._pts
        table[:n, 3] = self._theta_u
        table[:n, 4] = self._theta
        table[:n, 5] = self._v_near
        table[:n, 6] = self._omega_near
        table[n - 1, 7] = 1.0
        table[n:, 8] = 1.0
        table[n:, :4] = table[n - 1, :4]          # finite, never chosen
        return table

    def select_rows(self, rows: Any, index: Any, pose: Any, xp: Ops) -> tuple[Any, Any, Any]:
        """"nearest" :meth:`select` on the ``window`` rows of :meth:`window_table` from
        way-point ``index`` on, in the arithmetic of ``xp`` (:mod:`~wmr_design.runtime.ops`):
        the same distances, and ties to the farthest along; a padding row never wins.

        Returns
        -------
        reference, index, finished
            The reference (its ``index`` field -1), the new index (a float holding an
            integer) and 1.0 if it is the last way-point, else 0.0.
        """
        px, py, pth = pose
        th_i = rows[0][3]
        q2 = self.heading_scale * (th_i + xp.wrap_fast(pth - th_i))
        best = best_m = None
        for m in range(len(rows) - 1, -1, -1):     # from the farthest: ties stay there
            r = rows[m]
            dx = r[0] - px
            dy = r[1] - py
            dt = r[2] - q2
            d = xp.where(r[8] != 0.0, math.inf, dx * dx + dy * dy + dt * dt)
            if best is None:
                best, best_m = d, float(m)
                continue
            closer = d < best
            best = xp.where(closer, d, best)
            best_m = xp.where(closer, float(m), best_m)
        picked = [rows[0][c] for c in (0, 1, 4, 5, 6, 7)]
        for m in range(1, len(rows)):
            hit = best_m == float(m)
            picked = [xp.where(hit, rows[m][c], v) for c, v in zip((0, 1, 4, 5, 6, 7), picked)]
        x, y, theta, v, omega, last = picked
        return Reference(x, y, theta, v, omega, -1), index + best_m, last

    def _timed(self, t: float) -> Reference:
        ts = self._t
        n = self._n
        if t >= ts[-1]:
            i = n - 1
            self.index = i
            self.finished = True
            return Reference(self._x[i], self._y[i], self._theta[i], self._v[i], self._omega[i],
                             i)
        self.finished = False
        if t <= ts[0]:
            self.index = 0
            return Reference(self._x[0], self._y[0], self._theta[0], self._v[0], self._omega[0],
                             0)
        i = bisect.bisect_right(ts, t, self.index if ts[self.index] <= t else 0) - 1
        self.index = i
        span = ts[i + 1] - ts[i]
        a = (t - ts[i]) / span if span > 0.0 else 1.0
        b = 1.0 - a
        th = self._theta_u
        return Reference(b * self._x[i] + a * self._x[i + 1], b * self._y[i] + a * self._y[i + 1],
                         wrap_angle(b * th[i] + a * th[i + 1]),
                         b * self._v[i] + a * self._v[i + 1],
                         b * self._omega[i] + a * self._omega[i + 1], i)

    def distance_to_path(self, pose: Any) -> float:
        """Euclidean distance from ``pose`` to the nearest way-point (all of them) [m]."""
        try:
            px, py = pose.x, pose.y
        except AttributeError:
            px, py = pose[0], pose[1]
        return float(math.sqrt(((self._xa - px) ** 2 + (self._ya - py) ** 2).min()))
