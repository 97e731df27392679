"""Replay strategies: order, propagation, cost accounting, budgets, convergence to Q*."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neurorl.models import WorldModel
from neurorl.replay import (
    BackwardReplay,
    BellmanResidualBelow,
    DynaPlanning,
    EpisodicMemory,
    MaxPasses,
    PrioritizedReplay,
    PrioritizedSweeping,
    ShuffledReplay,
    SumDeltaBelow,
    Transition,
    UniformReplay,
    UntilExhausted,
    ValueIterationSweep,
    ValueTable,
)
from neurorl.replay.model_free import q_learning_pass
from neurorl.rules.planning import value_iteration


class CountingTable(ValueTable):
    """Counts the Q writes, independently of the strategies' own cost accounting."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.writes = []

    def set(self, state, action, value):
        self.writes.append((state, action))
        return super().set(state, action, value)


def chain_episode(length):
    """0 -> 1 -> ... -> length, reward 1 on the last step, which ends the episode."""
    return [Transition(s, 0, float(s == length - 1), s + 1, s == length - 1) for s in range(length)]


def memory_with(transitions, capacity=100, n_states=20, n_actions=2):
    memory = EpisodicMemory(capacity, n_states, n_actions)
    for t in transitions:
        memory.add(t)
    return memory


def test_backward_replay_propagates_value_along_the_chain_in_one_pass():
    length, gamma = 8, 0.9
    memory = memory_with(chain_episode(length))
    values = ValueTable(np.zeros((20, 2)))
    cost = BackwardReplay(memory, alpha=1.0, gamma=gamma).replay(
        values, np.random.default_rng(0), MaxPasses(1)
    )
    assert cost.backups == length and cost.passes == 1
    q = values.to_array()[:length, 0]
    np.testing.assert_allclose(q, gamma ** np.arange(length - 1, -1, -1))
    assert np.all(q > 0)


def test_forward_order_does_not_propagate_in_one_pass():
    length = 8
    memory = memory_with(chain_episode(length))
    values = ValueTable(np.zeros((20, 2)))
    q_learning_pass(memory.oldest_first(), values, 1.0, 0.9, UntilExhausted(), 0, 10**9)
    q = values.to_array()[:length, 0]
    assert q[-1] == 1.0
    assert np.all(q[:-1] == 0.0)


def test_backward_replay_backs_up_in_exactly_reversed_order():
    episode = [Transition(s, s % 2, 0.0, s + 1) for s in (4, 9, 2, 7, 5)]
    values = CountingTable(np.zeros((20, 2)))
    BackwardReplay(memory_with(episode), 0.5, 0.9).replay(
        values, np.random.default_rng(0), MaxPasses(2)
    )
    reversed_pairs = [(t.state, t.action) for t in reversed(episode)]
    assert values.writes == reversed_pairs * 2


def test_shuffled_replay_is_one_permutation_reused_every_pass_unless_reshuffled():
    episode = [Transition(s, 0, 0.0, s + 1) for s in range(10)]
    once = CountingTable(np.zeros((20, 2)))
    ShuffledReplay(memory_with(episode), 0.5, 0.9).replay(
        once, np.random.default_rng(1), MaxPasses(3)
    )
    first = once.writes[:10]
    assert sorted(first) == [(s, 0) for s in range(10)] and first != sorted(first)
    assert once.writes == first * 3
    each = CountingTable(np.zeros((20, 2)))
    ShuffledReplay(memory_with(episode), 0.5, 0.9, reshuffle_each_pass=True).replay(
        each, np.random.default_rng(1), MaxPasses(3)
    )
    passes = [each.writes[i : i + 10] for i in (0, 10, 20)]
    assert all(sorted(p) == [(s, 0) for s in range(10)] for p in passes)
    assert passes[0] != passes[1] or passes[1] != passes[2]


def test_reference_shuffled_buffer_keeps_a_random_subset_of_older_transitions():
    memory = EpisodicMemory(6, 40, 1)
    strategy = ShuffledReplay(memory, 0.5, 0.9, buffer="reference")
    rng = np.random.default_rng(2)
    for s in range(6):
        strategy.add(Transition(s, 0, 0.0, s + 1), None, 0.0)
    first = CountingTable(np.zeros((40, 1)))
    strategy.replay(first, rng, MaxPasses(1))
    first_order = [s for s, _ in first.writes]
    assert sorted(first_order) == list(range(6))
    for s in range(20, 23):
        strategy.add(Transition(s, 0, 0.0, s + 1), None, 0.0)
    table = CountingTable(np.zeros((40, 1)))
    strategy.replay(table, rng, MaxPasses(1))
    replayed = [s for s, _ in table.writes]
    # the new transitions, newest first, go in front of the previous shuffled buffer, which is
    # cut to N = 6: the survivors are the first three of the previous phase's order
    assert sorted(replayed) == sorted([20, 21, 22, *first_order[:3]])
    assert set(first_order[:3]) != {3, 4, 5}  # seed 2: not what the paper's FIFO would keep
    assert [t.state for t in memory.oldest_first()] == [3, 4, 5, 20, 21, 22]


def test_uniform_replay_draws_with_replacement_from_the_buffer():
    episode = [Transition(s, 0, 0.0, s + 1) for s in range(10)]
    table = CountingTable(np.zeros((20, 2)))
    cost = UniformReplay(memory_with(episode), 0.5, 0.9).replay(
        table, np.random.default_rng(3), MaxPasses(5)
    )
    assert cost.backups == 50 and cost.passes == 5
    states = [s for s, _ in table.writes]
    assert set(states) <= set(range(10))
    assert (
        len(set(states[:10])) < 10
    )  # 10 draws from 10 with replacement repeat (p = 1 - 10!/10^10)


def build_chain_model(length, gamma):
    model = WorldModel(length + 1, 1, reward="last_per_pair")
    for s in range(length):
        model.observe(s, 0, float(s == length - 1), s + 1, terminal=s == length - 1)
    return model


@pytest.mark.parametrize(
    "reinsert, expected_writes",
    [
        # Paper: the popped pair goes back with |Delta| (0.9, 0.81), so it pops once more with
        # Delta = 0 before its predecessor's entry of equal priority (LIFO: newest first).
        (True, [(2, 0), (1, 0), (1, 0), (0, 0), (0, 0)]),
        (False, [(2, 0), (1, 0), (0, 0)]),  # E1 reference (X5)
    ],
)
def test_prioritized_sweeping_pops_in_the_expected_order(reinsert, expected_writes):
    gamma = 0.9
    model = build_chain_model(3, gamma)  # 0 -> 1 -> 2 -> 3 (reward on 2 -> 3)
    strategy = PrioritizedSweeping(model, gamma, epsilon=1e-3, reinsert=reinsert)
    values = CountingTable(np.zeros((4, 1)), zero_value=model.zero_value_states())
    values.set(2, 0, 1.0)  # the online Eq. 4 backup of the rewarded step
    strategy.add(Transition(2, 0, 1.0, 3, True), values, 1.0)
    assert strategy.queue.pop_order() == [((2, 0), 1.0), ((1, 0), pytest.approx(0.9))]
    values.writes.clear()
    cost = strategy.replay(values, np.random.default_rng(0), UntilExhausted())
    assert values.writes == expected_writes
    assert cost.backups == len(expected_writes) and cost.stopped_by == "exhausted"
    np.testing.assert_allclose(values.to_array()[:3, 0], [0.81, 0.9, 1.0])


def test_prioritized_sweeping_visits_priorities_high_to_low():
    model = WorldModel(6, 1, reward="last_per_pair")
    for s, r in zip(range(5), [0.2, 0.9, 0.5, 0.1, 0.7], strict=True):
        model.observe(s, 0, r, 5, terminal=True)
    strategy = PrioritizedSweeping(model, 0.9, epsilon=1e-3, reinsert=False)
    values = CountingTable(np.zeros((6, 1)), zero_value=model.zero_value_states())
    for s, r in zip(range(5), [0.2, 0.9, 0.5, 0.1, 0.7], strict=True):
        strategy.add(Transition(s, 0, r, 5, True), values, r)
    strategy.replay(values, np.random.default_rng(0), UntilExhausted())
    assert values.writes == [(1, 0), (4, 0), (2, 0), (0, 0), (3, 0)]


@pytest.mark.parametrize(
    "full_policy, survivors",
    [
        ("reject", [((1, 0), 0.51), ((0, 0), 0.5)]),  # the first two in; later pairs rejected
        ("evict_lowest", [((5, 0), 0.55), ((4, 0), 0.54)]),  # each new pair evicts the lowest
    ],
)
def test_prioritized_sweeping_respects_queue_capacity(full_policy, survivors):
    model = build_chain_model(6, 0.9)
    strategy = PrioritizedSweeping(model, 0.9, epsilon=1e-3, capacity=2, full_policy=full_policy)
    values = ValueTable(np.zeros((7, 1)))
    for s in range(6):
        # V = 0 everywhere: the predecessors' priorities are 0 and never queued
        strategy.add(Transition(s, 0, 0.0, s + 1), values, 0.5 + s / 100)
    assert strategy.queue.pop_order() == [(key, pytest.approx(p)) for key, p in survivors]


def test_model_free_prioritized_replay_replays_the_largest_rpe_first():
    strategy = PrioritizedReplay(4, 1, alpha=1.0, gamma=0.9, epsilon=1e-6)
    values = CountingTable(np.zeros((4, 1)))
    for s, r in [(0, 0.3), (1, 1.0), (2, 0.6)]:
        strategy.add(Transition(s, 0, r, 3, True), values, 0.0 + r)
    cost = strategy.replay(values, np.random.default_rng(0), UntilExhausted())
    assert values.writes[:3] == [(1, 0), (2, 0), (0, 0)]
    assert cost.stopped_by == "exhausted"
    np.testing.assert_allclose(values.to_array()[:3, 0], [0.3, 1.0, 0.6])


def make_strategies(rng):
    n_states, n_actions = 6, 2
    memory = EpisodicMemory(30, n_states, n_actions)
    model = WorldModel(n_states, n_actions)
    transitions = [
        Transition(
            int(rng.integers(6)),
            int(rng.integers(2)),
            float(rng.random() < 0.2),
            int(rng.integers(6)),
        )
        for _ in range(40)
    ]
    for t in transitions:
        memory.add(t)
        model.observe(t.state, t.action, t.reward, t.next_state)
    ps = PrioritizedSweeping(model, 0.9, 1e-6)
    mf_prioritized = PrioritizedReplay(n_states, n_actions, 0.5, 0.9, 1e-6)
    dyna = DynaPlanning(model, 0.5, 0.9)
    for t in transitions:
        ps.add(t, ValueTable(np.zeros((6, 2))), 0.5)
        mf_prioritized.add(t, ValueTable(np.zeros((6, 2))), 0.5)
        dyna.add(t, ValueTable(np.zeros((6, 2))), 0.5)
    return {
        "backward": BackwardReplay(memory, 0.5, 0.9),
        "shuffled": ShuffledReplay(memory, 0.5, 0.9, reshuffle_each_pass=True),
        "uniform": UniformReplay(memory, 0.5, 0.9),
        "mf_prioritized": mf_prioritized,
        "sweeping": ps,
        "value_iteration": ValueIterationSweep(model, 0.9),
        "dyna": dyna,
    }


@pytest.mark.parametrize(
    "name",
    ["backward", "shuffled", "uniform", "mf_prioritized", "sweeping", "value_iteration", "dyna"],
)
@pytest.mark.parametrize("budget", [0, 1, 7, 45, 300])
def test_budget_is_never_exceeded_and_cost_counts_applied_backups(name, budget):
    strategy = make_strategies(np.random.default_rng(budget))[name]
    values = CountingTable(np.zeros((6, 2)))
    cost = strategy.replay(values, np.random.default_rng(0), SumDeltaBelow(1e-9), budget)
    assert cost.backups <= budget
    assert cost.backups == len(values.writes)
    if cost.stopped_by == "budget":
        assert cost.backups == budget
    assert cost.seconds >= 0.0


def test_negative_budget_raises():
    strategy = make_strategies(np.random.default_rng(0))["backward"]
    with pytest.raises(ValueError, match="budget must be >= 0"):
        strategy.replay(
            ValueTable(np.zeros((6, 2))), np.random.default_rng(0), UntilExhausted(), -1
        )


def test_empty_memory_is_exhausted_without_backups():
    strategy = BackwardReplay(EpisodicMemory(5, 3, 1), 0.5, 0.9)
    cost = strategy.replay(ValueTable(np.zeros((3, 1))), np.random.default_rng(0), UntilExhausted())
    assert (cost.backups, cost.stopped_by) == (0, "exhausted")


def random_mdp(rng, n_states, n_actions, deterministic):
    counts = np.zeros((n_states, n_actions, n_states), dtype=int)
    for s in range(n_states):
        for a in range(n_actions):
            counts[s, a, rng.integers(n_states)] += 1
            if not deterministic:
                counts[s, a] += rng.integers(0, 3, size=n_states)
    reward = rng.normal(size=(n_states, n_actions))
    model = WorldModel(n_states, n_actions, reward="last_per_pair")
    for s, a, s2 in np.argwhere(counts > 0):
        for _ in range(counts[s, a, s2]):
            model.observe(int(s), int(a), float(reward[s, a]), int(s2))
    return counts / counts.sum(axis=-1, keepdims=True), reward, model


GAMMA = 0.8
TOLERANCE = 1e-6  # max-norm distance to Q* allowed for every method


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_states=st.integers(1, 6),
    n_actions=st.integers(1, 3),
    deterministic=st.booleans(),
)
def test_sweeping_value_iteration_and_dyna_converge_to_the_same_q_star(
    seed, n_states, n_actions, deterministic
):
    rng = np.random.default_rng(seed)
    transition, reward, model = random_mdp(rng, n_states, n_actions, deterministic)
    q_star, _ = value_iteration(transition, reward, GAMMA, tol=1e-14)
    pairs = [(s, a) for s in range(n_states) for a in range(n_actions)]
    shape = (n_states, n_actions)

    sweeping = PrioritizedSweeping(model, GAMMA, epsilon=1e-12)
    ps_values = ValueTable(np.zeros(shape))
    for pair in pairs:
        sweeping.queue.insert(pair, 1.0)
    cost = sweeping.replay(ps_values, rng, UntilExhausted(), budget=10**6)
    assert cost.stopped_by == "exhausted"

    vi_values = ValueTable(np.zeros(shape))
    cost = ValueIterationSweep(model, GAMMA).replay(
        vi_values, rng, BellmanResidualBelow(1e-10, model, GAMMA), budget=10**6
    )
    assert cost.stopped_by == "criterion"

    dyna = DynaPlanning(model, alpha=1.0, gamma=GAMMA, update="expected")
    for s, a in pairs:
        dyna.add(Transition(s, a, 0.0, 0), None, 0.0)
    dyna_values = ValueTable(np.zeros(shape))
    dyna.replay(dyna_values, rng, UntilExhausted(), budget=400 * len(pairs))

    for values in (ps_values, vi_values, dyna_values):
        np.testing.assert_allclose(values.to_array(), q_star, atol=TOLERANCE, rtol=0)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_states=st.integers(1, 6), n_actions=st.integers(1, 3))
def test_sample_based_dyna_q_converges_on_deterministic_mdps(seed, n_states, n_actions):
    rng = np.random.default_rng(seed)
    transition, reward, model = random_mdp(rng, n_states, n_actions, deterministic=True)
    q_star, _ = value_iteration(transition, reward, GAMMA, tol=1e-14)
    dyna = DynaPlanning(model, alpha=0.5, gamma=GAMMA, update="sample")
    for s in range(n_states):
        for a in range(n_actions):
            dyna.add(Transition(s, a, 0.0, 0), None, 0.0)
    values = ValueTable(np.zeros((n_states, n_actions)))
    dyna.replay(values, rng, UntilExhausted(), budget=600 * n_states * n_actions)
    np.testing.assert_allclose(values.to_array(), q_star, atol=TOLERANCE, rtol=0)
