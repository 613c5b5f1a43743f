"""Seeded disturbances of the paper's tests (section 4): cases A, B, C and Fig 16.

- Case A: nominal.
- Case B: a 0.25 kg payload; it changes the dynamics through the model parameters
  (``robot_model(config).params(payload=True)``), never as a bias on an output.
- Case C: bounded perturbations of the angular-velocity command, uniform in
  ``[-perturbation_bound, perturbation_bound]`` rad/s and held for
  ``perturbation_hold`` s each (:func:`angular_perturbation`).
- Fig 16: the robot starts displaced sideways from the path start
  (:func:`displaced_start`).

Random streams are derived from one seed by name (:func:`stream`), so the
perturbation sequence of a seed is the same whatever the controller or the sensor
noise draws: AFT-PD and PSO-PD face identical disturbances.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from ..config import DisturbanceSettings

__all__ = ["CASES", "DisturbanceError", "stream", "angular_perturbation", "displaced_start"]

#: The paper's test cases (section 4).
CASES = ("A", "B", "C")


class DisturbanceError(ValueError):
    """An unknown test case or an inconsistent disturbance request."""


def check_case(case: str) -> str:
    """Return ``case`` upper-cased if it is one of :data:`CASES`, else raise."""
    c = str(case).upper()
    if c not in CASES:
        raise DisturbanceError(f"case: expected one of {', '.join(CASES)}, got {case!r}")
    return c


def stream(seed: int, name: str) -> np.random.Generator:
    """An independent random generator for the purpose ``name`` under ``seed``.

    Examples
    --------
    >>> float(stream(1, "camera").random()) == float(stream(1, "camera").random())
    True
    >>> float(stream(1, "camera").random()) == float(stream(1, "case C").random())
    False
    """
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))


def angular_perturbation(settings: DisturbanceSettings, n_steps: int, dt: float,
                         rng: np.random.Generator) -> np.ndarray:
    """Case C: the perturbation added to omega_c at each of ``n_steps`` samples [rad/s].

    Piecewise constant: a new value uniform in ``[-bound, bound]`` every
    ``perturbation_hold`` s (``round(hold / dt)`` samples).
    """
    hold = max(1, int(round(settings.perturbation_hold / dt)))
    n_values = -(-n_steps // hold)
    b = settings.perturbation_bound
    values = rng.uniform(-b, b, n_values)
    return np.repeat(values, hold)[:n_steps]


def displaced_start(x: float, y: float, theta: float, offset: float) -> tuple[float, float, float]:
    """Fig 16: the start pose moved ``offset`` m to the left of the heading ``theta``
    (to the right for a negative offset), heading unchanged.

    Examples
    --------
    >>> tuple(round(v, 12) for v in displaced_start(1.0, 1.0, 0.0, 0.1))
    (1.0, 1.1, 0.0)
    """
    return x - offset * math.sin(theta), y + offset * math.cos(theta), theta
