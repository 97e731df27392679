r"""Model-based replay (SimR): backups on a learned :class:`~neurorl.models.WorldModel`.

* :class:`PrioritizedSweeping` (Moore & Atkeson 1993; Peng & Williams 1993), in the per-
  ``(state, action)`` form of Massi et al. (2022) §2.1: pop the pair with the largest priority,
  apply the Eq. 4 backup

  .. math:: Q(s,a) \leftarrow \hat R(s,a) + \gamma \sum_{s'} \hat T(s,a,s') \max_k Q(s',k),

  re-insert it with :math:`|\Delta|`, and insert its predecessors with their own priority.
* :class:`ValueIterationSweep` (E3 MB expert, §4.1.1): Eq. 4 over every known pair, in an order
  re-shuffled at the start of every full pass; stop with
  :class:`~neurorl.replay.stopping.BellmanResidualBelow` (Eqs. 7-8) and/or a budget.
* :class:`DynaPlanning` (Sutton 1990, Dyna-Q): uniformly drawn previously observed pairs, the
  outcome sampled from the model (``update="sample"``) or its expectation (``"expected"``),
  then the Q-learning update with rate ``alpha``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from neurorl.core.protocols import StopCriterion
from neurorl.core.types import ReplayCost, Transition, ValueTable
from neurorl.models.world import WorldModel
from neurorl.replay.base import queue_loop, run_phase, sweep_loop
from neurorl.replay.model_free import check_rates
from neurorl.replay.priority import FullPolicy, PriorityBuffer, TieOrder
from neurorl.replay.stopping import check_epsilon
from neurorl.rules.planning import (
    arrival_priority,
    prioritized_sweeping_priority,
    sample_weighted_priority,
)
from neurorl.rules.scalar import q_learning_increment, shuffle_in_place

PriorityRule = Literal["predecessor", "arrival", "sample_weighted"]


class PrioritizedSweeping:
    r"""Prioritized sweeping with a per-``(s, a)`` priority buffer (Massi et al. 2022 §2.1).

    Args:
        model: the world model (updated by the agent before :meth:`add`).
        gamma: discount.
        epsilon: insertion threshold :math:`\epsilon` (priorities :math:`\le\epsilon` are ignored).
        capacity: queue size ``N`` (``None``: unbounded; paper: N).
        full_policy: ``"reject"`` (E2 reference, library default) or ``"evict_lowest"`` (X17).
        ties: ``"lifo"`` (E2 reference) or ``"fifo"`` (X18).
        reinsert: re-insert the popped pair with :math:`|\Delta|` (paper; E1 reference: no, X5).
        predecessor_threshold: ``None`` = pairs with :math:`N(s'',a'',s)\ge 1` (paper);
            a number ``x`` = pairs with :math:`\hat T(s'',a'',s) > x` (references: ``1/|S|``, X6).
        priority_rule: predecessor priority, ``"predecessor"`` :math:`|Eq.4(s'',a'')-Q(s'',a'')|`
            (paper, Peng & Williams), ``"arrival"`` :math:`p_{popped}\hat T(s'',a'',s)` (Moore &
            Atkeson; E2 older data, X19), ``"sample_weighted"`` (E1 reference HEAD, X7).
        gate_predecessors: search predecessors only when :math:`|\Delta| > \epsilon` (paper/E1);
            ``False``: after every pop (E2 reference).
        online_predecessors: after a real step, also insert the predecessors (E1; not E2).
        shuffle_predecessors: insert predecessors in random order during replay (E2 reference).
        cycle_length: pops per pass ("cycle"/"block", E1: 54, E2: 90); default ``capacity``.
        replay_slice: ``"tail"`` keeps only the ``cycle_length`` lowest entries at the start of a
            phase (E1 reference quirk, X4); ``"none"`` (default) keeps all.
    """

    def __init__(
        self,
        model: WorldModel,
        gamma: float,
        epsilon: float,
        capacity: int | None = None,
        full_policy: FullPolicy = "reject",
        ties: TieOrder = "lifo",
        reinsert: bool = True,
        predecessor_threshold: float | None = None,
        priority_rule: PriorityRule = "predecessor",
        gate_predecessors: bool = True,
        online_predecessors: bool = True,
        shuffle_predecessors: bool = False,
        cycle_length: int | None = None,
        replay_slice: Literal["none", "tail"] = "none",
    ) -> None:
        check_rates(1.0, gamma, "PrioritizedSweeping")
        self.epsilon = check_epsilon(epsilon, "PrioritizedSweeping")
        if priority_rule not in ("predecessor", "arrival", "sample_weighted"):
            raise ValueError(f"PrioritizedSweeping: unknown priority_rule {priority_rule!r}")
        if replay_slice not in ("none", "tail"):
            raise ValueError(
                f"PrioritizedSweeping: replay_slice must be none or tail, got {replay_slice!r}"
            )
        if cycle_length is not None and cycle_length < 1:
            raise ValueError(f"PrioritizedSweeping: cycle_length must be >= 1, got {cycle_length}")
        self.model = model
        self.gamma = float(gamma)
        self.queue = PriorityBuffer(capacity, self.epsilon, full_policy, ties)
        self.reinsert = reinsert
        self.predecessor_threshold = predecessor_threshold
        self.priority_rule = priority_rule
        self.gate_predecessors = gate_predecessors
        self.online_predecessors = online_predecessors
        self.shuffle_predecessors = shuffle_predecessors
        self.cycle_length = cycle_length or capacity or 1
        self.replay_slice = replay_slice

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        r"""Queue the real step's pair with :math:`|\Delta Q|`; maybe its predecessors too."""
        s, a = transition.state, transition.action
        change = abs(delta_q)
        self.queue.insert((s, a), change)
        if self.online_predecessors and change > self.epsilon:
            self.insert_predecessors(s, change, values, None)

    def insert_predecessors(
        self,
        state: int,
        popped_priority: float,
        values: ValueTable,
        rng: np.random.Generator | None,
    ) -> None:
        """Insert every predecessor ``(s'', a'')`` of ``state`` with its priority."""
        model, gamma, rows, v = self.model, self.gamma, values.rows, values.v
        items = model.predecessor_items(state, self.predecessor_threshold)
        if rng is not None and self.shuffle_predecessors and len(items) > 1:
            order = np.arange(len(items))
            shuffle_in_place(order, len(items), rng)
            items = [items[i] for i in order]
        for (s2, a2), probability in items:
            error = prioritized_sweeping_priority(model.backup(v, s2, a2, gamma), rows[s2][a2])
            if self.priority_rule == "predecessor":
                priority = error
            elif self.priority_rule == "arrival":
                if error <= 0.0:
                    continue
                priority = arrival_priority(popped_priority, probability)
            else:
                priority = sample_weighted_priority(
                    probability, model.rewards.rows[s2][a2], gamma, v[state], rows[s2][a2]
                )
            self.queue.insert((s2, a2), priority)

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Pop and back up until the queue is empty, ``stop`` says so, or ``budget`` is spent."""
        if self.replay_slice == "tail":
            self.queue.keep_lowest(self.cycle_length)
        return run_phase(
            values,
            stop,
            budget,
            lambda limit: queue_loop(
                self.queue,
                lambda s, a, popped: self._backup(values, rng, s, a, popped),
                self.cycle_length,
                stop,
                limit,
            ),
            has_items=len(self.queue) > 0,
            begin_if_empty=True,
        )

    def _backup(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        s: int,
        a: int,
        popped_priority: float,
    ) -> tuple[float, float]:
        new = self.model.backup(values.v, s, a, self.gamma)
        old = values.set(s, a, new)
        change = abs(new - old)
        if self.reinsert:
            self.queue.insert((s, a), change)
        if not self.gate_predecessors or change > self.epsilon:
            self.insert_predecessors(s, popped_priority, values, rng)
        return old, new


class ValueIterationSweep:
    """Asynchronous value iteration over every known pair, re-shuffled each full pass.

    A pass is one sweep of the known pairs (fixed when the phase starts). Without a stop
    criterion that can stop (e.g. :class:`~neurorl.replay.stopping.BellmanResidualBelow`) a
    budget is required.
    """

    def __init__(self, model: WorldModel, gamma: float, shuffle: bool = True) -> None:
        check_rates(1.0, gamma, "ValueIterationSweep")
        self.model = model
        self.gamma = float(gamma)
        self.shuffle = shuffle

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        """Nothing to store: the agent has already updated the world model."""

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Sweep the known pairs until ``stop`` or ``budget``."""
        known = self.model.known_pairs()
        model, gamma = self.model, self.gamma

        order = np.arange(len(known))

        def next_pass() -> list[tuple[int, int]]:
            if not self.shuffle:
                return known
            shuffle_in_place(order, len(known), rng)  # reshuffles the previous pass's order
            return [known[i] for i in order]

        def backup(pair: tuple[int, int]) -> tuple[int, int, float, float]:
            s, a = pair
            new = model.backup(values.v, s, a, gamma)
            return s, a, values.set(s, a, new), new

        return run_phase(
            values,
            stop,
            budget,
            lambda limit: sweep_loop(next_pass, backup, stop, limit),
            has_items=bool(known),
        )


class DynaPlanning:
    r"""Dyna-Q planning steps (Sutton 1990; Sutton & Barto 2018 §8.2).

    Each step draws a previously observed pair uniformly, takes an outcome from the model and
    applies :math:`Q(s,a) \leftarrow Q(s,a) + \alpha[\hat r + \gamma \max_{a'} Q(\hat s',a') -
    Q(s,a)]`. ``update="sample"``: :math:`\hat s' \sim \hat T(s,a,\cdot)` and
    :math:`\hat r = \hat R(s,a,\hat s')` (with a window of 1 outcome the model is Dyna-Q's
    deterministic "last outcome" table); ``"expected"``: the target is the Eq. 4 backup. A pass
    is as many steps as there are observed pairs; the usual budget is the number of planning
    steps ``n`` per real step.
    """

    def __init__(
        self,
        model: WorldModel,
        alpha: float,
        gamma: float,
        update: Literal["sample", "expected"] = "sample",
    ) -> None:
        check_rates(alpha, gamma, "DynaPlanning")
        if update not in ("sample", "expected"):
            raise ValueError(f"DynaPlanning: update must be 'sample' or 'expected', got {update!r}")
        self.model = model
        self.alpha = float(alpha)
        self.gamma = float(gamma)
        self.update = update
        self.pairs: list[tuple[int, int]] = []
        self._seen: set[tuple[int, int]] = set()

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        """Remember the pair as a candidate for planning."""
        pair = (transition.state, transition.action)
        if pair not in self._seen:
            self._seen.add(pair)
            self.pairs.append(pair)

    def _outcome(
        self, values: ValueTable, s: int, a: int, rng: np.random.Generator
    ) -> tuple[float, float]:
        r"""The planning target's reward and successor value: sampled, or their expectations."""
        model = self.model
        if self.update == "expected":
            return model.rewards.rows[s][a], model.expected_value(values.v, s, a)
        outcomes = model.transitions.successors(s, a)
        s2 = outcomes[0][0]
        if len(outcomes) > 1:
            u, cumulative = rng.random(), 0.0
            for candidate, p in outcomes:
                s2 = candidate
                cumulative += p
                if u < cumulative:
                    break
        return model.rewards.reward(s, a, s2), values.v[s2]

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Run planning steps until ``stop`` or ``budget``."""
        rows, alpha, gamma, pairs = values.rows, self.alpha, self.gamma, self.pairs

        def next_pass() -> list[int]:
            return rng.integers(0, len(pairs), size=len(pairs)).tolist()  # type: ignore[no-any-return]

        def backup(index: int) -> tuple[int, int, float, float]:
            s, a = pairs[index]
            old = rows[s][a]
            reward, v_next = self._outcome(values, s, a, rng)
            new = old + q_learning_increment(old, reward, gamma, v_next, False, alpha)
            values.set(s, a, new)
            return s, a, old, new

        return run_phase(
            values,
            stop,
            budget,
            lambda limit: sweep_loop(next_pass, backup, stop, limit),
            has_items=bool(pairs),
        )
