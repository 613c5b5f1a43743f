"""Least-squares adaptation of the output centres (eq 15-20)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from wmr_design.config import LeastSquaresSettings
from wmr_design.runtime import (KD_RULES, KP_RULES, FuzzyGainTuner, LeastSquaresError,
                                RecursiveLeastSquares, batch_least_squares, project_centers)
from wmr_design.runtime.least_squares import CenterAdapter, reference_target


def _samples(n, seed=0):
    rng = np.random.default_rng(seed)
    phi = rng.dirichlet(np.ones(3), size=n)      # like deltas: >= 0, sum to 1
    return phi, phi @ np.array([0.1, 0.55, 0.9]) + 0.05 * rng.standard_normal(n)


def test_batch_is_eq20_and_matches_lstsq():
    phi, u = _samples(40)
    beta = batch_least_squares(phi, u)
    assert beta == pytest.approx(np.linalg.inv(phi.T @ phi) @ phi.T @ u, abs=1e-9)
    assert beta == pytest.approx(np.linalg.lstsq(phi, u, rcond=None)[0], abs=1e-9)


def test_rls_lambda_one_equals_batch_with_prior():
    phi, u = _samples(200, seed=1)
    theta0, p0 = [0.0, 0.5, 1.0], 3.0
    rls = RecursiveLeastSquares(theta0, 1.0, p0)
    for row, y in zip(phi, u):
        rls.update(row, y)
    assert rls.theta == pytest.approx(batch_least_squares(phi, u, prior=(theta0, p0)), abs=1e-9)
    info = phi.T @ phi + np.eye(3) / p0
    assert rls.covariance == pytest.approx(np.linalg.inv(info), abs=1e-9)


def test_rls_lambda_one_from_batch_equals_eq20_on_all_samples():
    phi, u = _samples(300, seed=2)
    rls = RecursiveLeastSquares.from_batch(phi[:5], u[:5])
    for row, y in zip(phi[5:], u[5:]):
        rls.update(row, y)
    assert rls.theta == pytest.approx(batch_least_squares(phi, u), abs=1e-9)


def test_rls_with_forgetting_equals_weighted_batch():
    phi, u = _samples(150, seed=3)
    lam = 0.97
    rls = RecursiveLeastSquares.from_batch(phi[:6], u[:6], forgetting=lam)
    for row, y in zip(phi[6:], u[6:]):
        rls.update(row, y)
    assert rls.theta == pytest.approx(batch_least_squares(phi, u, forgetting=lam), abs=1e-9)
    rls2 = RecursiveLeastSquares([0, 0.5, 1], lam, 0.5, max_variance=np.inf)
    for row, y in zip(phi, u):
        rls2.update(row, y)
    assert rls2.theta == pytest.approx(
        batch_least_squares(phi, u, forgetting=lam, prior=([0, 0.5, 1], 0.5)), abs=1e-9)


def test_covariance_is_capped_with_forgetting_and_no_excitation():
    rls = RecursiveLeastSquares([0, 0.5, 1], 0.99, 10.0)
    for _ in range(5000):
        rls.update([1.0, 0.0, 0.0], 0.2)   # only S excited: P_MM, P_BB would grow as 0.99^-n
    assert np.all(np.diag(rls.covariance) <= 10.0 + 1e-9)
    assert np.all(np.linalg.eigvalsh(rls.covariance) > 0)
    assert rls.theta[0] == pytest.approx(0.2, abs=1e-9)


def test_singular_batch_is_reported():
    phi = np.array([[1.0, 0.0, 0.0]] * 5)
    with pytest.raises(LeastSquaresError, match="excite"):
        batch_least_squares(phi, np.ones(5))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3, 3, allow_nan=False), min_size=3, max_size=3))
def test_projection_ordered_and_bounded(theta):
    c = project_centers(theta, 0.0, 1.0)
    assert 0.0 <= c[0] <= c[1] <= c[2] <= 1.0
    if 0.0 <= theta[0] <= theta[1] <= theta[2] <= 1.0:
        assert c == theta       # inactive when already feasible


def test_reference_target_directions():
    # e > 0 decaying more slowly than the model (mismatch > 0): raise k_p, lower k_D
    assert reference_target(0.5, 0.4, 0.5, gain=0.2, sign=1.0) == pytest.approx(0.54)
    assert reference_target(0.5, 0.4, 0.5, gain=0.2, sign=-1.0) == pytest.approx(0.46)
    # decaying faster (mismatch < 0): the opposite; and clipped to the range
    assert reference_target(0.5, 0.4, -0.5, gain=0.2, sign=1.0) == pytest.approx(0.46)
    assert reference_target(0.99, 1.0, 1.0, gain=0.2, sign=1.0) == 1.0
    # on the reference model the target is the current output
    assert reference_target(0.3, 0.7, 0.0, gain=0.2, sign=1.0) == 0.3


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_adapted_centres_stay_ordered_and_bounded(seed):
    rng = np.random.default_rng(seed)
    s = LeastSquaresSettings(forgetting_factor=0.9, initial_covariance=1e3, adaptation_gain=5.0,
                             center_low=0.1, center_high=0.9)
    tuner = FuzzyGainTuner(KD_RULES, (0.1, 0.5, 0.9))
    adapter = CenterAdapter(tuner, s, -1.0)
    for e, de, m in rng.uniform(-1, 1, (200, 3)):
        d = tuner.strengths(e, de)
        adapter.update(*d, tuner.evaluate(e, de), e, m)
        c = tuner.centers
        assert 0.1 <= c[0] <= c[1] <= c[2] <= 0.9


def test_slow_decay_raises_kp_centres():
    """A loop whose error decays more slowly than the reference model (tau) ends with
    larger k_p centres on the fired sets and smaller k_D ones."""
    s = LeastSquaresSettings(reference_time_constant=0.3)
    kp = FuzzyGainTuner(KP_RULES)
    kd = FuzzyGainTuner(KD_RULES)
    ap, ad = CenterAdapter(kp, s, 1.0), CenterAdapter(kd, s, -1.0)
    e, dt, tau_plant = 0.04, 1e-3, 3.0       # plant decays 10x slower than the model
    for _ in range(2000):
        de = -e / tau_plant
        en, dn = e / 0.05, de / 0.2
        m = float(np.clip((de + e / 0.3) / 0.2, -1, 1))
        ap.update(*kp.strengths(en, dn), kp.evaluate(en, dn), min(en, 1.0), m)
        ad.update(*kd.strengths(en, dn), kd.evaluate(en, dn), min(en, 1.0), m)
        e += de * dt
    assert kp.centers[0] > 0.05          # S raised (the sets fired near de = ZE are S)
    assert kd.centers[1] < 0.5 - 0.05    # M lowered (ZE/PS row, ZE column is M)


def test_bad_rls_arguments():
    with pytest.raises(LeastSquaresError, match="forgetting"):
        RecursiveLeastSquares([0, 0.5, 1], 1.5)
    with pytest.raises(LeastSquaresError, match="theta0"):
        RecursiveLeastSquares([0, 1])
    with pytest.raises(LeastSquaresError, match="covariance"):
        RecursiveLeastSquares([0, 0.5, 1], 1.0, -1.0)


def test_adapter_is_rls_towards_reference_target_then_projection():
    s = LeastSquaresSettings(forgetting_factor=0.98, adaptation_gain=0.7)
    tuner = FuzzyGainTuner(KP_RULES)
    adapter = CenterAdapter(tuner, s, 1.0)
    twin = RecursiveLeastSquares([0.0, 0.5, 1.0], 0.98, s.initial_covariance)
    rng = np.random.default_rng(11)
    for e, de, m in rng.uniform(-1, 1, (100, 3)):
        d = tuner.strengths(e, de)
        u = tuner.evaluate(e, de)
        adapter.update(*d, u, e, m)
        twin.update(d, reference_target(u, e, m, gain=0.7, sign=1.0))
        assert adapter.rls.theta == pytest.approx(twin.theta, abs=1e-12)
        assert tuner.centers == pytest.approx(project_centers(twin.theta, 0.0, 1.0), abs=1e-12)
