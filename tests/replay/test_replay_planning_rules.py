"""Pure planning rules against hand values and closed forms."""

import numpy as np
import pytest

from neurorl.rules.planning import (
    arrival_priority,
    bellman_residual,
    policy_evaluation,
    prioritized_sweeping_priority,
    q_value_backup,
    sample_weighted_priority,
    state_values,
    value_iteration,
)


def deterministic_chain(n_states, reward):
    """s -> s+1 with one action; the last state is terminal; reward on entering it."""
    transition = np.zeros((n_states, 1, n_states))
    r = np.zeros((n_states, 1))
    for s in range(n_states - 1):
        transition[s, 0, s + 1] = 1.0
    transition[-1, 0, -1] = 1.0
    r[n_states - 2, 0] = reward
    terminal = np.zeros(n_states, bool)
    terminal[-1] = True
    return transition, r, terminal


@pytest.mark.parametrize("gamma", [0.5, 0.9, 0.99])
def test_value_iteration_on_a_deterministic_chain_equals_gamma_k_r(gamma):
    n, reward = 7, 2.5
    transition, r, terminal = deterministic_chain(n, reward)
    q, n_iters = value_iteration(transition, r, gamma, tol=1e-13, terminal=terminal)
    k = np.arange(n - 2, -1, -1)  # steps from each state to the rewarded transition
    np.testing.assert_allclose(q[: n - 1, 0], gamma**k * reward, rtol=0, atol=1e-12)
    assert n_iters <= n + 1


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9, 0.95])
def test_constant_reward_gives_one_over_one_minus_gamma(gamma):
    rng = np.random.default_rng(0)
    transition = rng.random((4, 3, 4))
    transition /= transition.sum(-1, keepdims=True)
    q, _ = value_iteration(transition, np.ones((4, 3)), gamma, tol=1e-13)
    np.testing.assert_allclose(q, 1.0 / (1.0 - gamma), rtol=1e-10)


def test_value_iteration_respects_allowed_actions():
    transition = np.zeros((2, 2, 2))
    transition[:, :, 1] = 1.0
    reward = np.array([[0.0, 0.0], [1.0, 10.0]])
    allowed = np.array([[True, True], [True, False]])
    q, _ = value_iteration(transition, reward, 0.5, allowed=allowed)
    # V(1) = 1 + 0.5 V(1) = 2 (action 1 of state 1 is not allowed)
    assert q[0, 0] == pytest.approx(1.0)
    assert state_values(q, allowed)[1] == pytest.approx(2.0)


def test_policy_evaluation_equals_the_linear_solve():
    rng = np.random.default_rng(1)
    n_states, n_actions, gamma = 5, 2, 0.9
    transition = rng.random((n_states, n_actions, n_states))
    transition /= transition.sum(-1, keepdims=True)
    reward = rng.normal(size=(n_states, n_actions))
    policy = rng.random((n_states, n_actions))
    policy /= policy.sum(-1, keepdims=True)
    q, _ = policy_evaluation(transition, reward, gamma, policy, tol=1e-13)
    p_pi = np.einsum("sat,tb->satb", transition, policy).reshape(n_states * n_actions, -1)
    exact = np.linalg.solve(np.eye(n_states * n_actions) - gamma * p_pi, reward.ravel())
    np.testing.assert_allclose(q.ravel(), exact, atol=1e-10)


def test_bellman_residual_vanishes_at_q_star_and_matches_eq_8():
    rng = np.random.default_rng(2)
    transition = rng.random((3, 2, 3))
    transition /= transition.sum(-1, keepdims=True)
    reward = rng.normal(size=(3, 2, 3))
    q_star, _ = value_iteration(transition, reward, 0.8, tol=1e-14)
    assert np.abs(bellman_residual(q_star, transition, reward, 0.8)).max() < 1e-12
    q = rng.normal(size=(3, 2))
    v = q.max(-1)
    by_hand = np.einsum("sat,sat->sa", transition, reward + 0.8 * v[None, None, :]) - q
    np.testing.assert_allclose(bellman_residual(q, transition, reward, 0.8), by_hand)


def test_q_value_backup_and_priorities_by_hand():
    # 1 + 0.9 * (0.25 * 2 + 0.75 * 4) = 1 + 0.9 * 3.5 = 4.15
    assert float(q_value_backup([0.25, 0.75], 1.0, 0.9, [2.0, 4.0])) == pytest.approx(4.15)
    batched = q_value_backup([[1.0, 0.0], [0.0, 1.0]], [0.0, 1.0], 0.5, [2.0, 4.0])
    np.testing.assert_allclose(batched, [1.0, 3.0])
    assert prioritized_sweeping_priority(0.2, 0.7) == pytest.approx(0.5)
    assert arrival_priority(0.5, 0.4) == pytest.approx(0.2)
    assert sample_weighted_priority(0.5, 1.0, 0.9, 2.0, 0.3) == pytest.approx(0.5 * 2.5)


def test_rules_do_not_modify_their_inputs():
    transition, r, terminal = deterministic_chain(4, 1.0)
    copies = [transition.copy(), r.copy(), terminal.copy()]
    value_iteration(transition, r, 0.9, terminal=terminal)
    for original, copy in zip([transition, r, terminal], copies, strict=True):
        np.testing.assert_array_equal(original, copy)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tol": 0.0}, "tol must be > 0"),
        ({"gamma": 1.5}, "gamma must lie"),
        ({"max_iterations": 2, "gamma": 0.99}, "did not converge"),
    ],
)
def test_value_iteration_bad_input(kwargs, message):
    transition, _, _ = deterministic_chain(4, 1.0)
    transition[-1, 0, -1] = 1.0
    args = {"gamma": 0.9, **kwargs}
    with pytest.raises(ValueError, match=message):
        value_iteration(transition, np.ones((4, 1)), **args)


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match="transition must have shape"):
        value_iteration(np.ones((2, 2)), np.ones((2, 2)), 0.9)
    with pytest.raises(ValueError, match="reward must have shape"):
        value_iteration(np.ones((2, 1, 2)) / 2, np.ones(3), 0.9)
