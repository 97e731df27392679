"""Episodic memory: a FIFO buffer of the last ``N`` transitions, grouped into episodes.

Massi et al. (2022) §2.1: "This memory buffer progressively increases in size, timestep after
timestep, but is limited by the maximal size N ... adding a new element to the buffer is
accompanied by throwing away the oldest element in it." Transitions keep the index of the
episode (trial) they belong to, so that episode-centric replay is natural (d3rlpy's design).
"""

from __future__ import annotations

from collections import deque

from neurorl.core.types import Transition
from neurorl.replay.base import check_transition


class EpisodicMemory:
    """FIFO memory of :class:`~neurorl.core.types.Transition` with capacity ``N``.

    Args:
        capacity: maximum number of transitions ``N`` (>= 1).
        n_states: size of the state space (transitions outside it raise ``ValueError``).
        n_actions: size of the action space.

    >>> memory = EpisodicMemory(2, n_states=3, n_actions=1)
    >>> for s in range(3):
    ...     memory.add(Transition(s, 0, 0.0, (s + 1) % 3))
    >>> [t.state for t in memory.newest_first()]
    [2, 1]
    """

    def __init__(self, capacity: int, n_states: int, n_actions: int) -> None:
        if capacity < 1:
            raise ValueError(f"EpisodicMemory: capacity must be >= 1 transition, got {capacity}")
        self.capacity = int(capacity)
        self.n_states = n_states
        self.n_actions = n_actions
        self._items: deque[Transition] = deque(maxlen=self.capacity)
        self._episode_of: deque[int] = deque(maxlen=self.capacity)
        self.episode = 0
        """Index of the episode that new transitions belong to."""
        self.n_added = 0
        """Transitions added since creation (including the evicted ones)."""

    def add(self, transition: Transition) -> None:
        """Append a transition, evicting the oldest when full."""
        check_transition(transition, self.n_states, self.n_actions, "EpisodicMemory.add")
        self._items.append(transition)
        self._episode_of.append(self.episode)
        self.n_added += 1

    def end_episode(self) -> None:
        """Start a new episode: later transitions get the next episode index."""
        self.episode += 1

    def __len__(self) -> int:
        return len(self._items)

    def oldest_first(self) -> list[Transition]:
        """The stored transitions in the order they were experienced."""
        return list(self._items)

    def newest_first(self) -> list[Transition]:
        """The stored transitions, most recent first (Lin 1992 backward order)."""
        return list(reversed(self._items))

    def episodes(self) -> list[list[Transition]]:
        """The stored transitions grouped by episode, oldest episode first."""
        groups: dict[int, list[Transition]] = {}
        for episode, item in zip(self._episode_of, self._items, strict=True):
            groups.setdefault(episode, []).append(item)
        return list(groups.values())

    def clear(self) -> None:
        """Forget everything."""
        self._items.clear()
        self._episode_of.clear()
