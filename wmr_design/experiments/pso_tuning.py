"""PSO tuning of the three PD loops on the simulator: the PSO-PD gains (paper 3.A, eq 7-10).

Two stages, each a swarm over [lower, upper]^2 per loop (the paper's [0, 2]) whose
particles are simulated together (the closed loop of :mod:`wmr_design.sim.closed_loop`
run batched over the swarm: the runtime PSO-PD, LLC, pose estimator, the camera and
encoder models on arrays of particles, the plant stepping every particle in one compiled
call, one seed for every particle) and scored by eq 9 accumulated
over the run, fitness = 1 / (1 + mean e^2); the PSO minimises the equivalent cost
J = mean e^2 (DESIGN.md):

1. PD_theta (k_p, k_D) on the Table 7 step test, J = mean e_theta^2, with
   ``config.pso`` (30 particles x 50 iterations) -- the criterion Table 7 judges;
2. PD_x and PD_y (4 coefficients) with the PD_theta of stage 1, on the default path
   from the Fig 16 displaced start for ``sim.pso_path_duration`` s,
   J = mean (e_x^2 + e_y^2) of eq 5, ``pso.n_particles`` particles x
   ``sim.pso_path_iterations`` iterations (a 3 s horizon by default, short to keep
   the report within its time budget).

``converged`` records, per stage, whether the global best improved by less than
0.1 % over the last 10 iterations.

Both stages memoize their cost (``pso_minimize(..., memoize=True)``): a particle's run
depends on its gains and the seed only, never on the other particles, so each distinct
position is simulated once.  Particles that reach a bound stop on it, so a stage whose
best lies on a bound asks for the same position again and again; ``n_distinct`` counts
the runs made.

The tuning runs see their own sensor noise, :func:`tuning_noise_seed` of the
evaluation seed, not the noise the Table 7 and Table 8 runs of that seed see: the
PSO-PD gains are not fitted to the very noise realisation they are judged on
(AFT-PD has no such chance).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config
from ..runtime.hlc import PSOPD
from ..sim.closed_loop import simulate_batch, simulate_step
from ..sim.result import pose_errors

__all__ = ["PSOStage", "PSOTuningResult", "pso_tuning", "step_cost", "path_cost", "tuned_gains",
           "tuning_noise_seed"]


def step_cost(config: Config, theta_gains: np.ndarray, *, seed: int | None = None) -> np.ndarray:
    """J = mean e_theta^2 of the step test for each row (kp_theta, kd_theta); PD_x and
    PD_y at their Table 1 gains (the turn in place does not excite them)."""
    tg = np.atleast_2d(np.asarray(theta_gains, dtype=float))
    h = config.hlc
    xy = np.tile([h.pd_x.kp, h.pd_x.kd, h.pd_y.kp, h.pd_y.kd], (len(tg), 1))
    swarm = PSOPD.from_config(config, gains=np.column_stack([xy, tg]), batch=len(tg))
    theta = simulate_step(config, swarm, seed=seed).series["theta"]
    target = theta[:, :1] + config.sim.step_angle
    return np.mean((theta - target) ** 2, axis=1)


def path_cost(config: Config, trajectory: Any, xy_gains: np.ndarray, theta_gains: Any, *,
              seed: int | None = None) -> np.ndarray:
    """J = mean (e_x^2 + e_y^2) of the displaced-start path run for each row
    (kp_x, kd_x, kp_y, kd_y), PD_theta at ``theta_gains``."""
    from .scenario import displaced_path_start

    xy = np.atleast_2d(np.asarray(xy_gains, dtype=float))
    g = np.column_stack([xy, np.tile(np.asarray(theta_gains, float), (len(xy), 1))])
    swarm = PSOPD.from_config(config, gains=g, batch=len(g))
    out = simulate_batch(config, trajectory, swarm, seed=seed,
                         start=displaced_path_start(config, trajectory),
                         duration=config.sim.pso_path_duration).series
    e_x, e_y, _ = pose_errors(out["x"], out["y"], out["theta"], out["x_d"], out["y_d"],
                              out["theta_d"])
    return np.mean(e_x ** 2 + e_y ** 2, axis=1)


@dataclass(frozen=True)
class PSOStage:
    """One swarm: what it tuned, its best cost and its convergence history."""

    loops: tuple[str, ...]
    best_position: np.ndarray
    best_cost: float
    history: np.ndarray
    mean_history: np.ndarray
    n_particles: int
    n_evaluations: int
    n_distinct: int

    @property
    def iterations(self) -> int:
        """d_max."""
        return len(self.history) - 1

    @property
    def converged(self) -> bool:
        """The global best improved by less than 0.1 % over the last 10 iterations."""
        tail = self.history[-11:]
        return bool(tail[0] - tail[-1] <= 1e-3 * abs(tail[0]))

    @property
    def fitness(self) -> float:
        """Eq 9 aggregated: 1 / (1 + J) of the best particle."""
        return 1.0 / (1.0 + self.best_cost)

    def to_dict(self) -> dict[str, Any]:
        """Loops, best position and cost, fitness, convergence, history."""
        return {"loops": list(self.loops), "best_position": self.best_position.tolist(),
                "best_cost": self.best_cost, "fitness": self.fitness,
                "n_particles": self.n_particles, "iterations": self.iterations,
                "n_evaluations": self.n_evaluations, "n_distinct": self.n_distinct,
                "converged": self.converged,
                "history": self.history.tolist()}


@dataclass(frozen=True)
class PSOTuningResult:
    """The PSO-PD gains and both stages."""

    gains: tuple[tuple[float, float], ...]
    theta_stage: PSOStage
    xy_stage: PSOStage
    seed: int

    @property
    def converged(self) -> bool:
        """Both stages converged."""
        return self.theta_stage.converged and self.xy_stage.converged

    def to_dict(self) -> dict[str, Any]:
        """Gains per loop and both stages."""
        names = ("x", "y", "theta")
        return {"gains": {n: {"kp": kp, "kd": kd} for n, (kp, kd) in zip(names, self.gains)},
                "stages": [self.theta_stage.to_dict(), self.xy_stage.to_dict()],
                "converged": self.converged, "seed": self.seed}

    def plot(self) -> Any:
        """The PSO convergence of both stages: global-best and swarm-mean cost."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(12, 3.8))
        for ax, st, unit in zip(axes, (self.theta_stage, self.xy_stage), ("rad^2", "m^2")):
            it = np.arange(len(st.history))
            ax.semilogy(it, st.history, lw=1.4, label="global best J")
            ax.semilogy(it, st.mean_history, lw=0.9, ls="--", label="swarm mean J")
            ax.set(xlabel="iteration d", ylabel=f"J [{unit}]",
                   title=f"PSO of {', '.join(st.loops)}: "
                         + ", ".join(f"{v:.3g}" for v in st.best_position))
            ax.legend(fontsize=8)
        fig.tight_layout()
        return fig


def tuning_noise_seed(seed: int) -> int:
    """The sensor-noise seed of the PSO's tuning runs for evaluation seed ``seed``.

    Drawn from ``SeedSequence([seed, "pso tuning"])``, so it differs from ``seed``
    and from the small seeds the experiments evaluate on.

    >>> tuning_noise_seed(0) == tuning_noise_seed(0) != 0
    True
    """
    import zlib

    ss = np.random.SeedSequence([int(seed), zlib.crc32(b"pso tuning")])
    return int(ss.generate_state(1, np.uint32)[0])


def _stage(res: Any, loops: tuple[str, ...], n_particles: int) -> PSOStage:
    return PSOStage(loops=loops, best_position=np.asarray(res.best_position, float),
                    best_cost=float(res.best_cost), history=np.asarray(res.history, float),
                    mean_history=np.asarray(res.mean_history, float), n_particles=n_particles,
                    n_evaluations=int(res.n_evaluations), n_distinct=int(res.n_distinct))


def pso_tuning(config: Config | None = None, *, seed: int | None = None,
               settings: Any = None, trajectory: Any = None,
               path_iterations: int | None = None) -> PSOTuningResult:
    """Tune PD_theta on the step test, then PD_x and PD_y on the path (see the module).

    Parameters
    ----------
    config : Config, optional
    seed : int, optional
        The evaluation seed (default ``config.disturbance.seed``); the tuning runs'
        sensor noise is :func:`tuning_noise_seed` of it; the swarms' own seed is
        ``settings.seed``.
    settings : PSOSettings, optional
        Override ``config.pso`` (e.g. a smaller swarm in tests).
    trajectory : optional
        The path of stage 2 (default: the planned default trajectory).
    path_iterations : int, optional
        Override ``config.sim.pso_path_iterations``.
    """
    from ..runtime.pso import pso_minimize
    from .scenario import default_trajectory

    config = Config() if config is None else config
    seed = config.disturbance.seed if seed is None else int(seed)
    settings = config.pso if settings is None else settings
    trajectory = default_trajectory(config) if trajectory is None else trajectory
    noise = tuning_noise_seed(seed)
    r1 = pso_minimize(lambda X: step_cost(config, X, seed=noise), 2, settings, memoize=True)
    theta = (float(r1.best_position[0]), float(r1.best_position[1]))
    iters = config.sim.pso_path_iterations if path_iterations is None else int(path_iterations)
    s2 = dataclasses.replace(settings, n_iterations=iters)
    r2 = pso_minimize(lambda X: path_cost(config, trajectory, X, theta, seed=noise), 4, s2,
                      memoize=True)
    kx, dx, ky, dy = (float(v) for v in r2.best_position)
    return PSOTuningResult(gains=((kx, dx), (ky, dy), theta),
                           theta_stage=_stage(r1, ("PD_theta",), settings.n_particles),
                           xy_stage=_stage(r2, ("PD_x", "PD_y"), settings.n_particles), seed=seed)


def tuned_gains(config: Config, seed: int | None = None) -> tuple[tuple[float, float], ...]:
    """The PSO-PD gains of ``config`` and ``seed``, tuned once and cached on disk.

    The cache is a JSON file under :func:`wmr_design.models.compiled.cache_dir`
    named by a hash of the configuration's TOML and the seed, so a changed
    configuration is tuned again (what ``wmr-design simulate --controller pso-pd``
    uses; the report always tunes afresh).
    """
    import hashlib
    import json

    from ..config import to_toml_string
    from ..models.compiled import cache_dir

    seed = config.disturbance.seed if seed is None else int(seed)
    key = hashlib.sha256(f"{to_toml_string(config)}\nseed={seed}\n"
                         f"noise={tuning_noise_seed(seed)}".encode()).hexdigest()[:16]
    path = cache_dir() / f"pso_gains_{key}.json"
    if path.exists():
        try:
            return tuple((float(a), float(b)) for a, b in json.loads(path.read_text()))
        except (ValueError, TypeError):
            pass  # a corrupt cache file is re-tuned and overwritten
    gains = pso_tuning(config, seed=seed).gains
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps([list(p) for p in gains]))
    tmp.replace(path)
    return gains
