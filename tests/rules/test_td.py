"""TD rules against hand-computed values, the lecture's worked example and batched = scalar."""

import numpy as np
import pytest

from neurorl.rules import (
    actor_critic_td,
    apply_actor_critic,
    expected_sarsa_td,
    q_learning_td,
    sarsa_td,
    td0_error,
    td0_update,
)


def test_td0_lecture_worked_example():
    # Lecture 000: alpha = gamma = 0.9, chain s0 -> s1 -> terminal, reward 1 on the last step.
    v = np.zeros(2)
    v[1], d = td0_update(v[1], 1.0, 0.0, 0.0, alpha=0.9)  # trial 1, last state
    assert d == pytest.approx(1.0) and v[1] == pytest.approx(0.9)
    v[0], d = td0_update(v[0], 0.0, 0.9, v[1], alpha=0.9)  # trial 2, state before
    assert d == pytest.approx(0.81, abs=1e-12) and v[0] == pytest.approx(0.729, abs=1e-12)
    v[1], d = td0_update(v[1], 1.0, 0.0, 0.0, alpha=0.9)
    assert d == pytest.approx(0.1, abs=1e-12) and v[1] == pytest.approx(0.99, abs=1e-12)


def test_q_learning_sarsa_expected_sarsa_hand_values():
    q_s = np.array([0.2, 0.5, -1.0])
    q_next = np.array([1.0, 3.0, 2.0])
    # r + gamma * max - Q(s,a) = 1 + 0.5 * 3 - 0.5 = 2.0
    assert float(q_learning_td(q_s, 1, 1.0, 0.5, q_next)) == pytest.approx(2.0)
    # SARSA with a' = 2: 1 + 0.5 * 2 - 0.5 = 1.5
    assert float(sarsa_td(q_s, 1, 1.0, 0.5, q_next, 2)) == pytest.approx(1.5)
    # expected: pi = (0.5, 0.25, 0.25): E = 0.5 + 0.75 + 0.5 = 1.75 -> 1 + 0.875 - 0.5
    probs = np.array([0.5, 0.25, 0.25])
    assert float(expected_sarsa_td(q_s, 1, 1.0, 0.5, q_next, probs)) == pytest.approx(1.375)
    # terminal successor: no bootstrap
    assert float(q_learning_td(q_s, 0, 1.0, 0.0, q_next)) == pytest.approx(0.8)


def test_expected_sarsa_with_greedy_policy_is_q_learning():
    rng = np.random.default_rng(3)
    q_s, q_next = rng.normal(size=(2, 5, 4))
    greedy = np.eye(4)[q_next.argmax(-1)]
    a = rng.integers(0, 4, size=5)
    np.testing.assert_allclose(
        expected_sarsa_td(q_s, a, 0.3, 0.9, q_next, greedy), q_learning_td(q_s, a, 0.3, 0.9, q_next)
    )


@pytest.mark.parametrize("rule", ["q", "sarsa", "expected", "td0"])
def test_batched_equals_per_agent(rule):
    rng = np.random.default_rng(0)
    batch, n_actions = 7, 4
    q_s, q_next = rng.normal(size=(2, batch, n_actions))
    a, a_next = rng.integers(0, n_actions, size=(2, batch))
    r = rng.normal(size=batch)
    disc = rng.uniform(0, 1, size=batch)
    probs = rng.dirichlet(np.ones(n_actions), size=batch)

    def one(i=None):
        sl = slice(None) if i is None else i
        if rule == "q":
            return q_learning_td(q_s[sl], a[sl], r[sl], disc[sl], q_next[sl])
        if rule == "sarsa":
            return sarsa_td(q_s[sl], a[sl], r[sl], disc[sl], q_next[sl], a_next[sl])
        if rule == "expected":
            return expected_sarsa_td(q_s[sl], a[sl], r[sl], disc[sl], q_next[sl], probs[sl])
        return td0_error(q_s[sl, 0], r[sl], disc[sl], q_next[sl, 0])

    batched = one()
    assert batched.shape == (batch,)
    np.testing.assert_allclose(batched, [float(one(i)) for i in range(batch)])


def test_rules_do_not_mutate_inputs():
    q_s, q_next = np.ones(3), np.arange(3.0)
    before = (q_s.copy(), q_next.copy())
    q_learning_td(q_s, 0, 1.0, 0.9, q_next)
    np.testing.assert_array_equal(q_s, before[0])
    np.testing.assert_array_equal(q_next, before[1])


def test_actor_critic_updates_critic_and_actor_with_same_error():
    v = np.zeros((2, 3))
    prefs = np.zeros((2, 3, 2))
    delta = actor_critic_td(v[[0, 1], [0, 2]], [1.0, 0.0], 0.9, v[[0, 1], [1, 0]])
    new_v, new_p = apply_actor_critic(
        v, prefs, np.array([0, 2]), np.array([1, 0]), delta, alpha_critic=0.5, alpha_actor=0.25
    )
    assert new_v[0, 0] == pytest.approx(0.5) and new_v[1, 2] == 0.0
    assert new_p[0, 0, 1] == pytest.approx(0.25) and new_p.sum() == pytest.approx(0.25)
    assert v.sum() == 0.0 and prefs.sum() == 0.0  # inputs untouched
