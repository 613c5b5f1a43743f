"""Shared helpers of the runtime-controller tests: a plain-numpy unicycle loop."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from wmr_design.runtime import ReferenceSelector


def straight_trajectory(length: float = 10.0, speed: float = 0.1, spacing: float = 1e-3):
    """Way-points along +x from the origin, heading 0, constant speed."""
    s = np.arange(0.0, length + spacing / 2, spacing)
    return SimpleNamespace(t=s / speed, x=s, y=np.zeros_like(s), theta=np.zeros_like(s),
                           v=np.full_like(s, speed), omega=np.zeros_like(s))


def run_unicycle(controller, trajectory, pose0, duration: float, dt: float,
                 omega_sign: float = 1.0):
    """Close the loop of ``controller`` around an exact unicycle; return poses (n, 3).

    ``omega_sign = -1`` flips the correction (omega = omega_D + Delta omega_c).
    """
    sel = ReferenceSelector(trajectory, window=50)
    x, y, th = pose0
    out = np.empty((int(round(duration / dt)) + 1, 3))
    out[0] = pose0
    for n in range(1, out.shape[0]):
        ref = sel.select((x, y, th), n * dt)
        cmd = controller.step((x, y, th), ref)
        w = cmd.omega if omega_sign > 0 else ref.omega + controller.last.delta_omega
        x += cmd.v * math.cos(th) * dt
        y += cmd.v * math.sin(th) * dt
        th += w * dt
        out[n] = (x, y, th)
    return out
