"""Action selection: softmax stability and masks, epsilon-greedy, sampling statistics."""

import numpy as np
import pytest

from neurorl.rules import (
    epsilon_greedy_probabilities,
    greedy_random_tiebreak,
    sample_categorical,
    softmax_probabilities,
)


def test_softmax_hand_values_and_stability():
    p = softmax_probabilities([0.0, np.log(3.0)], beta=1.0)
    np.testing.assert_allclose(p, [0.25, 0.75])
    # beta * Q = 1e5 would overflow exp without the max subtraction
    p = softmax_probabilities([1e5, 1e5 - 1.0], beta=1.0)
    np.testing.assert_allclose(p, [1 / (1 + np.exp(-1)), np.exp(-1) / (1 + np.exp(-1))])
    assert np.all(np.isfinite(p))


def test_softmax_beta_zero_is_uniform_over_allowed():
    p = softmax_probabilities([5.0, -2.0, 1.0, 9.0], beta=0.0, mask=[True, False, True, True])
    np.testing.assert_allclose(p, [1 / 3, 0.0, 1 / 3, 1 / 3])


def test_softmax_batched_equals_rows():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(6, 5))
    mask = rng.random((6, 5)) < 0.7
    mask[:, 0] = True
    beta = rng.uniform(0.5, 5, size=6)
    batched = softmax_probabilities(q, beta, mask)
    for i in range(6):
        np.testing.assert_allclose(batched[i], softmax_probabilities(q[i], beta[i], mask[i]))


def test_all_false_mask_is_refused():
    with pytest.raises(ValueError, match="no allowed action"):
        softmax_probabilities([[1.0, 2.0]], 1.0, mask=[[False, False]])
    with pytest.raises(ValueError, match="beta"):
        softmax_probabilities([1.0, 2.0], -1.0)


def test_epsilon_greedy_with_mask_and_ties():
    p = epsilon_greedy_probabilities([3.0, 9.0, 3.0, 1.0], 0.3, mask=[True, False, True, True])
    # greedy among allowed: actions 0 and 2 tie at 3.0
    np.testing.assert_allclose(p, [0.1 + 0.35, 0.0, 0.1 + 0.35, 0.1])
    with pytest.raises(ValueError, match="epsilon"):
        epsilon_greedy_probabilities([1.0], 1.5)


def test_sampling_matches_probabilities_statistically():
    rng = np.random.default_rng(42)
    probs = np.array([0.1, 0.0, 0.6, 0.3])
    n = 20000
    draws = sample_categorical(np.broadcast_to(probs, (n, 4)), rng)
    counts = np.bincount(draws, minlength=4) / n
    assert counts[1] == 0.0  # a zero-probability action is never drawn
    # each frequency within 5 standard errors
    se = np.sqrt(probs * (1 - probs) / n)
    assert np.all(np.abs(counts - probs) <= 5 * se + 1e-12)


def test_greedy_tiebreak_is_uniform_among_ties():
    rng = np.random.default_rng(7)
    draws = greedy_random_tiebreak(np.broadcast_to([1.0, 5.0, 5.0, 0.0], (4000, 4)), rng)
    assert set(np.unique(draws)) == {1, 2}
    assert abs(np.mean(draws == 1) - 0.5) < 0.05
