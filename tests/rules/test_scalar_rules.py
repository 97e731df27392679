"""The scalar rules of :mod:`neurorl.rules.scalar` against hand values and their batch forms.

Each rule is written once, in ``rules.scalar``; the numpy batch forms (``rules.td``,
``rules.selection``, ``rules.planning``) compute the same quantities for many agents at once.
These tests pin both to hand-computed numbers and to each other, so that a change to either
(a wrong power of gamma, an identity shuffle, an off-by-one in the inverse CDF) fails here.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from neurorl.rules import (
    q_learning_td,
    q_value_backup,
    sample_categorical,
    softmax_probabilities,
)
from neurorl.rules.scalar import (
    HAVE_NUMBA,
    backup_term,
    inverse_cdf_index,
    q_learning_increment,
    shuffle_in_place,
    softmax_sample,
)


def test_q_learning_increment_by_hand_and_equal_to_the_batch_td_error() -> None:
    # alpha 0.5, gamma 0.9: 0.5 * (1 + 0.9 * 2 - 0.4) = 1.2; terminal: 0.5 * (1 - 0.4) = 0.3
    assert q_learning_increment(0.4, 1.0, 0.9, 2.0, False, 0.5) == pytest.approx(1.2, abs=1e-15)
    assert q_learning_increment(0.4, 1.0, 0.9, 2.0, True, 0.5) == pytest.approx(0.3, abs=1e-15)
    rng = np.random.default_rng(0)
    for _ in range(200):
        q_sa, r, v, alpha, gamma = (
            rng.normal(),
            rng.normal(),
            rng.normal(),
            rng.random(),
            rng.random(),
        )
        batch = alpha * float(q_learning_td([q_sa], 0, r, gamma, [v]))
        assert q_learning_increment(q_sa, r, gamma, v, False, alpha) == batch  # same float ops


def test_backup_terms_sum_to_the_batch_eq4_backup() -> None:
    # two successors: 0.75 * (0 + 0.9 * 0.4) + 0.25 * (1 + 0.9 * 0) = 0.52
    total = backup_term(0.75, 0.0, 0.9, 0.4) + backup_term(0.25, 1.0, 0.9, 0.0)
    assert total == pytest.approx(0.52, abs=1e-15)
    rng = np.random.default_rng(1)
    for _ in range(100):
        p = rng.dirichlet(np.ones(5))
        reward, v, gamma = rng.normal(), rng.normal(size=5), rng.random()
        terms = sum(backup_term(p[k], reward, gamma, v[k]) for k in range(5))
        assert terms == pytest.approx(float(q_value_backup(p, reward, gamma, v)), abs=1e-12)


def test_inverse_cdf_index_intervals_and_the_batch_sampler() -> None:
    cumulative = np.array([0.2, 0.2, 0.7, 1.0])  # action 1 has zero weight: never drawn
    assert [inverse_cdf_index(cumulative, u) for u in (0.0, 0.19, 0.2, 0.69, 0.7, 0.999)] == [
        0, 0, 2, 2, 3, 3,
    ]  # fmt: skip
    probs = np.array([[0.2, 0.0, 0.5, 0.3]] * 500)
    seed = 7
    batch = sample_categorical(probs, np.random.default_rng(seed))
    draws = np.random.default_rng(seed).random(500)
    scalar = [inverse_cdf_index(np.cumsum(probs[k]), draws[k]) for k in range(500)]
    assert batch.tolist() == scalar


def test_softmax_sample_follows_eq2_and_agrees_with_the_batch_form() -> None:
    rng = np.random.default_rng(2)
    for _ in range(300):
        q = rng.normal(size=4) * 3
        allowed = rng.random(4) < 0.7
        allowed[rng.integers(4)] = True
        beta, u = rng.random() * 5, rng.random()
        probs = softmax_probabilities(q, beta, allowed)
        cumulative = np.cumsum(probs)
        if np.min(np.abs(cumulative - u)) < 1e-9:
            continue  # a draw on an interval boundary: rounding may pick either side
        expected = int(np.searchsorted(cumulative, u, side="right"))
        assert softmax_sample(q, allowed, beta, u) == expected
    # a huge beta * Q does not overflow (the maximum is subtracted first)
    assert softmax_sample(np.array([1000.0, 1001.0]), np.array([True, True]), 50.0, 0.5) == 1


def _compiled_softmax_sample() -> object:
    """:func:`softmax_sample` called from inside a numba-compiled function (itself without numba)."""
    if not HAVE_NUMBA:
        return softmax_sample
    import numba

    @numba.njit
    def softmax_in_numba(q: np.ndarray, allowed: np.ndarray, beta: float, u: float) -> int:
        return softmax_sample(q, allowed, beta, u)

    return softmax_in_numba


def test_softmax_sample_is_the_same_compiled() -> None:
    compiled = _compiled_softmax_sample()
    rng = np.random.default_rng(3)
    for _ in range(100):
        q, beta, u = rng.normal(size=5), rng.random() * 10, rng.random()
        allowed = np.ones(5, dtype=bool)
        assert compiled(q, allowed, beta, u) == softmax_sample(q, allowed, beta, u)  # type: ignore[operator]


def test_shuffle_is_uniform_over_permutations() -> None:
    # 24,000 shuffles of 4 items: each of the 24 permutations 1,000 times in expectation;
    # chi-square with 23 degrees of freedom, 49.7 is its 0.999 quantile. An identity shuffle,
    # j = i, or the classic off-by-one j = int(u * i) (which never leaves an item in place)
    # puts the statistic in the thousands.
    rng = np.random.default_rng(4)
    counts = dict.fromkeys(itertools.permutations(range(4)), 0)
    for _ in range(24_000):
        order = np.arange(4)
        shuffle_in_place(order, 4, rng)
        counts[tuple(order.tolist())] += 1
    chi2 = sum((c - 1000) ** 2 / 1000 for c in counts.values())
    assert chi2 < 49.7, chi2
    assert min(counts.values()) > 0


def test_shuffle_moves_only_the_prefix_and_uses_one_draw_per_position() -> None:
    order = np.arange(6)
    rng = np.random.default_rng(5)
    shuffle_in_place(order, 3, rng)
    assert order[3:].tolist() == [3, 4, 5] and sorted(order[:3].tolist()) == [0, 1, 2]
    # positions 2 and 1 drew one number each: the generator advanced by exactly two draws
    reference = np.random.default_rng(5)
    reference.random(2)
    assert rng.random() == reference.random()
