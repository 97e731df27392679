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
from dataclasses import dataclass
from typing import NamedTuple, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Item = TypeVar("Item")
PhaseResult = tuple[int, int, str]
"""``(backups, passes, stopped_by)`` of one replay phase's loop."""


class Transition(NamedTuple):
    """One experienced step ``(s, a, r, s', done)``; ``done`` = no bootstrapping from ``s'``."""

    state: int
    action: int
    reward: float
    next_state: int
    done: bool = False


@dataclass(frozen=True, slots=True)
class ReplayCost:
    """What one replay/planning phase cost.

    ``backups`` (value updates actually applied) is the machine-independent cost; ``seconds`` is
    wall-clock time (``time.perf_counter``), machine dependent.
    """

    backups: int
    """Value backups applied in the phase (Eq. 1 updates for MF, Eq. 4 backups for MB)."""
    passes: int
    """Completed passes (a sweep of the buffer, a cycle/block, a sweep of the known pairs)."""
    seconds: float
    """Wall-clock duration of the phase."""
    stopped_by: str
    """``"criterion"``, ``"budget"``, ``"exhausted"`` (nothing left to replay) or ``"none"``."""

    def as_metrics(self, prefix: str = "replay") -> dict[str, float]:
        """``{"replay/backups": ..., "replay/passes": ..., "replay/seconds": ...}``."""
        return {
            f"{prefix}/backups": float(self.backups),
            f"{prefix}/passes": float(self.passes),
            f"{prefix}/seconds": self.seconds,
        }


NO_REPLAY = ReplayCost(0, 0, 0.0, "none")


class ValueTable:
    r"""Q-values as Python lists with :math:`V(s)=\max_{a\in A(s)}Q(s,a)` maintained incrementally.

    Args:
        q: initial ``(S, A)`` values (copied).
        allowed: ``(S, A)`` boolean mask of allowed actions (``None``: all); the max defining
            ``V`` runs over allowed actions only.
        zero_value: ``(S,)`` states whose ``V`` is forced to 0 (terminal or absorbing states).

    Attributes:
        rows: ``rows[s][a]`` = Q(s, a). Write through :meth:`set` so that ``v`` stays current.
        v: ``v[s]`` = V(s).

    >>> table = ValueTable(np.zeros((2, 2)))
    >>> table.set(0, 1, 3.0)
    0.0
    >>> table.v
    [3.0, 0.0]
    """

    __slots__ = (
        "allowed_index",
        "allowed_rows",
        "n_actions",
        "n_states",
        "rows",
        "single",
        "tracked",
        "v",
        "zero_value",
    )

    def __init__(
        self,
        q: ArrayLike,
        allowed: ArrayLike | None = None,
        zero_value: ArrayLike | None = None,
    ) -> None:
        array = np.array(q, dtype=np.float64)
        if array.ndim != 2:
            raise ValueError(f"ValueTable: q must have shape (S, A), got {array.shape}")
        self.n_states, self.n_actions = array.shape
        mask = np.ones(array.shape, dtype=bool) if allowed is None else np.asarray(allowed, bool)
        if mask.shape != array.shape:
            raise ValueError(f"ValueTable: allowed has shape {mask.shape}, need {array.shape}")
        self.allowed_index: list[list[int]] = [np.flatnonzero(row).tolist() for row in mask]
        self.allowed_rows: list[list[bool]] = mask.tolist()
        forced = (
            np.zeros(self.n_states, bool) if zero_value is None else np.asarray(zero_value, bool)
        )
        if forced.shape != (self.n_states,):
            raise ValueError(
                f"ValueTable: zero_value has shape {forced.shape}, need ({self.n_states},)"
            )
        # A state without allowed actions (a terminal state, E3's emptied goal) has value 0.
        self.zero_value: list[bool] = (forced | ~mask.any(axis=1)).tolist()
        # tracked[s][a]: the pair enters V(s) (allowed, and V(s) not forced to 0).
        self.tracked: list[list[bool]] = (mask & ~forced[:, None]).tolist()
        self.single: list[bool] = [len(index) == 1 for index in self.allowed_index]
        self.rows: list[list[float]] = array.tolist()
        self.v: list[float] = [self._max(s) for s in range(self.n_states)]

    def _max(self, state: int) -> float:
        if self.zero_value[state]:
            return 0.0
        row, allowed = self.rows[state], self.allowed_index[state]
        if len(allowed) == 1:
            return row[allowed[0]]
        return max([row[a] for a in allowed])

    def set(self, state: int, action: int, value: float) -> float:
        """Set Q(state, action) = value, keep V current, return the old value.

        A disallowed action's value is stored but never enters V (a model learned with more
        moves than the task allows, as after E1's pre-training, can back such pairs up).
        """
        row = self.rows[state]
        old = row[action]
        row[action] = value
        if self.tracked[state][action]:
            v = self.v
            if value >= v[state] or self.single[state]:
                v[state] = value
            elif old == v[state]:
                v[state] = max([row[a] for a in self.allowed_index[state]])
        return old

    def set_zero_value(self, state: int, zero: bool = True) -> None:
        """Force (or stop forcing) V(state) = 0, e.g. when a goal becomes absorbing."""
        self.zero_value[state] = zero or not self.allowed_index[state]
        self.tracked[state] = [
            allowed and not self.zero_value[state] for allowed in self.allowed_rows[state]
        ]
        self.v[state] = self._max(state)

    def fill_state(self, state: int, value: float) -> None:
        """Set every action's Q in ``state`` to ``value`` (E3 resets Q(goal, .) to 0)."""
        self.rows[state] = [float(value)] * self.n_actions
        self.v[state] = self._max(state)

    def to_array(self) -> FloatArray:
        """A fresh ``(S, A)`` numpy copy of Q."""
        return np.array(self.rows, dtype=np.float64)

    def values_array(self) -> FloatArray:
        """A fresh ``(S,)`` numpy copy of V."""
        return np.array(self.v, dtype=np.float64)


class StopCriterion(Protocol):
    """Decides when a replay phase has converged (see :mod:`neurorl.replay.stopping`).

    The strategy calls :meth:`begin` once, :meth:`after_backup` after every applied backup and
    :meth:`after_pass` at the end of each pass; a ``True`` return stops the phase.
    """

    def begin(self, values: ValueTable) -> bool:
        """Reset for a new phase; ``True`` if the phase should not run at all."""
        ...

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Account for one backup that changed Q(state, action) from ``old`` to ``new``."""
        ...

    def after_pass(self) -> bool:
        """Account for the end of a pass."""
        ...


class ReplayStrategy(Protocol):
    """One replay or planning method: what to store, and what to back up in which order."""

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        """Store one real transition; ``delta_q`` is the online change of Q(s, a) it caused."""
        ...

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Run one replay phase on ``values`` until ``stop`` says so, at most ``budget`` backups."""
        ...


def check_budget(budget: int | None) -> int:
    """Return the budget as an int (``None`` -> no limit); raise for a negative budget."""
    if budget is None:
        return 1 << 62
    if budget < 0:
        raise ValueError(f"replay budget must be >= 0 backups (or None), got {budget}")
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
