"""Known answers for fit_dynamics, the GMM prior and linearize_policy (gddpg.gps.dynamics, gddpg.gps.policy)."""

from __future__ import annotations

import numpy as np
import pytest
from _gps_lq import random_pd, random_system

from gddpg.gps import (
    DynamicsPrior,
    GaussianMixture,
    LinearGaussianDynamics,
    LinearGaussianPolicy,
    fit_dynamics,
    linearize_policy,
)


def _system(seed: int, T: int):
    rng = np.random.default_rng(seed)
    dX, dU = 3, 2
    A, B = random_system(rng, dX, dU, radius=0.9)
    c = 0.3 * rng.standard_normal(dX)
    W = 0.01 * random_pd(rng, dX, 0.5)
    dyn = LinearGaussianDynamics.time_invariant(A, B, T, c=c, cov=W, x0_mean=np.zeros(dX), x0_cov=np.eye(dX))
    return dyn, np.hstack([A, B]), c, W


def _errors(fit: LinearGaussianDynamics, AB, c, W):
    return (np.abs(fit.F - AB).max(), np.abs(fit.f - c).max(), np.abs(fit.cov - W).max() / np.abs(W).max())


def test_fit_dynamics_recovers_system_with_shrinking_error():
    dyn, AB, c, W = _system(0, T=4)
    policy = LinearGaussianPolicy.constant(4, 3, 2, 1.0)
    errs = []
    for n in (50, 500, 5000):
        X, U = dyn.sample(policy, n, np.random.default_rng(n))
        errs.append(_errors(fit_dynamics(X, U, regularization=0.0), AB, c, W))
    errs = np.array(errs)  # (3 sizes, F/f/cov)
    assert np.all(np.diff(errs, axis=0) < 0), errs  # every error shrinks with N
    # ~1/sqrt(N): 100x the samples, at least ~4x smaller error
    assert np.all(errs[-1] < errs[0] / 4), errs
    assert errs[-1, 0] < 0.01 and errs[-1, 1] < 0.01 and errs[-1, 2] < 0.1
    fit = fit_dynamics(X, U)
    np.testing.assert_allclose(fit.x0_mean, X[:, 0].mean(axis=0))
    np.testing.assert_allclose(np.diag(fit.x0_cov), X[:, 0].var(axis=0))


def test_gmm_prior_reduces_error_with_few_samples():
    T = 40
    dyn, AB, c, W = _system(1, T=T)
    policy = LinearGaussianPolicy.constant(T, 3, 2, 1.0)
    X, U = dyn.sample(policy, 4, np.random.default_rng(2))  # 4 samples per step, 5 regressors + offset: underdetermined
    prior = DynamicsPrior()
    prior.update(X, U)  # pooled over all 40 steps: 160 points
    plain = _errors(fit_dynamics(X, U), AB, c, W)
    with_prior = _errors(fit_dynamics(X, U, prior), AB, c, W)
    assert with_prior[0] < 0.5 * plain[0] and with_prior[1] < 0.5 * plain[1], (plain, with_prior)
    assert with_prior[0] < 0.5


def test_prior_keeps_last_trajectories_and_checks_shapes():
    dyn, *_ = _system(2, T=5)
    policy = LinearGaussianPolicy.constant(5, 3, 2, 1.0)
    prior = DynamicsPrior(max_trajectories=6)
    for i in range(3):
        prior.update(*dyn.sample(policy, 4, np.random.default_rng(i)))
    assert prior.X.shape == (6, 6, 3) and prior.U.shape == (6, 5, 2)
    with pytest.raises(ValueError, match="must match the prior"):
        prior.update(np.zeros((2, 7, 3)), np.zeros((2, 6, 2)))
    with pytest.raises(ValueError, match="no data"):
        fit_dynamics(*dyn.sample(policy, 4, np.random.default_rng(0)), DynamicsPrior())


def test_zero_variance_state_dimension_gives_no_nan():
    dyn, *_ = _system(3, T=6)
    policy = LinearGaussianPolicy.constant(6, 3, 2, 1.0)
    X, U = dyn.sample(policy, 5, np.random.default_rng(0))
    X = np.concatenate([X, np.zeros((5, 7, 1)), np.full((5, 7, 1), 3.0)], axis=2)  # a constant 0 and a constant 3
    prior = DynamicsPrior()
    prior.update(X, U)
    for p in (None, prior):
        fit = fit_dynamics(X, U, p)
        for arr in (fit.F, fit.f, fit.cov, fit.x0_cov):
            assert np.all(np.isfinite(arr))
        assert np.all(np.linalg.eigvalsh(fit.cov) > -1e-12)
        assert np.all(np.diag(fit.x0_cov) >= 1e-6)
        # the constant coordinate is predicted as constant at the samples
        Z = np.concatenate([X[:, :-1], U], axis=2)
        pred = np.einsum("tj,ntj->nt", fit.F[:, 4], Z) + fit.f[:, 4]
        np.testing.assert_allclose(pred, 3.0, atol=1e-6)
        assert np.all(fit.cov[:, 4, 4] < 1e-6)  # at most the GMM regularizer leaks in


def test_fit_dynamics_rejects_bad_shapes():
    with pytest.raises(ValueError, match="U must have shape"):
        fit_dynamics(np.zeros((3, 5, 2)), np.zeros((3, 5, 1)))
    with pytest.raises(ValueError, match="finite"):
        fit_dynamics(np.full((3, 5, 2), np.nan), np.zeros((3, 4, 1)))
    with pytest.raises(ValueError, match="regularization must be"):
        fit_dynamics(np.zeros((3, 5, 2)), np.zeros((3, 4, 1)), regularization=-1.0)


def test_gmm_recovers_separated_clusters():
    rng = np.random.default_rng(0)
    a = rng.normal([0.0, 0.0], 0.1, size=(300, 2))
    b = rng.normal([5.0, 5.0], 0.3, size=(100, 2))
    gmm = GaussianMixture()
    gmm.fit(np.vstack([a, b]), 2)
    order = np.argsort(gmm.means[:, 0])
    np.testing.assert_allclose(gmm.means[order], [[0, 0], [5, 5]], atol=0.1)
    np.testing.assert_allclose(gmm.weights[order], [0.75, 0.25], atol=0.01)
    prior = gmm.moments(b[:10])  # query points from cluster b: the prior is cluster b
    np.testing.assert_allclose(prior.mu0, [5, 5], atol=0.1)
    assert prior.m == 1.0 and prior.n0 == pytest.approx((400 - 2 - 2) / 400)


def test_linearize_policy_recovers_linear_actor():
    rng = np.random.default_rng(0)
    T, dX, dU, N = 6, 4, 2, 200
    K = rng.standard_normal((T, dU, dX))
    k = rng.standard_normal((T, dU))
    X = rng.standard_normal((N, T, dX))
    actions = np.einsum("tij,ntj->nti", K, X) + k
    noise = 0.01 * np.eye(dU)
    for use_prior in (False, True):
        lin = linearize_policy(X, actions, noise, use_prior=use_prior)
        np.testing.assert_allclose(lin.K, K, atol=1e-3)
        np.testing.assert_allclose(lin.k, k, atol=1e-3)
        extra = lin.cov - noise  # the linearization error's covariance, PSD
        assert np.all(np.linalg.eigvalsh(extra) > -1e-12)
        if not use_prior:  # exact fit: only the exploration noise is left
            np.testing.assert_allclose(lin.cov, np.broadcast_to(noise, (T, dU, dU)), atol=1e-6)
        else:  # the pooled prior (one pseudo-sample against 200) adds a little of the other steps' spread
            assert np.max(np.linalg.eigvalsh(extra)) < 0.5 * noise[0, 0]
    with pytest.raises(ValueError, match="noise_cov must be positive definite"):
        linearize_policy(X, actions, np.zeros((dU, dU)))
    with pytest.raises(ValueError, match="noise_cov must have shape"):
        linearize_policy(X, actions, np.eye(3))
