"""PSO tuning of the PD loops on the simulator: the PSO-PD gains (paper 3.A, eq 7-10).

Each particle is a candidate (k_p, k_D) of PD_theta in [lower, upper]^2 (the
paper's [0, 2]); the whole swarm is simulated together on the Table 7 step test
(:func:`wmr_design.sim.batch.step_responses`: camera, odometry, LLC, dynamics,
the same seed for every particle) and scored by eq 9 accumulated over the run,
fitness = 1 / (1 + mean_n e_theta(n)^2); the PSO minimises the equivalent cost
J = mean_n e_theta(n)^2 (DESIGN.md).  Table 7 then judges the winner on the same
step test.  ``n_iterations`` of ``config.pso`` (50) is the budget; the result
records whether the global best stopped improving (``converged``: it improved by
less than 0.1 % over the last 10 iterations).

PD_x and PD_y are *not* tuned here: the step test does not excite them (the
robot turns in place), and a batched path-tracking cost for them is not built
yet, so PSO-PD keeps their Table 1 gains.  The report says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config
from ..sim.batch import step_responses

__all__ = ["PSOTuningResult", "pso_tuning", "step_cost", "tuned_gains"]


def step_cost(config: Config, theta_gains: np.ndarray, *, seed: int | None = None) -> np.ndarray:
    """J = mean e_theta^2 of the step test for each row (kp_theta, kd_theta)."""
    tg = np.atleast_2d(np.asarray(theta_gains, dtype=float))
    h = config.hlc
    full = np.column_stack([np.full(len(tg), h.pd_x.kp), np.full(len(tg), h.pd_x.kd),
                            np.full(len(tg), h.pd_y.kp), np.full(len(tg), h.pd_y.kd), tg])
    _, theta = step_responses(config, full, seed=seed)
    target = theta[:, :1] + config.sim.step_angle
    return np.mean((theta - target) ** 2, axis=1)


@dataclass(frozen=True)
class PSOTuningResult:
    """The PSO-PD gains and the convergence history."""

    gains: tuple[tuple[float, float], ...]
    best_cost: float
    history: np.ndarray
    mean_history: np.ndarray
    n_evaluations: int
    converged: bool
    seed: int

    @property
    def fitness(self) -> float:
        """Eq 9 aggregated: 1 / (1 + J) of the best particle."""
        return 1.0 / (1.0 + self.best_cost)

    def to_dict(self) -> dict[str, Any]:
        """Gains per loop, cost, fitness, convergence."""
        names = ("x", "y", "theta")
        return {"gains": {n: {"kp": kp, "kd": kd} for n, (kp, kd) in zip(names, self.gains)},
                "tuned_loops": ["theta"], "best_cost": self.best_cost, "fitness": self.fitness,
                "n_evaluations": self.n_evaluations, "iterations": len(self.history) - 1,
                "converged": self.converged, "seed": self.seed,
                "history": self.history.tolist()}

    def plot(self) -> Any:
        """The PSO convergence: global-best and swarm-mean cost per iteration."""
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7, 3.6))
        it = np.arange(len(self.history))
        ax.semilogy(it, self.history, lw=1.4, label="global best J")
        ax.semilogy(it, self.mean_history, lw=0.9, ls="--", label="swarm mean J")
        ax.set(xlabel="iteration d", ylabel="J = mean e_theta^2 [rad^2]",
               title=f"PSO of PD_theta on the step test: kp = {self.gains[2][0]:.3f}, "
                     f"kD = {self.gains[2][1]:.4f}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig


def pso_tuning(config: Config | None = None, *, seed: int | None = None,
               settings: Any = None) -> PSOTuningResult:
    """Tune PD_theta by PSO on the batched step test; PD_x, PD_y keep Table 1.

    Parameters
    ----------
    config : Config, optional
    seed : int, optional
        Seed of the simulated sensor noise (default ``config.disturbance.seed``); the
        swarm's own seed is ``config.pso.seed``.
    settings : PSOSettings, optional
        Override ``config.pso`` (e.g. a smaller swarm in tests).
    """
    from ..tuning.pso import pso_minimize

    config = Config() if config is None else config
    seed = config.disturbance.seed if seed is None else int(seed)
    settings = config.pso if settings is None else settings
    res = pso_minimize(lambda X: step_cost(config, X, seed=seed), 2, settings, vectorized=True)
    h = np.asarray(res.history, dtype=float)
    tail = h[-11:] if h.size > 10 else h
    converged = bool(tail[0] - tail[-1] <= 1e-3 * abs(tail[0]))
    kp, kd = (float(v) for v in res.best_position)
    c = config.hlc
    gains = ((c.pd_x.kp, c.pd_x.kd), (c.pd_y.kp, c.pd_y.kd), (kp, kd))
    return PSOTuningResult(gains=gains, best_cost=float(res.best_cost), history=h,
                           mean_history=np.asarray(res.mean_history, dtype=float),
                           n_evaluations=int(res.n_evaluations), converged=converged, seed=seed)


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
    key = hashlib.sha256(f"{to_toml_string(config)}\nseed={seed}".encode()).hexdigest()[:16]
    path = cache_dir() / f"pso_gains_{key}.json"
    if path.exists():
        try:
            return tuple(tuple(float(v) for v in pair) for pair in json.loads(path.read_text()))
        except (ValueError, TypeError):
            pass  # a corrupt cache file is re-tuned and overwritten
    gains = pso_tuning(config, seed=seed).gains
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps([list(p) for p in gains]))
    tmp.replace(path)
    return gains
