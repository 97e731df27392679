r"""A priority buffer keyed by ``(state, action)``: one entry per pair, highest priority first.

The buffer of prioritized sweeping (Moore & Atkeson 1993; Peng & Williams 1993) in the
(state, action) form of Massi et al. (2022) §2 (the paper's novelty over Cazé et al. 2018, which
kept one element per state). Rules (spec §2.3 and §3.2):

* ``insert(key, p)`` ignores ``p <= threshold`` (the replay threshold :math:`\epsilon`);
* an already queued key is replaced only by a *higher* priority;
* when ``capacity`` entries are queued, a new key is rejected (``full_policy="reject"``, the E2
  reference) or evicts the lowest entry if its priority is higher (``"evict_lowest"``);
* among equal priorities the newest pops first (``ties="lifo"``, E2 reference) or the oldest
  (``"fifo"``).

Implementation: a binary heap with lazy deletion, so ``insert`` and ``pop`` cost
:math:`O(\log n)`; eviction scans for the lowest entry (:math:`O(n)`, only when full).
"""

from __future__ import annotations

import heapq
from typing import Literal

FullPolicy = Literal["reject", "evict_lowest"]
TieOrder = Literal["lifo", "fifo"]
Key = tuple[int, int]


class PriorityBuffer:
    """Max-priority queue of ``(state, action)`` keys with at most one entry per key.

    Args:
        capacity: maximum number of entries (``None``: unbounded); must be >= 1.
        threshold: priorities ``<= threshold`` are ignored (must be >= 0).
        full_policy: ``"reject"`` or ``"evict_lowest"``.
        ties: ``"lifo"`` (newest first among equal priorities) or ``"fifo"``.

    >>> buffer = PriorityBuffer(capacity=2)
    >>> buffer.insert((0, 0), 0.5), buffer.insert((1, 0), 0.9), buffer.insert((2, 0), 1.0)
    (True, True, False)
    >>> buffer.pop()
    ((1, 0), 0.9)
    """

    def __init__(
        self,
        capacity: int | None = None,
        threshold: float = 0.0,
        full_policy: FullPolicy = "reject",
        ties: TieOrder = "lifo",
    ) -> None:
        if capacity is not None and capacity < 1:
            raise ValueError(f"PriorityBuffer: capacity must be >= 1 (or None), got {capacity}")
        if threshold < 0:
            raise ValueError(f"PriorityBuffer: threshold must be >= 0, got {threshold}")
        if full_policy not in ("reject", "evict_lowest"):
            raise ValueError(f"PriorityBuffer: unknown full_policy {full_policy!r}")
        if ties not in ("lifo", "fifo"):
            raise ValueError(f"PriorityBuffer: ties must be 'lifo' or 'fifo', got {ties!r}")
        self.capacity = capacity
        self.threshold = float(threshold)
        self.full_policy = full_policy
        self._lifo = ties == "lifo"
        self._entries: dict[Key, tuple[float, int]] = {}
        self._heap: list[tuple[float, int, Key]] = []
        self._seq = 0

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, key: object) -> bool:
        return key in self._entries

    def priority(self, key: Key) -> float | None:
        """The queued priority of ``key`` (``None`` if absent)."""
        entry = self._entries.get(key)
        return None if entry is None else entry[0]

    def insert(self, key: Key, priority: float) -> bool:
        """Queue ``key`` with ``priority`` under the rules above; ``True`` if the queue changed."""
        if priority <= self.threshold:
            return False
        current = self._entries.get(key)
        if current is not None:
            if priority <= current[0]:
                return False
        elif self.capacity is not None and len(self._entries) >= self.capacity:
            if self.full_policy == "reject":
                return False
            lowest = self._lowest()
            if priority <= self._entries[lowest][0]:
                return False
            del self._entries[lowest]
        self._push(key, priority)
        return True

    def _push(self, key: Key, priority: float) -> None:
        self._seq += 1
        self._entries[key] = (priority, self._seq)
        tie = -self._seq if self._lifo else self._seq
        heapq.heappush(self._heap, (-priority, tie, key))
        if len(self._heap) > 4 * len(self._entries) + 64:
            self._rebuild()  # drop the stale entries left by replacements

    def _lowest(self) -> Key:
        """The key that would pop last."""

        def pop_rank(key: Key) -> tuple[float, int]:
            priority, seq = self._entries[key]
            return (-priority, -seq if self._lifo else seq)

        return max(self._entries, key=pop_rank)

    def pop(self) -> tuple[Key, float] | None:
        """Remove and return ``(key, priority)`` of the highest priority (``None`` if empty)."""
        heap, entries = self._heap, self._entries
        while heap:
            neg_priority, tie, key = heapq.heappop(heap)
            entry = entries.get(key)
            seq = -tie if self._lifo else tie
            if entry is not None and entry[1] == seq:
                del entries[key]
                return key, -neg_priority
        return None

    def keep_lowest(self, n: int) -> None:
        """Keep only the ``n`` entries that would pop last (E1 reference quirk X4)."""
        if len(self._entries) <= n:
            return
        order = self.pop_order()
        keep = order[len(order) - n :]
        self._entries = {key: self._entries[key] for key, _ in keep}
        self._rebuild()

    def pop_order(self) -> list[tuple[Key, float]]:
        """All entries in the order they would pop (does not modify the buffer)."""
        rank = sorted(
            self._entries.items(),
            key=lambda item: (-item[1][0], -item[1][1] if self._lifo else item[1][1]),
        )
        return [(key, priority) for key, (priority, _) in rank]

    def _rebuild(self) -> None:
        self._heap = [
            (-p, -seq if self._lifo else seq, key) for key, (p, seq) in self._entries.items()
        ]
        heapq.heapify(self._heap)

    def clear(self) -> None:
        """Remove every entry."""
        self._entries.clear()
        self._heap.clear()
