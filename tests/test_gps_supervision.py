"""Known answers for the critic's supervision Q-values (gddpg.gps.supervision)."""

from __future__ import annotations

import numpy as np
import pytest
from _gps_lq import lq_problem, random_policy

from gddpg.gps import (
    QuadraticCost,
    Samples,
    lqr,
    monte_carlo_q_values,
    quadratic_q_values,
    reward_q_function,
    supervision_q_values,
)


def _split_cost(T=12, seed=0):
    """An LQ problem whose cost has linear terms, constants and an action constant, like an expansion."""
    rng = np.random.default_rng(seed)
    dyn, cost = lq_problem(rng, T=T, dX=3, dU=2, noise=0.05)
    c = 0.2 * rng.standard_normal((T, 5))
    const = rng.uniform(0.5, 1.0, T)
    cost = QuadraticCost(cost.C, c, const, cost.C_final, 0.1 * rng.standard_normal(3), 0.3, action_const=0.3 * const)
    return rng, dyn, cost


def _rewards(cost: QuadraticCost, X, U):
    """r_t = -(action part of cost_t at (x_t, u_t) + state part of cost_{t+1} at x_{t+1}): the env's alignment."""
    dX = cost.dX
    Z = np.concatenate([X[:, :-1], U], axis=2)
    full = 0.5 * np.einsum("nti,tij,ntj->nt", Z, cost.C, Z) + np.einsum("nti,ti->nt", Z, cost.c) + cost.const
    xs = X[:, :-1]
    state = (
        0.5 * np.einsum("nti,tij,ntj->nt", xs, cost.C[:, :dX, :dX], xs)
        + np.einsum("nti,ti->nt", xs, cost.c[:, :dX])
        + cost.const
        - cost.action_const
    )
    action = full - state
    xT = X[:, -1]
    final = 0.5 * np.einsum("ni,ij,nj->n", xT, cost.C_final, xT) + xT @ cost.c_final + cost.const_final
    next_state = np.concatenate([state[:, 1:], final[:, None]], axis=1)
    return -(action + next_state)


@pytest.mark.parametrize("gamma", [1.0, 0.9])
def test_quadratic_q_of_policy_matches_monte_carlo_returns(gamma):
    rng, dyn, cost = _split_cost()
    p = random_policy(rng, cost.T, 3, 2, scale=0.2)
    X, U = dyn.sample(p, 20000, np.random.default_rng(1))
    q = quadratic_q_values(X, U, dyn, cost, p, discount=gamma)
    mc = monte_carlo_q_values(_rewards(cost, X, U), discount=gamma)
    # E[Q(x_t, u_t)] = E[return from t] at every t; Q has far less variance than the returns
    se = mc.std(axis=0) / np.sqrt(mc.shape[0])
    assert np.all(np.abs(q.mean(axis=0) - mc.mean(axis=0)) < 4 * se + 1e-6)
    assert np.all(q.std(axis=0)[:-1] < mc.std(axis=0)[:-1])


def test_plain_backward_pass_q_is_maximized_by_the_lqr_controller():
    rng, dyn, cost = _split_cost(seed=2)
    H, g, _ = reward_q_function(dyn, cost, policy=None)
    opt, info = lqr(dyn, cost)
    dX = 3
    for t in range(cost.T):
        # dQ/du = 0 at u = K x + k for any x: H_uu K + H_ux = 0 and H_uu k + g_u = 0
        np.testing.assert_allclose(H[t, dX:, dX:] @ opt.K[t] + H[t, dX:, :dX], 0.0, atol=1e-8)
        np.testing.assert_allclose(H[t, dX:, dX:] @ opt.k[t] + g[t, dX:], 0.0, atol=1e-8)
    # with gamma = 1 the u-dependent part is the LQG Q-function's
    np.testing.assert_allclose(H[:, dX:, :], info.Q[:, dX:, :], rtol=1e-9, atol=1e-9)


def test_monte_carlo_known_answer_and_dispatch():
    R = np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 2.0]])
    np.testing.assert_allclose(monte_carlo_q_values(R, 0.5), [[1.75, 1.5, 1.0], [0.5, 1.0, 2.0]])
    s = Samples(X=np.zeros((2, 4, 1)), U=np.zeros((2, 3, 1)), obs=np.zeros((2, 4, 1)), R=R, success=np.zeros(2, bool))
    np.testing.assert_allclose(supervision_q_values(s, "monte_carlo", discount=0.5), monte_carlo_q_values(R, 0.5))
    with pytest.raises(ValueError, match="method must be one of"):
        supervision_q_values(s, "td")
    with pytest.raises(ValueError, match="needs dynamics"):
        supervision_q_values(s, "quadratic")
    with pytest.raises(ValueError, match="discount must be"):
        monte_carlo_q_values(R, 1.5)


def test_monte_carlo_stationary_tail_continues_the_last_reward():
    # r = (1, 2), gamma 0.5, then 2 forever: V_1 = 2 / (1 - 0.5) = 4, V_0 = 1 + 0.5 * 4 = 3
    np.testing.assert_allclose(monte_carlo_q_values(np.array([[1.0, 2.0]]), 0.5, stationary_tail=True), [[3.0, 4.0]])
    with pytest.raises(ValueError, match="stationary_tail needs discount < 1"):
        monte_carlo_q_values(np.array([[1.0, 2.0]]), 1.0, stationary_tail=True)
