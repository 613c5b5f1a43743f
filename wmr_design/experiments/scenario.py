"""The default path of the paper's tests and the high-level controllers by name.

The path is planned on the scenario (grown obstacles, visibility graph, A*;
:func:`wmr_design.planning.astar.plan_path`) and timed by
:func:`wmr_design.planning.trajectory.build_trajectory` (turning in place at the
vertices).  Controllers, by their registry names (:mod:`wmr_design.runtime.registry`):
``"fixed-pd"`` (Table 1 gains, fixed), ``"aft-pd"`` (Table 1 gains scaled by the
LS-adapted fuzzy tuners) and ``"pso-pd"`` (the gains of the PSO tuning of
:mod:`.pso_tuning`); all use the configured fusion (``hlc.adaptive_fusion``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, Scenario, default_scenario

__all__ = ["PAPER_CONTROLLERS", "TRACKING_CONTROLLERS", "ExperimentError", "default_trajectory",
           "make_controller", "tracking_controller_name",
           "diagnostic_config", "llc_drives_straight", "displaced_path_start", "planned_path"]

#: The controllers of the paper's tests, by registry name.
PAPER_CONTROLLERS = ("fixed-pd", "pso-pd", "aft-pd")
#: Every tracking controller the experiments run: the paper's and those beyond it.
TRACKING_CONTROLLERS = PAPER_CONTROLLERS + ("kanayama", "pure-pursuit", "nmpc")


class ExperimentError(ValueError):
    """An experiment was asked for an unknown controller or inconsistent inputs."""


def default_trajectory(config: Config, scenario: Scenario | None = None) -> Any:
    """The planned, timed trajectory of ``scenario`` (default: the built-in scenario).

    The robot starts at the scenario's start pose; the trajectory first turns it
    in place to the first segment.  The path is :func:`planned_path`'s.
    """
    from ..planning.trajectory import build_trajectory

    scenario = default_scenario() if scenario is None else scenario
    return build_trajectory(planned_path(scenario, config), config,
                            initial_heading=scenario.start.theta)


def planned_path(scenario: Scenario, config: Config) -> np.ndarray:
    """``plan_path(scenario, config=config).path``, cached on disk (the cache directory of
    the compiled libraries) under the scenario, the configuration and the planner's
    source, so a command that only simulates does not plan (nor import networkx) again."""
    from ..config.paths import cache_dir

    root = Path(__file__).resolve().parents[1] / "planning"
    h = hashlib.sha256(f"{scenario!r}\n{config!r}".encode())
    for source in sorted(root.glob("*.py")):
        h.update(source.name.encode() + b"\0" + source.read_bytes())
    entry = cache_dir() / f"path_{h.hexdigest()[:20]}.npy"
    try:
        return np.load(entry)
    except (OSError, ValueError):
        pass
    from ..planning.astar import plan_path

    path = np.asarray(plan_path(scenario, config=config).path, dtype=float)
    entry.parent.mkdir(parents=True, exist_ok=True)
    partial = entry.with_suffix(f".{os.getpid()}.tmp.npy")
    np.save(partial, path)
    os.replace(partial, entry)                 # atomic: never a half-written entry
    return path


def tracking_controller_name(name: str) -> str:
    """The registry name of tracking controller ``name`` (old spellings accepted with a
    warning).

    Raises
    ------
    ExperimentError
        ``name`` is not a controller, or not one of :data:`TRACKING_CONTROLLERS`.
    """
    from ..runtime.registry import ControllerNameError, controller_name

    try:
        canonical = controller_name(name)
    except ControllerNameError as exc:
        raise ExperimentError(str(exc)) from None
    if canonical not in TRACKING_CONTROLLERS:
        raise ExperimentError(f"controller: expected one of {', '.join(TRACKING_CONTROLLERS)}, "
                              f"got {name!r}")
    return canonical


def make_controller(name: str, config: Config, *, pso_gains: Any = None,
                    adaptive_fusion: bool | None = None, trajectory: Any = None,
                    scenario: Scenario | None = None) -> Any:
    """A fresh runtime high-level controller by its registry name.

    Parameters
    ----------
    name : str
        One of :data:`TRACKING_CONTROLLERS` (old spellings accepted with a warning).
    config : Config
    pso_gains : optional
        Required for ``"pso-pd"``: three (kp, kd) pairs (``PSOTuningResult.gains``).
    adaptive_fusion : bool, optional
        Override ``config.hlc.adaptive_fusion`` (the PD controllers).
    trajectory : optional
        The trajectory to track: required by ``"pure-pursuit"`` (its path), previewed
        by ``"nmpc"`` (without one it holds the reference it is given), accepted by all.
    scenario : Scenario, optional
        The scenario the trajectory was planned on: its obstacles feed pure pursuit's
        proximity heuristic (without one that heuristic is off).
    """
    from ..runtime.hlc import AFTPD, PSOPD, FixedPD
    from ..runtime.registry import controller_info

    name = tracking_controller_name(name)
    if name == "fixed-pd":
        return FixedPD.from_config(config, adaptive_fusion=adaptive_fusion)
    if name == "aft-pd":
        return AFTPD.from_config(config, adaptive_fusion=adaptive_fusion)
    if name == "pso-pd":
        if pso_gains is None:
            raise ExperimentError("pso-pd needs the PSO-tuned gains: run "
                                  "wmr_design.experiments.pso_tuning.pso_tuning(config) first")
        return PSOPD.from_config(config, gains=pso_gains, adaptive_fusion=adaptive_fusion)
    cls = controller_info(name).cls
    if name != "pure-pursuit":          # Kanayama, NMPC (None: a constant reference)
        return cls.from_config(config, trajectory)
    if trajectory is None:
        raise ExperimentError("pure-pursuit follows the planned path: pass trajectory=")
    obstacles = () if scenario is None else [o.points for o in scenario.obstacles]
    return cls.from_config(config, trajectory, obstacles)


def diagnostic_config(config: Config) -> Config:
    """``config`` with PI_offset off: a diagnostic, not the paper's configuration.

    With PI_offset's output added to the wheel errors (``llc.offset_output =
    "error"``, eq 26 as printed) and the Table 5 gains, the simulated LLC chatters
    at the sampling rate and the robot hardly moves; the report then runs the path
    experiments a second time without PI_offset, labelled as such, so the
    high-level controllers can still be compared (see :func:`llc_drives_straight`).
    """
    import dataclasses

    return dataclasses.replace(config, llc=dataclasses.replace(config.llc, use_offset=False))


def llc_drives_straight(config: Config, tolerance: float = 0.1) -> bool:
    """Whether the configured LLC holds Table 6's straight run: both wheels within
    ``tolerance`` (relative) of ``sim.straight_wheel_speed`` over the second second."""
    import numpy as np

    from ..sim.closed_loop import make_llc, run_loop

    w = config.sim.straight_wheel_speed
    rec = run_loop(config, (0.3, 1.2, 0.0), 2001,
                   command=(w * config.geometry.wheel_radius, 0.0), llc=make_llc(config))
    s = rec.series
    late = s["t"] >= 1.0
    return all(abs(np.mean(s[k][late]) - w) <= tolerance * abs(w) for k in ("omega_l", "omega_r"))


def displaced_path_start(config: Config, trajectory: Any) -> tuple[float, float, float]:
    """Fig 16's start: the first way-point moved ``disturbance.initial_offset`` to the
    left of the first segment's direction, with the trajectory's initial heading."""
    import math

    import numpy as np

    from ..sim.disturbances import displaced_start

    p = np.asarray(trajectory.path, float)
    heading = math.atan2(p[1, 1] - p[0, 1], p[1, 0] - p[0, 0]) if len(p) > 1 else 0.0
    x, y, _ = displaced_start(p[0, 0], p[0, 1], heading, config.disturbance.initial_offset)
    return x, y, float(trajectory.theta[0])
