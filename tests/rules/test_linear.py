"""The linear Q-learner with one-hot features equals tabular Q-learning (lecture 004)."""

import numpy as np

from neurorl.rules import linear_q_update, linear_q_values, q_learning_td


def test_hebbian_rule_with_one_hot_is_tabular_q_learning():
    rng = np.random.default_rng(0)
    n_states, n_actions, eta, gamma = 5, 3, 0.3, 0.9
    w = np.zeros((n_actions, n_states))
    q = np.zeros((n_states, n_actions))
    eye_s, eye_a = np.eye(n_states), np.eye(n_actions)
    for _ in range(200):
        s, a, s2 = rng.integers(0, n_states), rng.integers(0, n_actions), rng.integers(0, n_states)
        r = float(rng.normal())
        q_sa = linear_q_values(w, eye_s[s])
        delta = q_learning_td(q_sa, a, r, gamma, linear_q_values(w, eye_s[s2]))
        w = linear_q_update(w, eye_s[s], eye_a[a], delta, eta)
        q[s, a] += eta * float(q_learning_td(q[s], a, r, gamma, q[s2]))
    np.testing.assert_allclose(w.T, q, atol=1e-12)


def test_update_is_outer_product_increment():
    w = linear_q_update(np.ones((2, 2)), [1.0, 2.0], [0.0, 1.0], delta=0.5, learning_rate=2.0)
    np.testing.assert_allclose(w, [[1.0, 1.0], [2.0, 3.0]])
