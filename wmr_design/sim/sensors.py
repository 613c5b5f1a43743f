"""Sensor models of the closed-loop simulator: overhead camera and wheel encoders.

The high-level controller of the paper sees the robot through an overhead camera
(paper 2.1-2.2: 30 fps web-cam, red centroid marker, green heading marker) and,
between frames, through the wheel encoders read by the MCU (paper 3.1, N_l, N_r).
These classes model what those sensors report, not the true state:

- :class:`OverheadCamera`: a frame every ``1 / fps`` s, delivered ``latency`` s
  after capture; each marker centroid gets Gaussian noise (``centroid_noise_px``)
  and is quantised to the pixel grid of the default mapping (the image spans the
  arena, DESIGN.md); position = red centroid, heading = direction red -> green, both
  computed from the quantised pixel centroids as the detector does.
- :class:`WheelEncoders`: integer counts (``counts_per_wheel_rev``) of the wheel
  angles and the MCU's speed estimate: counts over a moving window
  (``speed_window``) or the time between time-stamped encoder edges (M/T method).
The HLC's pose estimate from these (odometry, latency-compensated camera resets) is
the robot PC's :class:`wmr_design.runtime.pose.PoseEstimator`, and the MCU's speed
estimators are :mod:`wmr_design.runtime.speed`'s.  With ``batch=n`` the camera and
the encoders measure n candidates at once (arrays of n).  The camera's noise is drawn
once per frame and shared by every candidate (one generator: each candidate sees what
the scalar run of that seed sees), or per candidate (a sequence of n generators, one
per lane: lane i draws exactly what the scalar camera of generator i draws, the four
centroid normals of each frame).

All randomness comes from a :class:`numpy.random.Generator` passed in, so a seed
fixes every measurement.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..config import Arena, CameraSettings, EncoderSettings, Markings
from ..runtime.ops import ops_for
from ..runtime.pose import SensorError
from ..runtime.speed import EdgeTimingSpeed, WindowSpeed

__all__ = ["SensorError", "OverheadCamera", "WheelEncoders"]

_TWO_PI = 2.0 * math.pi


class OverheadCamera:
    """The overhead camera as a pose sensor (paper 2.1-2.2).

    Parameters
    ----------
    camera : CameraSettings
        Frame rate, latency, image size and centroid noise.
    arena : Arena
        The floor rectangle the image spans (default mapping, DESIGN.md).
    markings : Markings
        Offset of the green heading marker ahead of the red centroid marker.
    rng : numpy.random.Generator or sequence of them
        Source of the centroid noise; with ``batch=n`` a sequence of n generators gives
        each candidate its own noise (candidate i's that of the scalar camera on
        generator i).
    dt : float
        Simulation step [s]; frames are captured on the step nearest to k / fps
        and delivered ``round(latency / dt)`` steps later.

    Notes
    -----
    The pixel model: world (x, y) maps to image (u, v) = (x * width / W,
    (H - y) * height / H) with v downward.  A centroid is reported as the centre
    of the grid cell of step q = ``camera.centroid_quantum_px`` that contains its
    noisy position, ``(floor(u / q) + 0.5) q``.  The default, 0.008 px noise on a
    q = 0.113 px grid, is fitted to our detector by
    :mod:`wmr_design.experiments.camera_fit` (the preset ``fitted-camera``; a
    centroid averaged over a disc's pixels is finer than a pixel).  With q = 1 px
    (the quantisation the brief names, the preset ``pessimistic-camera``) position is
    quantised to 3.0 m / 640 = 4.7 mm and the heading, taken from two centroids
    ``green_offset`` (10.7 px by default) apart, to several degrees: the coarse end of
    what a blob detector does.
    """

    def __init__(self, camera: CameraSettings, arena: Arena, markings: Markings,
                 rng: np.random.Generator | Sequence[np.random.Generator], dt: float,
                 batch: int | None = None) -> None:
        period = 1.0 / camera.fps
        if period < dt:
            raise SensorError(f"camera frame period {period:g} s is shorter than the simulation "
                              f"step {dt:g} s; lower camera.fps or the step")
        self.sx = camera.width / arena.width
        self.sy = camera.height / arena.height
        self.height_m = arena.height
        self.offset = markings.green_offset
        self.noise = camera.centroid_noise_px
        self.quantum = camera.centroid_quantum_px
        self.period = period
        self.dt = dt
        self.latency_steps = int(round(camera.latency / dt))
        self._lanes: list[np.random.Generator] | None = None
        if isinstance(rng, np.random.Generator):
            self._rng = rng
        else:
            lanes = list(rng)
            if batch is None or len(lanes) != batch:
                raise SensorError(f"rng: one generator per candidate takes batch={len(lanes)}, "
                                  f"got batch={batch!r}")
            self._rng, self._lanes = lanes[0], lanes
        self.ops = ops_for(batch)

    def capture_steps(self, n_steps: int) -> np.ndarray:
        """Indices of the simulation steps (0 .. n_steps - 1) on which a frame is captured."""
        n_frames = int(math.floor((n_steps - 1) * self.dt / self.period + 1e-9)) + 1
        steps = np.rint(np.arange(n_frames) * self.period / self.dt).astype(np.int64)
        return steps[steps < n_steps]

    def measure(self, x: Any, y: Any, theta: Any) -> tuple[Any, Any, Any]:
        """One frame's pose measurement of the true pose ``(x, y, theta)``.

        Returns
        -------
        tuple
            ``(x, y, theta)`` as the detector reports it: the red centroid's pixel
            mapped back to metres, and the heading of the red -> green pixel vector.
        """
        xp = self.ops
        gx = x + self.offset * xp.cos(theta)
        gy = y + self.offset * xp.sin(theta)
        n: Any = (0.0, 0.0, 0.0, 0.0)
        if self.noise > 0.0:
            if self._lanes is None:
                n = self._rng.normal(0.0, self.noise, 4)
            else:       # row j: centroid coordinate j of every lane, as each lane's draw
                n = np.stack([g.normal(0.0, self.noise, 4) for g in self._lanes], axis=1)
        q = self.quantum
        ur = (xp.floor((x * self.sx + n[0]) / q) + 0.5) * q
        vr = (xp.floor(((self.height_m - y) * self.sy + n[1]) / q) + 0.5) * q
        ug = (xp.floor((gx * self.sx + n[2]) / q) + 0.5) * q
        vg = (xp.floor(((self.height_m - gy) * self.sy + n[3]) / q) + 0.5) * q
        xm = ur / self.sx
        ym = self.height_m - vr / self.sy
        heading = xp.atan2(-(vg - vr) / self.sy, (ug - ur) / self.sx)
        return xm, ym, heading


class WheelEncoders:
    """Quadrature wheel encoders and the MCU's speed estimate (paper 3.1).

    Parameters
    ----------
    encoder : EncoderSettings
        Counts per wheel revolution, the speed-estimate window and the estimator.
    dt : float
        Sampling period of the MCU [s] (the LLC's T_s).

    Notes
    -----
    The true wheel angles are integrated from the wheel speeds by the trapezoidal
    rule; a count is ``floor(angle * counts_per_wheel_rev / 2 pi)``.  Two speed
    estimators (``encoder.estimator``):

    - "window": ``(c[n] - c[n - W]) * 2 pi / (counts_per_wheel_rev * W dt)`` with
      ``W = round(speed_window / dt)`` samples (fewer while the window fills).
      With the defaults one count is 2.7 mrad and the speed resolution 1.36 rad/s.
    - "edge_timing" (M/T method): every count change is an edge, time-stamped by
      an input-capture timer.  Inside a sample the angle is taken linear in time
      (the trapezoidal increment spread evenly), so the edge of count level j is at
      ``t_k + dt (j - a_0) / (a_1 - a_0)`` (angles in counts), quantised down to
      ``timer_resolution``.  The estimate at the end of a sample is ``(c_b - c_a) *
      2 pi / (counts_per_wheel_rev (t_b - t_a))`` over the first edge a and the
      last edge b inside the last ``speed_window``; with fewer than two edges
      inside it, over the last two edges; 0 when the last edge is more than
      ``standstill_timeout`` old or fewer than two edges were seen.  With
      ``edge_decay`` the estimate is bounded by one count over the time surely
      without an edge since the last one (its age less one timer tick), so a
      slowing wheel shows before its next edge; without it the estimate is held
      between edges.
    """

    def __init__(self, encoder: EncoderSettings, dt: float, batch: int | None = None) -> None:
        self.rad_per_count = _TWO_PI / encoder.counts_per_wheel_rev
        self.counts_per_rad = encoder.counts_per_wheel_rev / _TWO_PI
        self.window = max(1, int(round(encoder.speed_window / dt)))
        self.estimator = encoder.estimator
        if batch is not None and self.estimator != "window":
            raise SensorError(f"encoder.estimator = {self.estimator!r}: the batched encoders "
                              "model only the 'window' estimator; run the scalar loop")
        self._encoder = encoder
        self.ops = ops_for(batch)
        self.dt = dt
        self.reset()

    def reset(self, omega_l: float = 0.0, omega_r: float = 0.0) -> None:
        """Zero the angles and counts; ``omega_*`` are the wheel speeds at the start."""
        self.angle_l: Any = 0.0
        self.angle_r: Any = 0.0
        self.prev_l: Any = omega_l
        self.prev_r: Any = omega_r
        self.count_l: Any = 0
        self.count_r: Any = 0
        self._k = 0
        self._speed = WindowSpeed(self.rad_per_count, self.window, self.dt)
        if self.estimator == "edge_timing":
            self._timer_l = EdgeTimingSpeed(self._encoder, self.dt)
            self._timer_r = EdgeTimingSpeed(self._encoder, self.dt)

    def step(self, omega_l: Any, omega_r: Any) -> tuple[Any, Any, Any, Any]:
        """Advance one sample with the true wheel speeds at its end.

        Returns
        -------
        n_l, n_r : float
            Estimated wheel speeds [rad/s] (the MCU's N_l, N_r).
        d_l, d_r : int
            Count increments during this sample (odometry input).
        """
        h = 0.5 * self.dt
        a0_l, a0_r = self.angle_l, self.angle_r
        self.angle_l = a0_l + h * (self.prev_l + omega_l)
        self.angle_r = a0_r + h * (self.prev_r + omega_r)
        self.prev_l, self.prev_r = omega_l, omega_r
        floor = self.ops.floor
        cl = floor(self.angle_l * self.counts_per_rad)
        cr = floor(self.angle_r * self.counts_per_rad)
        c0_l, c0_r = self.count_l, self.count_r
        d_l, d_r = cl - c0_l, cr - c0_r
        self.count_l, self.count_r = cl, cr
        if self.estimator == "edge_timing":
            k, cpr = self._k, self.counts_per_rad
            self._k = k + 1
            return (self._timer_l.update(k, a0_l * cpr, self.angle_l * cpr, c0_l, cl),
                    self._timer_r.update(k, a0_r * cpr, self.angle_r * cpr, c0_r, cr), d_l, d_r)
        n_l, n_r = self._speed.step(cl, cr)
        return n_l, n_r, d_l, d_r
