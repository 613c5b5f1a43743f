"""The AFT-PD design parameters the paper leaves open: sensitivity and PSO tuning.

The paper gives AFT-PD's rule bases (Tables 2-4) and Table 1's gains, but not
the numbers that make them act: the scales that normalise the fuzzy inputs, the
gain range the tuner output spans around Table 1, the scale of the fusion tuner
(whose Table 4 gives k = 0 inside +-``fusion_error_scale`` / 2 on the path: a
deadband where only the heading is corrected) and the time constant and step
(``adaptation_gain``) of the least squares' reference-model target.  All are
configuration fields (:data:`PARAMETERS` names them); this module measures what
they do.

Cost of one parameter set (the PSO minimises it; 2 for the configured defaults):

.. math::

    J = \\frac{J_{path}}{J_{path,0}} + \\frac{J_{step}}{J_{step,0}}

with J_path = mean (e_x^2 + e_y^2) of eq 5 over ``duration`` s of the default
path from Fig 16's displaced start (the recovery the position loops and the
fusion govern), J_step = mean e_theta^2 of Table 7's 1.0 rad step (the heading
loop), each divided by its value for ``config``'s own parameters: the two tests
weigh equally, and J < 2 means better than as configured.  As for the PSO-PD
gains (:mod:`.pso_tuning`), the tuning runs see the sensor noise of
:func:`~wmr_design.experiments.pso_tuning.tuning_noise_seed`, not the noise of the
runs they are judged on.

The PSO (eq 7-10, :func:`wmr_design.runtime.pso.pso_minimize`) searches
log10 of every parameter within :data:`PARAMETERS`' bounds (they span decades),
starting one particle at the configured values, and costs each distinct position
once (the runs are deterministic, their noise seeded; ``n_distinct`` counts the runs
made); the result is "PSO-optimal
AFT-PD" in the paper's sense of PSO-optimal, usable as a configuration
(:attr:`AFTTuningResult.config`), a controller (:meth:`~AFTTuningResult.controller`)
or a controller file (:meth:`~AFTTuningResult.save`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any
from collections.abc import Sequence

import numpy as np

from ..config import Config
from .scenario import ExperimentError

__all__ = ["Parameter", "PARAMETERS", "parameter_values", "with_parameters", "aft_costs",
           "AFTCost", "SweepResult", "sensitivity", "AFTTuningResult", "pso_aft_tuning",
           "aft_cache_path", "store_tuned", "tuned_aft_config"]


@dataclass(frozen=True)
class Parameter:
    """One open design parameter: where it lives in the configuration and its range.

    Attributes
    ----------
    name : str
        Field name (unique over :data:`PARAMETERS`).
    group : str
        ``"fuzzy"`` (``hlc.fuzzy``) or ``"least_squares"`` (``hlc.least_squares``).
    low, high : float
        Bounds of the sweep and of the PSO (> 0; searched in log10).
    unit : str
    """

    name: str
    group: str
    low: float
    high: float
    unit: str

    def get(self, config: Config) -> float:
        """The parameter's value in ``config``."""
        return float(getattr(getattr(config.hlc, self.group), self.name))


#: The open parameters and their ranges: a decade or more around the defaults,
#: inside what the robot can see (the camera resolves about 5 mm) and do
#: (wheel-speed limit, T_s).
PARAMETERS: tuple[Parameter, ...] = (
    Parameter("position_error_scale", "fuzzy", 0.005, 0.2, "m"),
    Parameter("position_rate_scale", "fuzzy", 0.02, 1.0, "m/s"),
    Parameter("angle_error_scale", "fuzzy", 0.02, 1.5, "rad"),
    Parameter("angle_rate_scale", "fuzzy", 0.2, 10.0, "rad/s"),
    Parameter("gain_low", "fuzzy", 0.1, 1.5, "x Table 1"),
    Parameter("gain_high", "fuzzy", 1.0, 4.0, "x Table 1"),
    Parameter("fusion_error_scale", "fuzzy", 0.005, 0.2, "m"),
    Parameter("reference_time_constant", "least_squares", 0.05, 2.0, "s"),
    Parameter("adaptation_gain", "least_squares", 0.02, 1.0, "1"),
)
_BY_NAME = {p.name: p for p in PARAMETERS}


def parameter_values(config: Config) -> dict[str, float]:
    """The open parameters' values in ``config``."""
    return {p.name: p.get(config) for p in PARAMETERS}


def with_parameters(config: Config, values: dict[str, float]) -> Config:
    """``config`` with some open parameters replaced (``gain_high`` raised to
    ``gain_low`` if it would fall below it).

    Raises
    ------
    ExperimentError
        On a name that is not in :data:`PARAMETERS`.
    """
    unknown = sorted(set(values) - set(_BY_NAME))
    if unknown:
        raise ExperimentError(f"AFT-PD parameter: expected names from "
                              f"{', '.join(_BY_NAME)}, got {', '.join(unknown)}")
    h = config.hlc
    fz = {k: float(v) for k, v in values.items() if _BY_NAME[k].group == "fuzzy"}
    ls = {k: float(v) for k, v in values.items() if _BY_NAME[k].group == "least_squares"}
    low = fz.get("gain_low", h.fuzzy.gain_low)
    if fz.get("gain_high", h.fuzzy.gain_high) < low:
        fz["gain_high"] = low
    hlc = dataclasses.replace(h, fuzzy=dataclasses.replace(h.fuzzy, **fz),
                              least_squares=dataclasses.replace(h.least_squares, **ls))
    return dataclasses.replace(config, hlc=hlc)


@dataclass(frozen=True)
class AFTCost:
    """The two raw costs of one parameter set (before normalisation)."""

    path: float      # mean (e_x^2 + e_y^2) [m^2], displaced-start path run
    step: float      # mean e_theta^2 [rad^2], Table 7 step

    def relative(self, base: AFTCost) -> float:
        """J of the module docstring against ``base``."""
        return self.path / base.path + self.step / base.step


def aft_costs(config: Config, trajectory: Any, *, seed: int | None = None,
              duration: float = 5.0, step_duration: float = 2.0) -> AFTCost:
    """The path and step costs of AFT-PD with ``config``'s parameters.

    Parameters
    ----------
    config : Config
    trajectory
        The default trajectory (:func:`~.scenario.default_trajectory`).
    seed : int, optional
        Sensor-noise seed of both runs (default ``config.disturbance.seed``).
    duration : float
        Length of the path run from the displaced start [s].
    step_duration : float
        Length of the step run [s].
    """
    from ..sim.closed_loop import simulate, simulate_step
    from ..sim.result import pose_errors
    from .scenario import displaced_path_start, make_controller

    r = simulate(config, trajectory, make_controller("aft-pd", config), seed=seed,
                 start=displaced_path_start(config, trajectory), duration=duration)
    e_x, e_y, _ = pose_errors(r.x, r.y, r.theta, r.x_d, r.y_d, r.theta_d)
    s = simulate_step(config, make_controller("aft-pd", config), seed=seed,
                      duration=step_duration).series
    target = s["theta"][0] + config.sim.step_angle
    cost = AFTCost(path=float(np.mean(e_x ** 2 + e_y ** 2)),
                   step=float(np.mean((s["theta"] - target) ** 2)))
    if not (math.isfinite(cost.path) and math.isfinite(cost.step)):
        raise ExperimentError("AFT-PD cost is not finite: the run diverged")
    return cost


@dataclass(frozen=True)
class SweepResult:
    """One-at-a-time sensitivity of J to each open parameter.

    Attributes
    ----------
    base : dict
        The configured values.
    base_cost : AFTCost
    values : dict
        Per parameter, the swept values (the configured one included).
    costs : dict
        Per parameter, the :class:`AFTCost` at each swept value.
    """

    base: dict[str, float]
    base_cost: AFTCost
    values: dict[str, np.ndarray]
    costs: dict[str, list[AFTCost]]

    def relative(self, name: str) -> np.ndarray:
        """J (relative to the configured parameters) along the sweep of ``name``."""
        return np.array([c.relative(self.base_cost) for c in self.costs[name]])

    def best(self, name: str) -> tuple[float, float]:
        """(value, J) of the best point of the sweep of ``name``."""
        j = self.relative(name)
        i = int(np.argmin(j))
        return float(self.values[name][i]), float(j[i])

    def to_dict(self) -> dict[str, Any]:
        return {"base": self.base, "base_cost": dataclasses.asdict(self.base_cost),
                "sweeps": {n: {"values": self.values[n].tolist(),
                               "path": [c.path for c in self.costs[n]],
                               "step": [c.step for c in self.costs[n]],
                               "relative": self.relative(n).tolist()} for n in self.values}}

    def plot(self) -> Any:
        """J against each parameter (log x), the configured value marked."""
        import matplotlib.pyplot as plt
        from matplotlib.ticker import NullFormatter

        n = len(self.values)
        cols = 4
        rows = (n + cols - 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.7 * rows), squeeze=False)
        for ax, name in zip(axes.ravel(), self.values):
            p = _BY_NAME[name]
            j = self.relative(name)
            ax.semilogx(self.values[name], j, "o-", lw=1, ms=3)
            ax.axvline(self.base[name], color="k", ls=":", lw=0.8)
            ax.axhline(2.0, color="grey", ls="--", lw=0.6)
            ax.xaxis.set_minor_formatter(NullFormatter())   # a range within a decade
            ax.set(xlabel=f"{name} [{p.unit}]", ylabel="J (2 = as configured)")
        for ax in axes.ravel()[n:]:
            ax.set_visible(False)
        fig.tight_layout()
        return fig


def sensitivity(config: Config | None = None, *, n_points: int = 3, seed: int | None = None,
                trajectory: Any = None, names: Sequence[str] | None = None,
                duration: float = 5.0) -> SweepResult:
    """Sweep each open parameter alone over ``n_points`` log-spaced values of its range
    (plus the configured value), the others as configured.

    Costs ``1 + len(names) * n_points`` evaluations of :func:`aft_costs`.
    """
    from .pso_tuning import tuning_noise_seed
    from .scenario import default_trajectory

    config = Config() if config is None else config
    if n_points < 2:
        raise ExperimentError(f"n_points: expected an integer >= 2, got {n_points}")
    names = [p.name for p in PARAMETERS] if names is None else list(names)
    unknown = [n for n in names if n not in _BY_NAME]
    if unknown:
        raise ExperimentError(f"AFT-PD parameter: expected names from {', '.join(_BY_NAME)}, "
                              f"got {', '.join(unknown)}")
    trajectory = default_trajectory(config) if trajectory is None else trajectory
    seed = tuning_noise_seed(config.disturbance.seed if seed is None else int(seed))
    base = parameter_values(config)
    base_cost = aft_costs(config, trajectory, seed=seed, duration=duration)
    values, costs = {}, {}
    for name in names:
        p = _BY_NAME[name]
        grid = np.unique(np.r_[np.geomspace(p.low, p.high, n_points), base[name]])
        values[name] = grid
        costs[name] = [base_cost if v == base[name] else
                       aft_costs(with_parameters(config, {name: v}), trajectory, seed=seed,
                                 duration=duration) for v in grid]
    return SweepResult(base=base, base_cost=base_cost, values=values, costs=costs)


@dataclass(frozen=True)
class AFTTuningResult:
    """PSO-optimal AFT-PD: the tuned open parameters and the swarm's record.

    Attributes
    ----------
    values : dict
        The tuned parameters.
    base : dict
        The configured ones the PSO started from.
    cost : AFTCost
        Raw costs of the tuned parameters; ``base_cost`` those of the configured.
    history, mean_history : ndarray
        Global-best and swarm-mean J per iteration.
    config : Config
        The configuration with the tuned parameters (what later tables run as
        "PSO-optimal AFT-PD": ``make_controller("aft-pd", result.config)``).
    """

    values: dict[str, float]
    base: dict[str, float]
    cost: AFTCost
    base_cost: AFTCost
    history: np.ndarray
    mean_history: np.ndarray
    n_particles: int
    n_evaluations: int
    n_distinct: int
    config: Config
    seed: int

    @property
    def relative_cost(self) -> float:
        """J of the tuned parameters (2 = as configured)."""
        return self.cost.relative(self.base_cost)

    def controller(self) -> Any:
        """A fresh PSO-optimal AFT-PD (runtime ``AFTPD``)."""
        from .scenario import make_controller

        return make_controller("aft-pd", self.config)

    def save(self, path: Any) -> None:
        """Write the controller file of PSO-optimal AFT-PD (``type = "aft-pd"``, the tuned
        fuzzy and least-squares settings inside; ``wmr-design deploy`` and
        :func:`wmr_design.runtime.load_controller` read it)."""
        from ..runtime.export import save_controller

        save_controller(self.controller(), path)

    def to_dict(self) -> dict[str, Any]:
        return {"values": self.values, "base": self.base,
                "cost": dataclasses.asdict(self.cost),
                "base_cost": dataclasses.asdict(self.base_cost),
                "relative_cost": self.relative_cost, "history": self.history.tolist(),
                "n_particles": self.n_particles, "iterations": len(self.history) - 1,
                "n_evaluations": self.n_evaluations, "n_distinct": self.n_distinct,
                "seed": self.seed}


def pso_aft_tuning(config: Config | None = None, *, seed: int | None = None,
                   settings: Any = None, trajectory: Any = None, duration: float = 5.0,
                   names: Sequence[str] | None = None,
                   start: dict[str, float] | None = None) -> AFTTuningResult:
    """PSO of AFT-PD's open parameters on the simulator (see the module docstring).

    Parameters
    ----------
    config : Config, optional
    seed : int, optional
        Evaluation seed (default ``config.disturbance.seed``); the runs see the noise of
        its ``tuning_noise_seed``.
    settings : PSOSettings, optional
        Swarm size and iterations (default ``config.pso``: 30 x 50, 1530 evaluations
        of about 0.7 s each); bounds come from :data:`PARAMETERS`.
    trajectory : optional
        Default: the planned default trajectory.
    duration : float
        Path-run length of each evaluation [s].
    names : sequence of str, optional
        Tune only these parameters (default all of :data:`PARAMETERS`).
    start : dict, optional
        Where particle 0 starts (e.g. the best values of a :func:`sensitivity` sweep);
        default, and for the names it lacks, the configured values.
    """
    from ..runtime.pso import pso_minimize
    from .pso_tuning import tuning_noise_seed
    from .scenario import default_trajectory

    config = Config() if config is None else config
    seed = config.disturbance.seed if seed is None else int(seed)
    settings = config.pso if settings is None else settings
    names = [p.name for p in PARAMETERS] if names is None else list(names)
    unknown = [n for n in names if n not in _BY_NAME]
    if unknown:
        raise ExperimentError(f"AFT-PD parameter: expected names from {', '.join(_BY_NAME)}, "
                              f"got {', '.join(unknown)}")
    trajectory = default_trajectory(config) if trajectory is None else trajectory
    noise = tuning_noise_seed(seed)
    base = parameter_values(config)
    base_cost = aft_costs(config, trajectory, seed=noise, duration=duration)
    lower = np.log10([_BY_NAME[n].low for n in names])
    upper = np.log10([_BY_NAME[n].high for n in names])
    first = dict(base, **({} if start is None else start))
    x0 = np.clip(np.log10([first[n] for n in names]), lower, upper)

    def values_of(x: np.ndarray) -> dict[str, float]:
        # 12 significant digits: 10 ** log10(0.05) gives back 0.05, not 0.049999999999999996
        return {n: float(f"{10.0 ** v:.12g}") for n, v in zip(names, x)}

    from ..sim.closed_loop import SimulationError

    def cost(x: np.ndarray) -> float:
        try:
            c = aft_costs(with_parameters(config, values_of(x)), trajectory, seed=noise,
                          duration=duration)
        except (ExperimentError, SimulationError):
            return math.inf                      # a diverging particle loses
        return c.relative(base_cost)

    res = pso_minimize(cost, len(names), settings, vectorized=False, bounds=(lower, upper),
                       x0=x0, memoize=True)
    values = values_of(res.best_position)
    tuned = with_parameters(config, values)
    return AFTTuningResult(values=parameter_values(tuned), base=base,
                           cost=aft_costs(tuned, trajectory, seed=noise, duration=duration),
                           base_cost=base_cost, history=np.asarray(res.history, float),
                           mean_history=np.asarray(res.mean_history, float),
                           n_particles=settings.n_particles,
                           n_evaluations=int(res.n_evaluations),
                           n_distinct=int(res.n_distinct), config=tuned, seed=seed)


def aft_cache_path(config: Config, seed: int, settings: Any) -> Any:
    """Where :func:`tuned_aft_config` keeps the tuned values of ``config``, ``seed`` and
    the swarm ``settings`` (a JSON file under :func:`wmr_design.models.compiled.cache_dir`
    named by a hash of the three)."""
    import hashlib

    from ..config import to_toml_string
    from ..models.compiled import cache_dir

    key = hashlib.sha256(f"{to_toml_string(config)}\nseed={int(seed)}\n{settings!r}\n"
                         f"{PARAMETERS!r}".encode()).hexdigest()[:16]
    return cache_dir() / f"aft_parameters_{key}.json"


def store_tuned(result: AFTTuningResult, config: Config, settings: Any) -> None:
    """Cache ``result``'s values for :func:`tuned_aft_config` (written atomically)."""
    import json

    path = aft_cache_path(config, result.seed, settings)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(result.values))
    tmp.replace(path)


def tuned_aft_config(config: Config, seed: int | None = None, *, settings: Any = None) -> Config:
    """The PSO-optimal AFT-PD configuration of ``config`` and ``seed``: the cached values
    of the last tuning with these swarm ``settings`` (default ``config.pso``;
    ``benchmarks/aft_pd_tuning.py`` stores its result), else tuned now by
    :func:`pso_aft_tuning` and cached (as :func:`~.pso_tuning.tuned_gains`)."""
    import json

    seed = config.disturbance.seed if seed is None else int(seed)
    settings = config.pso if settings is None else settings
    path = aft_cache_path(config, seed, settings)
    if path.exists():
        try:
            return with_parameters(config, {k: float(v) for k, v in
                                            json.loads(path.read_text()).items()})
        except (ValueError, TypeError, AttributeError):
            pass  # a corrupt cache file is re-tuned and overwritten
    result = pso_aft_tuning(config, seed=seed, settings=settings)
    store_tuned(result, config, settings)
    return result.config
