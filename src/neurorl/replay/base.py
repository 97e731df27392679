r"""The pieces every replay strategy shares: transitions, the value table, cost, protocols.

Replay is composition: a *storage* (an
:class:`~neurorl.replay.memory.EpisodicMemory`, a
:class:`~neurorl.replay.priority.PriorityBuffer` or a :class:`~neurorl.models.WorldModel`),
a *strategy* that decides what to back up next (:class:`ReplayStrategy`), a *stop criterion*
(:class:`StopCriterion`) and a *budget* (a maximum number of backups).

Hot path: strategies update a :class:`ValueTable`, which holds Q as Python lists plus the
state values :math:`V(s) = \max_{a \in A(s)} Q(s,a)` kept current incrementally, so that one
backup costs a few list reads and float operations (no numpy scalar indexing, no allocation).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import Protocol, TypeVar

from neurorl.core.protocols import StopCriterion
from neurorl.core.types import ReplayCost, Transition, ValueTable

Item = TypeVar("Item")
PhaseResult = tuple[int, int, str]
"""``(backups, passes, stopped_by)`` of one replay phase's loop."""


def check_budget(budget: int | None, where: str = "replay") -> int:
    """Return the budget as an int (``None`` -> no limit); raise, naming ``where``, if negative."""
    if budget is None:
        return 1 << 62
    if budget < 0:
        raise ValueError(f"{where}: budget must be >= 0 backups or None, got {budget}")
    return int(budget)


class PhaseTimer:
    """Measures one phase: ``with PhaseTimer() as t: ...; t.seconds``."""

    __slots__ = ("_start", "seconds")

    def __enter__(self) -> PhaseTimer:
        self._start = time.perf_counter()
        self.seconds = 0.0
        return self

    def __exit__(self, *exc: object) -> None:
        self.seconds = time.perf_counter() - self._start


def run_phase(
    values: ValueTable,
    stop: StopCriterion,
    budget: int | None,
    loop: Callable[[int], PhaseResult],
    *,
    has_items: bool,
    begin_if_empty: bool = False,
) -> ReplayCost:
    """Time one phase: ``stop.begin``, then ``loop(limit)`` unless the criterion already holds.

    Args:
        values: the value table the phase updates (passed to ``stop.begin``).
        stop: the stop criterion.
        budget: at most this many backups (``None``: no limit).
        loop: runs the phase's backups up to ``limit`` and returns ``(backups, passes, reason)``.
        has_items: the strategy has something to replay; without, the phase is ``"exhausted"``.
        begin_if_empty: call ``stop.begin`` (and the loop) even when ``has_items`` is false
            (the queue-based strategies, whose loop itself finds the queue empty).
    """
    limit = check_budget(budget)
    with PhaseTimer() as timer:
        n, passes, reason = 0, 0, "exhausted"
        if has_items or begin_if_empty:
            if stop.begin(values):
                reason = "criterion" if has_items else "exhausted"
            else:
                n, passes, reason = loop(limit)
    return ReplayCost(n, passes, timer.seconds, reason)


def sweep_loop(
    next_pass: Callable[[], Iterable[Item]],
    backup: Callable[[Item], tuple[int, int, float, float]],
    stop: StopCriterion,
    limit: int,
) -> PhaseResult:
    """Passes over ``next_pass()`` (called at the start of each pass), one ``backup`` per item.

    ``backup(item)`` applies one backup and returns ``(state, action, old, new)``. Stops when
    ``limit`` backups are spent (checked before each one) or ``stop`` says so.
    """
    n = passes = 0
    after_backup = stop.after_backup
    while True:
        for item in next_pass():
            if n >= limit:
                return n, passes, "budget"
            s, a, old, new = backup(item)
            n += 1
            if after_backup(s, a, old, new):
                return n, passes, "criterion"
        passes += 1
        if stop.after_pass():
            return n, passes, "criterion"


class PoppingQueue(Protocol):
    """What :func:`queue_loop` needs of a priority queue."""

    def pop(self) -> tuple[tuple[int, int], float] | None:
        """The highest-priority ``((state, action), priority)``, or ``None`` when empty."""
        ...


def queue_loop(
    queue: PoppingQueue,
    backup: Callable[[int, int, float], tuple[float, float]],
    cycle_length: int,
    stop: StopCriterion,
    limit: int,
) -> PhaseResult:
    """Pop and back up until the queue is empty, ``stop`` says so or ``limit`` is spent.

    ``backup(state, action, popped_priority)`` applies one backup (and any re-queuing) and
    returns ``(old, new)``. A pass is ``cycle_length`` pops; a last, incomplete pass counts
    when the queue runs empty.
    """
    n = passes = in_cycle = 0
    while True:
        if n >= limit:
            return n, passes, "budget"
        item = queue.pop()
        if item is None:
            return n, passes + (in_cycle > 0), "exhausted"
        (s, a), popped_priority = item
        old, new = backup(s, a, popped_priority)
        n += 1
        if stop.after_backup(s, a, old, new):
            return n, passes, "criterion"
        in_cycle += 1
        if in_cycle == cycle_length:
            passes, in_cycle = passes + 1, 0
            if stop.after_pass():
                return n, passes, "criterion"


def check_transition(transition: Transition, n_states: int, n_actions: int, where: str) -> None:
    """Raise ``ValueError`` if a transition lies outside the state or action space."""
    s, a, _, s2, _ = transition
    if not 0 <= s < n_states or not 0 <= s2 < n_states:
        raise ValueError(
            f"{where}: transition {tuple(transition)} has a state outside [0, {n_states})"
        )
    if not 0 <= a < n_actions:
        raise ValueError(
            f"{where}: transition {tuple(transition)} has an action outside [0, {n_actions})"
        )
