"""TransitionModel: Eq. 3 estimates, priors, sliding window, predecessor index, bad input."""

from collections import deque

import numpy as np
import pytest

from neurorl.models import TransitionModel


def random_observations(rng, n_states, n_actions, n):
    return [
        (int(rng.integers(n_states)), int(rng.integers(n_actions)), int(rng.integers(n_states)))
        for _ in range(n)
    ]


def test_counts_estimate_is_counts_over_visits():
    model = TransitionModel(3, 2)
    for s2 in (0, 1, 1, 2, 1):
        model.observe(0, 1, s2)
    np.testing.assert_allclose(model.probabilities[0, 1], [1 / 5, 3 / 5, 1 / 5])
    assert model.visits[0, 1] == 5
    assert model.counts[0, 1].tolist() == [1, 3, 1]
    assert model.successors(0, 1) == [(0, 0.2), (1, 0.6), (2, 0.2)]


def test_running_frequency_equals_counts_and_erases_the_prior():
    rng = np.random.default_rng(3)
    observations = random_observations(rng, 5, 3, 400)
    counts = TransitionModel(5, 3, estimate="counts", prior="uniform")
    running = TransitionModel(5, 3, estimate="running", prior="uniform")
    for s, a, s2 in observations:
        counts.observe(s, a, s2)
        running.observe(s, a, s2)
    np.testing.assert_allclose(running.probabilities, counts.probabilities, atol=1e-12)
    # The first visit erases the uniform prior: visited rows sum to 1 with no 1/S residue.
    model = TransitionModel(4, 1, estimate="running", prior="uniform")
    assert model.probabilities[0, 0].tolist() == [0.25] * 4
    model.observe(0, 0, 2)
    assert model.probabilities[0, 0].tolist() == [0.0, 0.0, 1.0, 0.0]


@pytest.mark.parametrize("prior, value", [("zero", 0.0), ("uniform", 1 / 6)])
def test_unvisited_rows_keep_the_prior(prior, value):
    model = TransitionModel(6, 2, prior=prior)
    model.observe(1, 0, 3)
    assert np.all(model.probabilities[0] == value)
    assert np.all(model.probabilities[1, 1] == value)
    assert model.probabilities[1, 0, 3] == 1.0


def test_sliding_window_forgets_outcomes_older_than_k():
    k = 3
    model = TransitionModel(4, 1, window=k)
    sequence = [0, 1, 1, 2, 3, 3, 3, 0, 2]
    for t, s2 in enumerate(sequence):
        model.observe(0, 0, s2)
        recent = sequence[max(0, t + 1 - k) : t + 1]
        expected = np.bincount(recent, minlength=4) / len(recent)
        np.testing.assert_allclose(model.probabilities[0, 0], expected)
        assert model.visits[0, 0] == len(recent)
    # After 3 x outcome 3 the older outcomes 0, 1, 2 are gone entirely.
    model = TransitionModel(4, 1, window=k)
    for s2 in (0, 1, 2, 3, 3, 3):
        model.observe(0, 0, s2)
    assert model.probabilities[0, 0].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert model.predecessors(0) == [] and model.predecessors(3) == [(0, 0)]


def test_window_is_per_pair():
    model = TransitionModel(3, 2, window=1)
    model.observe(0, 0, 1)
    model.observe(0, 1, 2)
    model.observe(1, 0, 2)
    assert model.successors(0, 0) == [(1, 1.0)]
    assert model.successors(0, 1) == [(2, 1.0)]


@pytest.mark.parametrize("window", [None, 4])
@pytest.mark.parametrize("threshold", [None, 0.25])
def test_predecessors_match_brute_force(window, threshold):
    rng = np.random.default_rng(11)
    n_states, n_actions = 7, 3
    model = TransitionModel(n_states, n_actions, window=window)
    history = {}
    for s, a, s2 in random_observations(rng, n_states, n_actions, 300):
        model.observe(s, a, s2)
        history.setdefault((s, a), deque(maxlen=window)).append(s2)
        target = int(rng.integers(n_states))
        expected = set()
        for (ps, pa), outcomes in history.items():
            frequency = list(outcomes).count(target) / len(outcomes)
            if frequency > 0 and (threshold is None or frequency > threshold):
                expected.add((ps, pa))
        assert set(model.predecessors(target, threshold)) == expected


def test_known_pairs_mask():
    model = TransitionModel(3, 2)
    model.observe(2, 1, 0)
    assert model.known_pairs().tolist() == [[False, False], [False, False], [False, True]]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"window": 0}, "window must be >= 1"),
        ({"window": -2}, "window must be >= 1"),
        ({"estimate": "bayes"}, "estimate must be"),
        ({"prior": "flat"}, "prior must be"),
        ({"window": 3, "estimate": "running"}, "sliding window needs"),
    ],
)
def test_bad_configuration_raises(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TransitionModel(3, 2, **kwargs)


@pytest.mark.parametrize(
    "transition, message",
    [
        ((3, 0, 0), "state 3 outside"),
        ((0, 2, 0), "action 2 outside"),
        ((0, 0, -1), "next_state -1 outside"),
    ],
)
def test_transition_outside_the_state_space_raises(transition, message):
    model = TransitionModel(3, 2)
    with pytest.raises(ValueError, match=message):
        model.observe(*transition)
    assert model.visits.sum() == 0


def test_reference_window_shifts_only_known_successors():
    model = TransitionModel(3, 1, window=3, window_mode="reference")
    expected = [
        (1, [0.0, 1.0, 0.0]),  # {1: [1]}
        (1, [0.0, 1.0, 0.0]),  # {1: [1, 1]}
        (2, [0.0, 2 / 3, 1 / 3]),  # new successor: fresh [1], nothing shifts
        (1, [0.0, 3 / 4, 1 / 4]),  # {1: [1, 1, 1], 2: [1, 0]}
        (1, [0.0, 3 / 4, 1 / 4]),  # {1: [1, 1, 1], 2: [1, 0, 0]}
        (1, [0.0, 1.0, 0.0]),  # {1: [1, 1, 1], 2: [0, 0, 0]}
    ]
    for s2, probabilities in expected:
        model.observe(0, 0, s2)
        np.testing.assert_allclose(model.probabilities[0, 0], probabilities)
    assert model.predecessors(2) == [] and model.predecessors(1) == [(0, 0)]
    # The paper's exact window after the same outcomes (last 3: 1, 1, 1) agrees only at the end;
    # after 4 outcomes it gives (2, 1, 1) -> [0, 2/3, 1/3] where the reference gives 3/4.
    exact = TransitionModel(3, 1, window=3)
    for s2 in (1, 1, 2, 1):
        exact.observe(0, 0, s2)
    np.testing.assert_allclose(exact.probabilities[0, 0], [0.0, 2 / 3, 1 / 3])


def test_reference_window_needs_a_size():
    with pytest.raises(ValueError, match="needs a window size"):
        TransitionModel(3, 1, window_mode="reference")


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"window": 3}, {"estimate": "running"}, {"window": 3, "window_mode": "reference"}],
)
def test_leading_to_carries_the_current_probabilities(kwargs):
    rng = np.random.default_rng(4)
    model = TransitionModel(5, 2, **kwargs)
    for s, a, s2 in random_observations(rng, 5, 2, 200):
        model.observe(s, a, s2)
        for target in range(5):
            items = dict(model.leading_to(target))
            assert set(items) == set(model.predecessors(target))
            for (ps, pa), p in items.items():
                assert p == pytest.approx(model.probabilities[ps, pa, target], abs=1e-12)
