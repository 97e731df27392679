"""EpisodicMemory (FIFO, episodes) and PriorityBuffer (per-(s, a) priority queue)."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neurorl.replay import EpisodicMemory, PriorityBuffer, Transition


def chain_episode(start, length, n_states=20):
    return [
        Transition(s, 0, float(s == start + length - 1), s + 1)
        for s in range(start, start + length)
    ]


def test_fifo_evicts_the_oldest_and_backward_is_the_exact_reverse():
    memory = EpisodicMemory(5, n_states=20, n_actions=1)
    for t in chain_episode(0, 8):
        memory.add(t)
    assert [t.state for t in memory.oldest_first()] == [3, 4, 5, 6, 7]
    assert [t.state for t in memory.newest_first()] == [7, 6, 5, 4, 3]
    assert len(memory) == 5 and memory.n_added == 8


def test_memory_groups_transitions_by_episode():
    memory = EpisodicMemory(6, n_states=20, n_actions=1)
    for t in chain_episode(0, 3):
        memory.add(t)
    memory.end_episode()
    for t in chain_episode(10, 4):
        memory.add(t)
    episodes = memory.episodes()
    assert [[t.state for t in e] for e in episodes] == [[1, 2], [10, 11, 12, 13]]


@pytest.mark.parametrize("capacity", [0, -3])
def test_memory_rejects_a_non_positive_size(capacity):
    with pytest.raises(ValueError, match="capacity must be >= 1"):
        EpisodicMemory(capacity, n_states=3, n_actions=1)


@pytest.mark.parametrize(
    "transition",
    [
        Transition(3, 0, 0.0, 0),
        Transition(0, 0, 0.0, 7),
        Transition(0, 1, 0.0, 0),
        Transition(-1, 0, 0.0, 0),
    ],
)
def test_memory_rejects_a_transition_outside_the_spaces(transition):
    memory = EpisodicMemory(4, n_states=3, n_actions=1)
    with pytest.raises(ValueError, match="outside"):
        memory.add(transition)
    assert len(memory) == 0


def drain(buffer):
    out = []
    while (item := buffer.pop()) is not None:
        out.append(item)
    return out


def test_priority_buffer_pops_in_priority_order():
    buffer = PriorityBuffer()
    for key, p in [((0, 0), 0.3), ((1, 0), 0.9), ((2, 1), 0.1), ((3, 0), 0.5)]:
        assert buffer.insert(key, p)
    assert drain(buffer) == [((1, 0), 0.9), ((3, 0), 0.5), ((0, 0), 0.3), ((2, 1), 0.1)]
    assert buffer.pop() is None


def test_one_entry_per_pair_replaced_only_by_a_higher_priority():
    buffer = PriorityBuffer()
    buffer.insert((0, 0), 0.5)
    assert not buffer.insert((0, 0), 0.2)
    assert not buffer.insert((0, 0), 0.5)
    assert buffer.priority((0, 0)) == 0.5
    assert buffer.insert((0, 0), 0.8)
    assert len(buffer) == 1
    assert drain(buffer) == [((0, 0), 0.8)]


def test_threshold_ignores_small_priorities():
    buffer = PriorityBuffer(threshold=0.001)
    assert not buffer.insert((0, 0), 0.001)
    assert not buffer.insert((0, 1), 0.0)
    assert buffer.insert((0, 2), 0.0011)
    assert buffer.pop_order() == [((0, 2), 0.0011)]


def test_full_buffer_rejects_or_evicts_the_lowest():
    reject = PriorityBuffer(capacity=2, full_policy="reject")
    evict = PriorityBuffer(capacity=2, full_policy="evict_lowest")
    for buffer in (reject, evict):
        buffer.insert((0, 0), 0.4)
        buffer.insert((1, 0), 0.6)
    assert not reject.insert((2, 0), 0.9)
    assert drain(reject) == [((1, 0), 0.6), ((0, 0), 0.4)]
    assert not evict.insert((2, 0), 0.3)  # lower than the lowest: rejected
    assert evict.insert((2, 0), 0.9)
    assert drain(evict) == [((2, 0), 0.9), ((1, 0), 0.6)]


def test_full_buffer_still_accepts_a_higher_priority_for_a_queued_pair():
    buffer = PriorityBuffer(capacity=1)
    buffer.insert((0, 0), 0.4)
    assert buffer.insert((0, 0), 0.7)
    assert drain(buffer) == [((0, 0), 0.7)]


def test_tie_order_lifo_and_fifo():
    lifo, fifo = PriorityBuffer(ties="lifo"), PriorityBuffer(ties="fifo")
    for buffer in (lifo, fifo):
        for s in range(3):
            buffer.insert((s, 0), 1.0)
    assert [k for k, _ in drain(lifo)] == [(2, 0), (1, 0), (0, 0)]
    assert [k for k, _ in drain(fifo)] == [(0, 0), (1, 0), (2, 0)]


def test_replacement_counts_as_newest_for_ties():
    buffer = PriorityBuffer(ties="lifo")
    buffer.insert((0, 0), 0.5)
    buffer.insert((1, 0), 1.0)
    buffer.insert((0, 0), 1.0)  # replaced: now the newest entry with priority 1
    assert [k for k, _ in drain(buffer)] == [(0, 0), (1, 0)]


def test_keep_lowest_and_pop_order():
    buffer = PriorityBuffer()
    for s, p in enumerate([0.5, 0.1, 0.9, 0.3]):
        buffer.insert((s, 0), p)
    assert [k for k, _ in buffer.pop_order()] == [(2, 0), (0, 0), (3, 0), (1, 0)]
    buffer.keep_lowest(2)
    assert drain(buffer) == [((3, 0), 0.3), ((1, 0), 0.1)]


def test_many_replacements_keep_the_heap_consistent():
    buffer = PriorityBuffer()
    for round_ in range(200):
        for s in range(5):
            buffer.insert((s, 0), round_ + s / 10)
    assert [k for k, _ in drain(buffer)] == [(4, 0), (3, 0), (2, 0), (1, 0), (0, 0)]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"capacity": 0}, "capacity must be >= 1"),
        ({"capacity": -1}, "capacity must be >= 1"),
        ({"threshold": -0.1}, "threshold must be >= 0"),
        ({"full_policy": "drop"}, "unknown full_policy"),
        ({"ties": "random"}, "ties must be"),
    ],
)
def test_priority_buffer_bad_configuration(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PriorityBuffer(**kwargs)


class NaivePriorityList:
    """A sorted-list reference implementation of the rules (independent of the heap)."""

    def __init__(self, capacity, threshold, full_policy, ties):
        self.capacity, self.threshold, self.full_policy, self.ties = (
            capacity,
            threshold,
            full_policy,
            ties,
        )
        self.entries = []  # [key, priority, seq]
        self.seq = 0

    def rank(self, entry):  # smaller pops first
        return (-entry[1], -entry[2] if self.ties == "lifo" else entry[2])

    def insert(self, key, priority):
        if priority <= self.threshold:
            return False
        current = next((e for e in self.entries if e[0] == key), None)
        if current is not None:
            if priority <= current[1]:
                return False
            self.entries.remove(current)
        elif self.capacity is not None and len(self.entries) >= self.capacity:
            if self.full_policy == "reject":
                return False
            lowest = max(self.entries, key=self.rank)
            if priority <= lowest[1]:
                return False
            self.entries.remove(lowest)
        self.seq += 1
        self.entries.append([key, priority, self.seq])
        return True

    def pop(self):
        if not self.entries:
            return None
        best = min(self.entries, key=self.rank)
        self.entries.remove(best)
        return best[0], best[1]


@settings(max_examples=60, deadline=None)
@given(
    capacity=st.one_of(st.none(), st.integers(1, 5)),
    full_policy=st.sampled_from(["reject", "evict_lowest"]),
    ties=st.sampled_from(["lifo", "fifo"]),
    operations=st.lists(
        st.one_of(
            st.tuples(
                st.just("insert"),
                st.integers(0, 6),
                st.sampled_from([0.0, 0.1, 0.5, 0.5, 1.0, 2.0]),
            ),
            st.tuples(st.just("pop"), st.just(0), st.just(0.0)),
        ),
        max_size=60,
    ),
)
def test_priority_buffer_matches_a_naive_reference(capacity, full_policy, ties, operations):
    buffer = PriorityBuffer(capacity, 0.05, full_policy, ties)
    reference = NaivePriorityList(capacity, 0.05, full_policy, ties)
    for op, state, priority in operations:
        if op == "insert":
            assert buffer.insert((state, 0), priority) == reference.insert((state, 0), priority)
        else:
            assert buffer.pop() == reference.pop()
        assert len(buffer) == len(reference.entries)
    assert drain(buffer) == [tuple(x) for x in iter(reference.pop, None)]
