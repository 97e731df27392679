"""Pure model-estimation functions on hand-made counts."""

from __future__ import annotations

import numpy as np
import pytest

from neurorl.robot import (
    allowed_actions_from_counts,
    crop_counts,
    deterministic_transition,
    forbidden_pairs,
    most_likely_successor,
    outcome_entropy,
    state_entropy,
    tied_pairs,
    transition_from_counts,
)


def counts_3x2() -> np.ndarray:
    c = np.zeros((3, 2, 3))
    c[0, 0] = [2, 2, 0]  # two-way tie between 0 and 1
    c[0, 1] = [0, 0, 5]  # deterministic
    c[1, 0] = [1, 2, 1]  # unique maximum 1
    c[2, 0] = [3, 3, 3]  # three-way tie
    # (1, 1) and (2, 1) have no data
    return c


def test_transition_rows_sum_to_one_or_zero() -> None:
    t = transition_from_counts(counts_3x2())
    np.testing.assert_allclose(t[0, 0], [0.5, 0.5, 0])
    np.testing.assert_allclose(t[1, 0], [0.25, 0.5, 0.25])
    sums = t.sum(axis=-1)
    np.testing.assert_allclose(sums, [[1, 1], [1, 0], [1, 0]])
    assert forbidden_pairs(allowed_actions_from_counts(counts_3x2())) == [(1, 1), (2, 1)]


def test_tie_rules() -> None:
    t = transition_from_counts(counts_3x2())
    assert tied_pairs(t) == [(0, 0), (2, 0)]
    first = most_likely_successor(t, tie_rule="first")
    second = most_likely_successor(t, tie_rule="second")
    assert first.tolist() == [[0, 2], [1, -1], [0, -1]]
    # the reference takes the second tied index (not the last one: 1, not 2, for state 2)
    assert second.tolist() == [[1, 2], [1, -1], [1, -1]]
    det = deterministic_transition(t, tie_rule="second")
    np.testing.assert_array_equal(det[0, 0], [0, 1, 0])
    assert np.all(det[1, 1] == 0)
    # the arg-max of counts and of probabilities agree
    np.testing.assert_array_equal(det, deterministic_transition(counts_3x2(), tie_rule="second"))
    with pytest.raises(ValueError, match="tie_rule"):
        most_likely_successor(t, tie_rule="last")  # type: ignore[arg-type]


def test_entropy_eq5() -> None:
    t = transition_from_counts(counts_3x2())
    h = outcome_entropy(t)
    assert h[0, 0] == pytest.approx(1.0)  # p = 1/2, 1/2 -> 1 bit
    assert h[0, 1] == 0.0  # deterministic row
    assert h[1, 0] == pytest.approx(1.5)  # 1/4, 1/2, 1/4
    assert h[2, 0] == pytest.approx(np.log2(3))
    np.testing.assert_allclose(state_entropy(t), [1.0, 1.5, np.log2(3)])
    # restricting A(s) to action 1 in state 0 gives its entropy, 0
    mask = np.array([[False, True], [True, False], [True, False]])
    assert state_entropy(t, mask)[0] == 0.0
    assert np.all(state_entropy(deterministic_transition(t)) == 0)


def test_count_validation_and_crop() -> None:
    bad = counts_3x2()
    bad[1, 1, 2] = -1
    with pytest.raises(ValueError, match=r"count \(1, 1 -> 2\) = -1 is negative"):
        transition_from_counts(bad)
    with pytest.raises(ValueError, match="shape"):
        transition_from_counts(np.zeros((3, 2)))
    cropped = crop_counts(counts_3x2(), 2)
    assert cropped.shape == (2, 2, 2)
    # counts towards the dropped state are discarded: (0, 1) has no data left
    assert forbidden_pairs(allowed_actions_from_counts(cropped)) == [(0, 1), (1, 1)]
