"""Particle swarm optimiser of eq 7, 8 and 10 (section 3.A, Fig 8).

For particle i with position X_i, velocity V_i, personal best P_i and the swarm's
global best P_g, each iteration d = 1..d_max:

.. math::

    w_d = w_{max} - \\frac{w_{max} - w_{min}}{d_{max}}\\, d          \\quad (10)

    V_i \\leftarrow w_d V_i + b_1 r_1 (P_i - X_i) + b_2 r_2 (P_g - X_i) \\quad (7)

    X_i \\leftarrow X_i + V_i                                        \\quad (8)

with r_1, r_2 drawn uniformly in [0, 1] per particle and per dimension, so the
last iteration uses w_min exactly (the paper: "from 1 to 0").  Choices where
the paper is silent:

- the initial positions are uniform in the bounds and the initial velocities
  uniform in [-V_max, V_max]; optionally one particle starts at ``x0``;
- velocity clamping |V| <= V_max = ``velocity_clamp * (upper - lower)`` per
  dimension;
- bounds by an absorbing wall: a coordinate that leaves [lower, upper] is set
  to the bound and its velocity to zero;
- a non-finite cost (a diverged simulation) counts as +inf;
- a personal best is replaced only by a strictly lower cost;
- with ``memoize=True`` the cost is taken to be a deterministic function of the
  position, and each distinct position is costed once.  The absorbing wall makes
  that worth it: when the optimum lies on a bound, the particles that reach it stop
  exactly on it, and a swarm that converges into a corner of the box asks for the
  same position over and over (:attr:`PSOResult.n_distinct` counts what was costed).

The optimiser minimises a cost.  Eq 9's fitness 1 / (1 + e^2) is maximised by
minimising the cost 1 - fitness = e^2 / (1 + e^2) (:func:`fitness_cost`); the
aggregation of e^2 over a run is the caller's (e.g. its mean).

Only numpy is imported (the runtime's online PSO-PD uses this module).

Examples
--------
>>> from wmr_design.config import PSOSettings
>>> s = PSOSettings(n_particles=20, n_iterations=60, lower=-5.0, upper=5.0, seed=1)
>>> r = pso_minimize(lambda X: (X ** 2).sum(axis=1), 2, s)
>>> bool(r.best_cost < 1e-6)
True
"""

from __future__ import annotations

from typing import Any

from dataclasses import dataclass, field

import numpy as np

__all__ = ["PSOError", "PSOResult", "pso_minimize", "fitness", "fitness_cost"]


class PSOError(ValueError):
    """Bad PSO input: dimension, bounds, x0 or a cost of the wrong shape."""


def fitness(squared_error: Any) -> Any:
    """Eq 9: 1 / (1 + e^2), elementwise."""
    return 1.0 / (1.0 + np.asarray(squared_error, dtype=float))


def fitness_cost(squared_error_fn: Any) -> Any:
    """Wrap a function returning e^2 (per particle) into the cost 1 - fitness (eq 9).

    Minimising ``e2 / (1 + e2)`` maximises eq 9's fitness; the cost is in [0, 1).

    Examples
    --------
    >>> cost = fitness_cost(lambda X: (X ** 2).sum(axis=1))
    >>> cost(np.array([[1.0, 0.0]])).tolist()
    [0.5]
    """
    def cost(x: Any) -> Any:
        e2 = np.asarray(squared_error_fn(x), dtype=float)
        return e2 / (1.0 + e2)

    return cost


@dataclass
class PSOResult:
    """Outcome of :func:`pso_minimize`.

    Attributes
    ----------
    best_position : numpy.ndarray, shape (d,)
        P_g after the last iteration.
    best_cost : float
        Its cost.
    history : numpy.ndarray, shape (d_max + 1,)
        Global-best cost after initialisation and after each iteration (non-increasing).
    mean_history : numpy.ndarray, shape (d_max + 1,)
        Mean finite cost of the swarm at the same points.
    positions : numpy.ndarray, shape (n, d)
        Final swarm positions X.
    personal_best : numpy.ndarray, shape (n, d)
        Final P_i.
    n_evaluations : int
        Cost evaluations the swarm made (particles x (d_max + 1)).
    n_distinct : int
        Positions the cost function was called on: ``n_evaluations`` unless
        ``memoize``, then the distinct positions among them.
    settings : dict
        The PSOSettings used, as a dict.
    """

    best_position: np.ndarray
    best_cost: float
    history: np.ndarray
    mean_history: np.ndarray
    positions: np.ndarray
    personal_best: np.ndarray
    n_evaluations: int
    n_distinct: int
    settings: dict[str, Any] = field(default_factory=dict[str, Any])

    @property
    def best_fitness(self) -> float:
        """1 - best_cost: eq 9's fitness when the cost is :func:`fitness_cost`'s."""
        return 1.0 - self.best_cost

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (lists instead of arrays)."""
        return {"best_position": self.best_position.tolist(), "best_cost": float(self.best_cost),
                "history": self.history.tolist(), "mean_history": self.mean_history.tolist(),
                "positions": self.positions.tolist(),
                "personal_best": self.personal_best.tolist(),
                "n_evaluations": int(self.n_evaluations), "n_distinct": int(self.n_distinct),
                "settings": dict(self.settings)}

    def plot(self, ax: Any = None, *, log: bool = True) -> Any:
        """Convergence history (global best and swarm mean cost per iteration).

        Returns
        -------
        matplotlib.axes.Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 3.5))
        it = np.arange(self.history.size)
        ax.plot(it, self.history, label="global best")
        ax.plot(it, self.mean_history, label="swarm mean", alpha=0.7)
        if log and np.all(self.history > 0) and np.all(self.mean_history > 0):
            ax.set_yscale("log")
        ax.set_xlabel("iteration d")
        ax.set_ylabel("cost")
        ax.set_title("PSO convergence (eq 7, 8, 10)")
        ax.legend()
        return ax


def _evaluate(cost: Any, x: np.ndarray, vectorized: bool) -> np.ndarray:
    if vectorized:
        c = np.asarray(cost(x), dtype=float)
    else:
        c = np.array([float(cost(row)) for row in x])
    if c.shape != (x.shape[0],):
        c = c.reshape(-1) if c.size == x.shape[0] else c
        if c.shape != (x.shape[0],):
            raise PSOError(f"cost: expected {x.shape[0]} values (one per position), got shape "
                           f"{np.shape(c)}; with vectorized=True the cost takes (n, d) "
                           f"positions and returns (n,)")
    return np.where(np.isfinite(c), c, np.inf)


class _Memo:
    """The costs of the positions seen so far, keyed by their bytes (exact positions)."""

    def __init__(self) -> None:
        self.costs: dict[bytes, float] = {}

    def evaluate(self, cost: Any, x: np.ndarray, vectorized: bool) -> np.ndarray:
        """The cost of every row of ``x``; only the rows not seen before are costed, each
        distinct one once, in their order in ``x``."""
        keys = [row.tobytes() for row in x + 0.0]        # + 0.0: -0.0 is the position 0.0
        new: dict[bytes, int] = {}
        for i, key in enumerate(keys):
            if key not in self.costs and key not in new:
                new[key] = i
        if new:
            c = _evaluate(cost, x[list(new.values())], vectorized)
            self.costs.update(zip(new, c.tolist()))
        return np.array([self.costs[key] for key in keys])


def pso_minimize(cost: Any, dim: int, settings: Any = None, *, vectorized: bool = True,
                 bounds: Any = None, x0: Any = None, memoize: bool = False) -> PSOResult:
    """Minimise ``cost`` over a box by particle swarm optimisation (eq 7, 8, 10).

    Parameters
    ----------
    cost : callable
        ``vectorized=True``: cost(X) with X of shape (n, dim) returns shape (n,)
        (the whole swarm in one call, e.g. a batched simulation);
        ``vectorized=False``: cost(x) with x of shape (dim,) returns a float.
    dim : int
        Number of coefficients (6 for the three PD loops' (k_p, k_D)).
    settings : wmr_design.config.PSOSettings, optional
        Swarm size, d_max, w_max, w_min, b_1 (cognitive), b_2 (social), bounds,
        velocity clamp, seed.  Default: ``PSOSettings()``.
    vectorized : bool
        See ``cost``.
    bounds : (lower, upper), optional
        Per-dimension bounds (arrays of length dim) overriding the settings' scalars.
    x0 : array_like, shape (dim,), optional
        Start particle 0 here (e.g. the current gains).
    memoize : bool
        The cost is a deterministic function of the position, and a row's cost does not
        depend on the other rows of X: cost each distinct position once (a vectorized
        cost is then called on the new distinct rows only).  The result is the same as
        without, in fewer cost calls.

    Returns
    -------
    PSOResult

    Raises
    ------
    PSOError
        On a bad dimension, bounds, x0 or cost output.
    """
    if settings is None:
        from ..config import PSOSettings

        settings = PSOSettings()
    dim = int(dim)
    if dim < 1:
        raise PSOError(f"dim: expected an integer >= 1, got {dim}")
    if bounds is None:
        lower = np.full(dim, float(settings.lower))
        upper = np.full(dim, float(settings.upper))
    else:
        lower = np.broadcast_to(np.asarray(bounds[0], dtype=float), (dim,)).copy()
        upper = np.broadcast_to(np.asarray(bounds[1], dtype=float), (dim,)).copy()
    if not np.all(upper > lower):
        raise PSOError(f"bounds: expected upper > lower in every dimension, got {lower} "
                       f"and {upper}")
    n = int(settings.n_particles)
    d_max = int(settings.n_iterations)
    rng = np.random.default_rng(settings.seed)
    span = upper - lower
    v_max = settings.velocity_clamp * span
    x = lower + rng.random((n, dim)) * span
    v = (2.0 * rng.random((n, dim)) - 1.0) * v_max
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if x0.shape != (dim,) or np.any(x0 < lower) or np.any(x0 > upper):
            raise PSOError(f"x0: expected {dim} numbers inside the bounds, got {x0}")
        x[0] = x0
    memo = _Memo() if memoize else None
    evaluate = memo.evaluate if memo is not None else _evaluate
    c = evaluate(cost, x, vectorized)
    p_best = x.copy()
    p_cost = c.copy()
    g = int(np.argmin(p_cost))
    history = [p_cost[g]]
    mean_history = [float(np.mean(c[np.isfinite(c)])) if np.any(np.isfinite(c)) else np.inf]
    b1, b2 = settings.cognitive, settings.social
    w_max, w_min = settings.w_max, settings.w_min
    for d in range(1, d_max + 1):
        w = w_max - (w_max - w_min) / d_max * d                          # eq 10
        r1 = rng.random((n, dim))
        r2 = rng.random((n, dim))
        v = w * v + b1 * r1 * (p_best - x) + b2 * r2 * (p_best[g] - x)   # eq 7
        np.clip(v, -v_max, v_max, out=v)
        x = x + v                                                        # eq 8
        out = (x < lower) | (x > upper)
        if out.any():
            np.clip(x, lower, upper, out=x)
            v[out] = 0.0
        c = evaluate(cost, x, vectorized)
        better = c < p_cost
        p_best[better] = x[better]
        p_cost[better] = c[better]
        g = int(np.argmin(p_cost))
        history.append(p_cost[g])
        finite = np.isfinite(c)
        mean_history.append(float(np.mean(c[finite])) if finite.any() else np.inf)
    from ..config import to_dict as settings_dict

    return PSOResult(best_position=p_best[g].copy(), best_cost=float(p_cost[g]),
                     history=np.asarray(history, dtype=float),
                     mean_history=np.asarray(mean_history, dtype=float), positions=x,
                     personal_best=p_best, n_evaluations=n * (d_max + 1),
                     n_distinct=n * (d_max + 1) if memo is None else len(memo.costs),
                     settings=settings_dict(settings))
