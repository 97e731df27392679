r"""Model-free replay (MemR): Q-learning updates on stored experienced transitions.

Every replayed transition ``(s, a, r, s', done)`` gets the Q-learning update of Massi et al.
(2022), Eq. 1, with the agent's learning rate:

.. math:: Q(s,a) \leftarrow Q(s,a) + \alpha\,[r + \gamma \max_{a'} Q(s',a') - Q(s,a)]

(no bootstrap when ``done``). One update is one *backup*. Strategies differ in the order:

* :class:`BackwardReplay` (Lin 1992): newest first, the same order in every pass.
* :class:`ShuffledReplay`: a uniform permutation (Fisher-Yates,
  :func:`neurorl.rules.scalar.shuffle_in_place`) of the buffer drawn when the phase starts,
  reused for every pass (both references, X15) or re-drawn each pass
  (``reshuffle_each_pass=True``, the E3 paper reading, X29). ``buffer="reference"`` reproduces
  the E2 reference buffer (X14).
* :class:`UniformReplay`: independent uniform draws with replacement (the E3 reference, X29).
* :class:`PrioritizedReplay`: highest :math:`|\delta|` first (Schaul et al. 2015, one entry per
  ``(s, a)``); the replayed pair is re-queued with its new :math:`|\delta|`.

A *pass* is one sweep of the buffer (``len(buffer)`` draws for :class:`UniformReplay`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Literal

import numpy as np

from neurorl.core.protocols import StopCriterion
from neurorl.core.types import ReplayCost, Transition, ValueTable
from neurorl.replay.base import PhaseResult, check_transition, queue_loop, run_phase
from neurorl.replay.memory import EpisodicMemory
from neurorl.replay.priority import FullPolicy, PriorityBuffer, TieOrder
from neurorl.rules.scalar import q_learning_increment, shuffle_in_place


def check_rates(alpha: float, gamma: float, where: str) -> None:
    """Raise ``ValueError`` unless ``0 < alpha <= 1`` and ``0 <= gamma <= 1``."""
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"{where}: alpha must lie in (0, 1], got {alpha}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"{where}: gamma must lie in [0, 1], got {gamma}")


def q_learning_pass(
    order: Sequence[Transition],
    values: ValueTable,
    alpha: float,
    gamma: float,
    stop: StopCriterion,
    done_so_far: int,
    limit: int,
) -> tuple[int, str | None]:
    """Apply Eq. 1 to ``order`` in turn; returns ``(backups so far, stop reason or None)``.

    The hot loop of all model-free strategies: list reads and float arithmetic only.
    """
    rows, v, n = values.rows, values.v, done_so_far
    after_backup = stop.after_backup
    set_value = values.set
    remaining = limit - n
    for s, a, r, s2, done in order if len(order) <= remaining else order[:remaining]:
        old = rows[s][a]
        new = old + q_learning_increment(old, r, gamma, v[s2], done, alpha)
        set_value(s, a, new)
        n += 1
        if after_backup(s, a, old, new):
            return n, "criterion"
    if len(order) > remaining:
        return n, "budget"
    return n, None


def _pass_loop(
    strategy: _OrderedReplay,
    values: ValueTable,
    rng: np.random.Generator,
    stop: StopCriterion,
    limit: int,
) -> PhaseResult:
    n = passes = 0
    while True:
        order = strategy.pass_order(rng, passes)
        n, stopped = q_learning_pass(order, values, strategy.alpha, strategy.gamma, stop, n, limit)
        if stopped is not None:
            return n, passes, stopped
        passes += 1
        if stop.after_pass():
            return n, passes, "criterion"


class _OrderedReplay:
    """Shared storage and loop of the pass-based model-free strategies."""

    def __init__(self, memory: EpisodicMemory, alpha: float, gamma: float) -> None:
        check_rates(alpha, gamma, type(self).__name__)
        self.memory = memory
        self.alpha = float(alpha)
        self.gamma = float(gamma)

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        """Store the transition in the episodic memory."""
        self.memory.add(transition)

    def pass_order(self, rng: np.random.Generator, pass_index: int) -> list[Transition]:
        """The transitions of pass ``pass_index`` of the current phase, in replay order."""
        raise NotImplementedError

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Repeat passes until ``stop`` or ``budget`` (backups) ends the phase."""
        return run_phase(
            values,
            stop,
            budget,
            lambda limit: _pass_loop(self, values, rng, stop, limit),
            has_items=len(self.memory) > 0,
        )


class BackwardReplay(_OrderedReplay):
    """Lin (1992) backward replay: the buffer newest first, the same order every pass.

    >>> memory = EpisodicMemory(10, n_states=4, n_actions=1)
    >>> strategy = BackwardReplay(memory, alpha=1.0, gamma=0.5)
    >>> for s in range(3):
    ...     strategy.add(Transition(s, 0, float(s == 2), s + 1, s == 2), None, 0.0)
    >>> [t.state for t in strategy.pass_order(np.random.default_rng(0), 0)]
    [2, 1, 0]
    """

    def pass_order(self, rng: np.random.Generator, pass_index: int) -> list[Transition]:
        """Newest first."""
        if pass_index == 0:
            self._order = self.memory.newest_first()
        return self._order


class ShuffledReplay(_OrderedReplay):
    """Shuffled replay: a uniform random permutation of the buffer.

    Args:
        memory: the episodic memory (its capacity is ``N``).
        alpha: learning rate of Eq. 1.
        gamma: discount.
        reshuffle_each_pass: draw a new permutation at every pass (default: once per phase).
        buffer: ``"latest"`` (the last ``N`` transitions, the paper) or ``"reference"`` (the E2
            reference, X14: the new transitions, newest first, are put in front of the previous,
            already shuffled buffer, truncated to ``N``, then shuffled, so an overflowing buffer
            keeps a random subset of older transitions).
    """

    def __init__(
        self,
        memory: EpisodicMemory,
        alpha: float,
        gamma: float,
        reshuffle_each_pass: bool = False,
        buffer: Literal["latest", "reference"] = "latest",
    ) -> None:
        super().__init__(memory, alpha, gamma)
        if buffer not in ("latest", "reference"):
            raise ValueError(
                f"ShuffledReplay: buffer must be 'latest' or 'reference', got {buffer!r}"
            )
        self.reshuffle_each_pass = reshuffle_each_pass
        self.buffer = buffer
        # Only the newest N transitions since the last phase can enter the reference buffer.
        self._pending: deque[Transition] = deque(maxlen=memory.capacity)
        self._reference: list[Transition] = []
        self._order: list[Transition] = []

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        """Store the transition (and, in reference mode, queue it for the next phase)."""
        self.memory.add(transition)
        if self.buffer == "reference":
            self._pending.append(transition)

    def pass_order(self, rng: np.random.Generator, pass_index: int) -> list[Transition]:
        """A permutation drawn at pass 0 (and at every pass if ``reshuffle_each_pass``)."""
        if pass_index == 0:
            if self.buffer == "reference":
                merged = list(reversed(self._pending)) + self._reference
                self._reference = merged[: self.memory.capacity]
                self._pending.clear()
                base = self._reference
            else:
                base = self.memory.newest_first()
            self._base = base
            self._permutation = np.arange(len(base))
        if pass_index == 0 or self.reshuffle_each_pass:
            # A new pass shuffles the previous pass's order again (a uniform permutation of a
            # uniform permutation is uniform); the compiled kernel does the same.
            shuffle_in_place(self._permutation, len(self._permutation), rng)
            self._order = [self._base[i] for i in self._permutation]
            if self.buffer == "reference":
                self._reference = list(self._order)
        return self._order


class UniformReplay(_OrderedReplay):
    """Uniform sampling with replacement; a pass is ``len(buffer)`` independent draws."""

    def pass_order(self, rng: np.random.Generator, pass_index: int) -> list[Transition]:
        """``len(buffer)`` draws with replacement."""
        if pass_index == 0:
            self._items = self.memory.oldest_first()
        draws = rng.integers(0, len(self._items), size=len(self._items))
        return [self._items[i] for i in draws]


class PrioritizedReplay:
    r"""Model-free prioritized replay by :math:`|\delta|`, one entry per ``(s, a)``.

    Each pair keeps its latest experienced outcome ``(r, s', done)``. A real step queues its pair
    with priority :math:`|\delta| = |\Delta Q|/\alpha` (the online reward prediction error);
    replay pops the highest priority, applies Eq. 1 and re-queues the pair with the new
    :math:`|r + \gamma V(s') - Q(s,a)|`. With ``predecessors=True`` the stored pairs whose
    outcome is ``s`` are queued with their own :math:`|\delta|` as well. Priorities
    :math:`\le \epsilon` are ignored, so a phase ends when the queue is empty. A pass is
    ``cycle_length`` pops (default: ``capacity``, or 1 for an unbounded queue).

    Args:
        n_states: number of states (for input checks).
        n_actions: number of actions.
        alpha: learning rate.
        gamma: discount.
        epsilon: insertion threshold (> 0).
        capacity: queue size (``None``: unbounded).
        full_policy: ``"reject"`` or ``"evict_lowest"``.
        ties: ``"lifo"`` or ``"fifo"``.
        predecessors: also queue the stored predecessors of a replayed state.
        cycle_length: pops per pass (for pass-based stop criteria).
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        alpha: float,
        gamma: float,
        epsilon: float,
        capacity: int | None = None,
        full_policy: FullPolicy = "reject",
        ties: TieOrder = "lifo",
        predecessors: bool = False,
        cycle_length: int | None = None,
    ) -> None:
        check_rates(alpha, gamma, "PrioritizedReplay")
        if not epsilon > 0:
            raise ValueError(f"PrioritizedReplay: epsilon must be > 0, got {epsilon}")
        self.n_states, self.n_actions = n_states, n_actions
        self.alpha, self.gamma, self.epsilon = float(alpha), float(gamma), float(epsilon)
        self.queue = PriorityBuffer(capacity, epsilon, full_policy, ties)
        self.cycle_length = cycle_length or capacity or 1
        self.predecessors = predecessors
        self._outcome: dict[tuple[int, int], tuple[float, int, bool]] = {}
        self._leading_to: dict[int, dict[tuple[int, int], None]] = {}

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        r"""Remember the pair's latest outcome and queue it with its online :math:`|\delta|`."""
        check_transition(transition, self.n_states, self.n_actions, "PrioritizedReplay.add")
        s, a, r, s2, done = transition
        previous = self._outcome.get((s, a))
        if previous is not None and previous[1] != s2:
            self._leading_to[previous[1]].pop((s, a), None)
        self._outcome[(s, a)] = (r, s2, done)
        self._leading_to.setdefault(s2, {})[(s, a)] = None
        self.queue.insert((s, a), abs(delta_q) / self.alpha)

    def _rpe(self, values: ValueTable, s: int, a: int) -> float:
        r, s2, done = self._outcome[(s, a)]
        # |delta| of Eq. 1: the increment with alpha = 1
        return abs(q_learning_increment(values.rows[s][a], r, self.gamma, values.v[s2], done, 1.0))

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Pop, update, re-queue, until the queue is empty, ``stop`` or ``budget``."""
        return run_phase(
            values,
            stop,
            budget,
            lambda limit: queue_loop(
                self.queue,
                lambda s, a, _: self._backup(values, s, a),
                self.cycle_length,
                stop,
                limit,
            ),
            has_items=len(self.queue) > 0,
            begin_if_empty=True,
        )

    def _backup(self, values: ValueTable, s: int, a: int) -> tuple[float, float]:
        r, s2, done = self._outcome[(s, a)]
        old = values.rows[s][a]
        new = old + q_learning_increment(old, r, self.gamma, values.v[s2], done, self.alpha)
        values.set(s, a, new)
        self.queue.insert((s, a), self._rpe(values, s, a))
        if self.predecessors:
            for pair in list(self._leading_to.get(s, ())):
                self.queue.insert(pair, self._rpe(values, *pair))
        return old, new
