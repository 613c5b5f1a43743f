"""PSO optimiser (eq 7, 8, 10) on test functions with known optima."""


import numpy as np
import pytest

from wmr_design.config import PSOSettings
from wmr_design.runtime.pso import PSOError, fitness, fitness_cost, pso_minimize


def sphere(x):
    return (x ** 2).sum(axis=1)


def rosenbrock(x):
    return 100.0 * (x[:, 1] - x[:, 0] ** 2) ** 2 + (1.0 - x[:, 0]) ** 2


def rastrigin(x):
    return 10.0 * x.shape[1] + (x ** 2 - 10.0 * np.cos(2 * np.pi * x)).sum(axis=1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sphere(seed):
    s = PSOSettings(n_particles=20, n_iterations=60, lower=-5.0, upper=5.0, seed=seed)
    r = pso_minimize(sphere, 4, s)
    assert r.best_cost < 1e-6
    assert np.all(np.abs(r.best_position) < 1e-3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rosenbrock(seed):
    s = PSOSettings(n_particles=30, n_iterations=150, lower=-2.0, upper=2.0, seed=seed)
    r = pso_minimize(rosenbrock, 2, s)
    assert r.best_position == pytest.approx([1.0, 1.0], abs=1e-2)
    assert r.best_cost < 1e-4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rastrigin_global_optimum(seed):
    s = PSOSettings(n_particles=30, n_iterations=100, lower=-5.12, upper=5.12, seed=seed)
    r = pso_minimize(rastrigin, 2, s)
    assert r.best_cost < 1e-6           # the global minimum 0 at the origin, not a local one
    assert np.all(np.abs(r.best_position) < 1e-3)


def test_vectorised_and_per_particle_modes_agree():
    s = PSOSettings(n_particles=12, n_iterations=20, lower=-3.0, upper=3.0, seed=4)
    a = pso_minimize(rastrigin, 3, s)
    b = pso_minimize(lambda x: float(rastrigin(x[None])[0]), 3, s, vectorized=False)
    assert a.best_cost == b.best_cost
    assert np.array_equal(a.positions, b.positions)


def test_history_seed_bounds_and_result_dict():
    s = PSOSettings(n_particles=15, n_iterations=25, seed=7)   # default bounds [0, 2]
    calls = []

    def cost(x):
        calls.append(x.copy())
        return ((x - 0.7) ** 2).sum(axis=1)

    r = pso_minimize(cost, 6, s)
    assert r.history.shape == (26,) and np.all(np.diff(r.history) <= 0)
    assert r.n_evaluations == 15 * 26 == sum(len(c) for c in calls)
    for x in calls:
        assert np.all((x >= 0.0) & (x <= 2.0))
    again = pso_minimize(cost, 6, s)
    assert np.array_equal(again.best_position, r.best_position)
    d = r.to_dict()
    assert d["best_cost"] == r.best_cost and len(d["history"]) == 26
    assert d["settings"]["n_particles"] == 15


def test_eq7_8_10_exactly_without_attraction():
    """With b_1 = b_2 = 0 eq 7 is V <- w_d V, so X_d = X_0 + sum_k prod_{j<=k} w_j V_0
    with w_d of eq 10; check it against the recorded swarm (no clamping, no walls)."""
    s = PSOSettings(n_particles=5, n_iterations=4, cognitive=0.0, social=0.0, w_max=0.9,
                    w_min=0.1, lower=-100.0, upper=100.0, velocity_clamp=0.001, seed=3)
    seen = []
    r = pso_minimize(lambda x: seen.append(x.copy()) or sphere(x), 2, s)
    x0 = seen[0]
    v1 = seen[1] - x0                   # X_1 - X_0 = w_1 V_0
    w = [0.9 - (0.9 - 0.1) / 4 * d for d in range(1, 5)]
    v = v1 / w[0]
    expected, pos = [], x0.copy()
    for d in range(4):
        v = w[d] * v
        pos = pos + v
        expected.append(pos.copy())
    for d in range(4):
        assert seen[d + 1] == pytest.approx(expected[d], abs=1e-12)
    assert np.all(np.abs(v1 / w[0]) <= 0.001 * 200 + 1e-12)     # initial |V| within the clamp
    assert r.positions == pytest.approx(expected[-1], abs=1e-12)


def test_velocity_clamp_limits_each_move():
    s = PSOSettings(n_particles=10, n_iterations=30, lower=-10.0, upper=10.0, velocity_clamp=0.01,
                    seed=0)
    seen = []
    pso_minimize(lambda x: seen.append(x.copy()) or rastrigin(x), 2, s)
    steps = np.abs(np.diff(np.array(seen), axis=0))
    assert np.all(steps <= 0.01 * 20 + 1e-12)


def _corner(x):
    """Optimum outside the box beyond the corner (2, 0): the absorbing wall stacks the
    particles on it."""
    return ((x - [2.5, -0.5]) ** 2).sum(axis=1)


@pytest.mark.parametrize("vectorized", [True, False])
def test_memoize_costs_each_distinct_position_once_with_the_same_result(vectorized):
    s = PSOSettings(n_particles=20, n_iterations=30, seed=5)          # bounds [0, 2]
    calls = []

    def cost(x):
        calls.append(np.atleast_2d(x).copy())
        return _corner(x) if vectorized else float(_corner(x[None])[0])

    plain = pso_minimize(cost, 2, s, vectorized=vectorized)
    assert plain.n_distinct == plain.n_evaluations == 20 * 31
    calls.clear()
    memo = pso_minimize(cost, 2, s, vectorized=vectorized, memoize=True)
    for name in ("best_position", "history", "mean_history", "positions", "personal_best"):
        assert np.array_equal(getattr(memo, name), getattr(plain, name)), name
    assert memo.best_cost == plain.best_cost
    assert memo.best_position.tolist() == [2.0, 0.0]
    seen = np.vstack(calls)
    assert len(seen) == memo.n_distinct == len(np.unique(seen, axis=0))   # each once
    assert memo.n_distinct < memo.n_evaluations // 3                    # they pile up
    assert memo.n_evaluations == plain.n_evaluations
    assert memo.to_dict()["n_distinct"] == memo.n_distinct


def test_memo_takes_minus_zero_for_zero_and_checks_the_cost_shape():
    from wmr_design.runtime.pso import _Memo

    calls = []

    def cost(x):
        calls.append(x.copy())
        return sphere(x)

    memo = _Memo()
    x = np.array([[-0.0, 1.0], [0.0, 1.0], [0.5, 0.5], [0.0, 1.0]])
    assert memo.evaluate(cost, x, True).tolist() == [1.0, 1.0, 0.5, 1.0]
    assert [c.tolist() for c in calls] == [[[-0.0, 1.0], [0.5, 0.5]]]
    assert memo.evaluate(cost, x[::-1], True).tolist() == [1.0, 0.5, 1.0, 1.0]
    assert len(calls) == 1                                      # nothing new: no call
    s = PSOSettings(n_particles=4, n_iterations=1, lower=-1.0, upper=1.0, seed=0)
    with pytest.raises(PSOError, match="expected 4 values"):
        pso_minimize(lambda x: sphere(x)[:-1], 2, s, memoize=True)


def test_non_finite_cost_is_worst_and_x0_is_used():
    s = PSOSettings(n_particles=8, n_iterations=5, lower=-1.0, upper=1.0, seed=0)
    r = pso_minimize(lambda x: np.where(x[:, 0] > 0, np.nan, sphere(x)), 2, s, x0=[-0.0, 0.0])
    assert r.best_cost == 0.0 and np.isfinite(r.best_cost)


def test_fitness_helpers():
    assert fitness([0.0, 1.0]).tolist() == [1.0, 0.5]                   # eq 9
    cost = fitness_cost(lambda x: sphere(x))
    x = np.array([[0.0, 0.0], [1.0, 2.0]])
    assert cost(x) == pytest.approx(1.0 - fitness(sphere(x)), abs=1e-15)
    s = PSOSettings(n_particles=10, n_iterations=30, lower=-1.0, upper=1.0, seed=0)
    r = pso_minimize(cost, 2, s)
    assert r.best_fitness == pytest.approx(1.0, abs=1e-6)


def test_plot_returns_axes():
    import matplotlib

    matplotlib.use("Agg")
    r = pso_minimize(sphere, 2, PSOSettings(n_particles=5, n_iterations=5, lower=-1, upper=1))
    ax = r.plot()
    assert ax.get_xlabel() == "iteration d"


@pytest.mark.parametrize("kwargs, match", [
    (dict(dim=0), "dim"),
    (dict(dim=2, bounds=([0, 0], [1, -1])), "bounds"),
    (dict(dim=2, x0=[5.0, 0.0]), "x0"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(PSOError, match=match):
        pso_minimize(sphere, settings=PSOSettings(n_particles=3, n_iterations=2), **kwargs)


def test_bad_cost_shape():
    with pytest.raises(PSOError, match="one per position"):
        pso_minimize(lambda x: np.zeros(2), 2, PSOSettings(n_particles=4, n_iterations=1))
