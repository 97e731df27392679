r"""A meta-controller that composes experts behind the :class:`~neurorl.agents.Agent` protocol.

Massi et al. (2022) §4.1.3, after Dromnelle et al. (2020b). At each
decision in state :math:`s` the meta-controller

1. reads each expert's low-pass filtered action distribution :math:`f_E(s)` and filtered planning
   cost :math:`C_E(s)`, and asks its *arbitration* (a pure function of these statistics, see
   :mod:`neurorl.rules.arbitration`) which expert wins;
2. lets only the winner plan (on the first visit of a state every expert plans, so that each gets
   a cost estimate: reference code), and filters the cost of those that planned:
   :math:`C_E(s) \leftarrow (1-\lambda) C_E(s) + \lambda c`;
3. asks every expert for its decision distribution and filters it:
   :math:`f_E(s) \leftarrow (1-\lambda) f_E(s) + \lambda p`;
4. executes an action drawn from the winner's distribution.

Every expert learns from every executed transition, whoever chose it. After a reward, each expert
resets ``Q(goal, ·) = 0`` before learning from the rewarded transition, and nobody learns from the
next transition (the teleport back to a departure state): reference behaviour (X35).

The cost of a planning phase is ``backups + 1`` (``cost="backups"``: the backups or replayed
updates, plus one unit for the decision, deterministic, X13) or its wall-clock seconds
(``cost="time"``, paper and reference code).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.agents.experts import Expert
from neurorl.core.types import check_state
from neurorl.rules.arbitration import (
    ExpertiseFormula,
    Selection,
    entropy_and_cost_expertise,
    entropy_bits,
    entropy_only_expertise,
    low_pass,
    select_expert,
)
from neurorl.rules.selection import sample_categorical

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ExpertStats:
    """What an arbitration sees in the current state."""

    entropies: FloatArray
    """Entropy in bits of each expert's filtered action distribution (Eq. 12), ``(E,)``."""
    costs: FloatArray
    """Each expert's filtered planning cost, ``(E,)``."""
    n_actions: int
    """Number of actions (for the normalised entropy)."""
    mf_index: int | None
    """Position of the model-free expert (its raw entropy weighs the cost), or None."""


Arbitration = Callable[[ExpertStats, np.random.Generator], int]
"""An arbitration criterion: statistics and a generator -> index of the winning expert."""


@dataclass(frozen=True)
class EntropyAndCost:
    """The Entropy-and-Cost criterion (Eq. 13; Dromnelle et al. 2020b)."""

    kappa: float = 1.0
    """Weight of the cost (reference code: 1.0; the paper gives none)."""
    selection: Selection = "softmax"
    """``softmax`` over expertise (paper) or ``argmax`` with random ties (reference code)."""
    beta: float = 50.0
    """Inverse temperature of the softmax selection (Table 3: 50)."""
    formula: ExpertiseFormula = "reference"
    """``reference``: normalised entropy plus exp(-kappa H_MF) times normalised cost;
    ``literal_eq13``: -(H + kappa C) as printed."""

    def __call__(self, stats: ExpertStats, rng: np.random.Generator) -> int:
        """Index of the winning expert."""
        mf_entropy = (
            float(stats.entropies[stats.mf_index])
            if stats.mf_index is not None
            else float(stats.entropies.mean())
        )
        expertise = entropy_and_cost_expertise(
            stats.entropies, stats.costs, stats.n_actions, mf_entropy, self.kappa, self.formula
        )
        return select_expert(expertise, rng, self.selection, self.beta)


@dataclass(frozen=True)
class EntropyOnly:
    """Lowest entropy wins (``EX = -H_hat``; Viejo, Khamassi et al. 2015 style)."""

    selection: Selection = "softmax"
    """``softmax`` or ``argmax``."""
    beta: float = 50.0
    """Inverse temperature of the softmax selection."""

    def __call__(self, stats: ExpertStats, rng: np.random.Generator) -> int:
        """Index of the winning expert."""
        expertise = entropy_only_expertise(stats.entropies, stats.n_actions)
        return select_expert(expertise, rng, self.selection, self.beta)


@dataclass(frozen=True)
class RandomArbitration:
    """Each expert wins with equal probability."""

    def __call__(self, stats: ExpertStats, rng: np.random.Generator) -> int:
        """Index of the winning expert."""
        n_experts = int(stats.entropies.shape[0])
        return min(int(rng.random() * n_experts), n_experts - 1)


@dataclass(frozen=True)
class FixedExpert:
    """Always the same expert (``MF_only`` / ``MB_only`` when the other one is absent)."""

    index: int = 0
    """The expert in control."""

    def __call__(self, stats: ExpertStats, rng: np.random.Generator) -> int:
        """Index of the winning expert."""
        if not 0 <= self.index < stats.entropies.shape[0]:
            raise IndexError(f"FixedExpert.index {self.index}: only {len(stats.entropies)} experts")
        return self.index


class MetaController:
    """Experts under an arbitration criterion, as one agent."""

    def __init__(
        self,
        experts: Sequence[Expert],
        arbitration: Arbitration,
        n_states: int,
        n_actions: int,
        rng: np.random.Generator,
        filter_weight: float = 0.67,
        cost: Literal["backups", "time"] = "backups",
        cost_accounting: Literal["actual", "reference"] = "actual",
        first_visit_all_plan: bool = True,
    ) -> None:
        """Compose ``experts`` (their names must be unique; ``"mf"`` marks the MF expert).

        Args:
            experts: the experts, in the order they plan and decide (reference: MB, then MF).
            arbitration: picks the winner from the statistics.
            n_states: number of states.
            n_actions: number of actions.
            rng: generator for the arbitration and the executed action.
            filter_weight: weight of the new sample in both low-pass filters (paper: 0.67,
                reference code: 0.6).
            cost: ``backups`` (deterministic count + 1 per decision) or ``time`` (seconds).
            cost_accounting: cost charged per step: ``actual`` (what the planning of this step
                cost, summed over the experts that planned) or ``reference`` (the winner's
                stored filtered cost at s, read before planning, X32).
            first_visit_all_plan: every expert plans on a state's first visit (reference code).
        """
        if not experts:
            raise ValueError("MetaController needs at least one expert")
        names = [e.name for e in experts]
        if len(set(names)) != len(names):
            raise ValueError(f"expert names must be unique, got {names}")
        if cost not in ("backups", "time"):
            raise ValueError(f"cost must be 'backups' or 'time', got {cost!r}")
        if cost_accounting not in ("actual", "reference"):
            raise ValueError(
                f"cost_accounting must be 'actual' or 'reference', got {cost_accounting!r}"
            )
        if not 0.0 <= filter_weight <= 1.0:
            raise ValueError(f"filter_weight must lie in [0, 1], got {filter_weight}")
        self.experts = list(experts)
        self.arbitration = arbitration
        self.rng = rng
        self.n_states = n_states
        self.n_actions = n_actions
        self.filter_weight = filter_weight
        self.cost = cost
        self.cost_accounting = cost_accounting
        self.first_visit_all_plan = first_visit_all_plan
        self.mf_index = names.index("mf") if "mf" in names else None
        self.filtered_probabilities = np.full((len(experts), n_states, n_actions), 1.0 / n_actions)
        self.filtered_costs = np.zeros((len(experts), n_states))
        self.visited = np.zeros(n_states, dtype=bool)
        self.last_winner = -1
        """Index of the expert that chose the last action."""
        self.last_cost = 0.0
        """Cost charged for the last decision (see ``cost_accounting``)."""
        self.last_backups = np.zeros(len(experts), dtype=np.int64)
        """Backups made by each expert for the last decision."""
        self.last_seconds = 0.0
        """Wall-clock seconds of the planning phases of the last decision."""
        self._previous: tuple[int, int] | None = None
        self._skip_learning = False
        self._total_backups = np.zeros(len(experts), dtype=np.int64)
        self._wins = np.zeros(len(experts), dtype=np.int64)

    # The Agent protocol -------------------------------------------------------------------

    def begin_episode(self, observation: int, info: dict[str, Any]) -> int:
        """Start in ``observation`` (nothing to learn yet) and choose the first action."""
        s = check_state(observation, self.n_states, "MetaController.begin_episode")
        self._previous = None
        self._skip_learning = False
        return self._decide(s)

    def step(self, reward: float, observation: int, info: dict[str, Any]) -> int:
        """Learn from the last transition, then choose the next action."""
        s = check_state(observation, self.n_states, "MetaController.step")
        self._learn(reward, s)
        return self._decide(s)

    def end_episode(self, reward: float, observation: int, terminated: bool) -> None:
        """Learn from the last transition."""
        self._learn(reward, check_state(observation, self.n_states, "MetaController.end_episode"))
        self._previous = None

    def metrics(self) -> dict[str, float]:
        """Backups and decisions won per expert, since construction."""
        out: dict[str, float] = {}
        for i, expert in enumerate(self.experts):
            out[f"{expert.name}/backups"] = float(self._total_backups[i])
            out[f"{expert.name}/decisions"] = float(self._wins[i])
        return out

    # Internals ----------------------------------------------------------------------------

    def statistics(self, state: int) -> ExpertStats:
        """The arbitration's inputs in ``state``."""
        return ExpertStats(
            entropies=entropy_bits(self.filtered_probabilities[:, state]),
            costs=self.filtered_costs[:, state].copy(),
            n_actions=self.n_actions,
            mf_index=self.mf_index,
        )

    def _learn(self, reward: float, state: int) -> None:
        if reward > 0:
            for expert in self.experts:
                expert.reward_received(state)
        if self._previous is not None and not self._skip_learning:
            s, a = self._previous
            for expert in self.experts:
                expert.learn(s, a, reward, state)
        self._skip_learning = reward > 0

    def _decide(self, state: int) -> int:
        n_experts = len(self.experts)
        winner = 0 if n_experts == 1 else self.arbitration(self.statistics(state), self.rng)
        self._wins[winner] += 1
        everyone = self.first_visit_all_plan and not self.visited[state]
        self.visited[state] = True
        stored_cost = float(self.filtered_costs[winner, state])
        charged, seconds = 0.0, 0.0
        self.last_backups[:] = 0
        winner_probabilities = None
        for i, expert in enumerate(self.experts):
            if everyone or i == winner:
                start = time.perf_counter()
                backups = int(expert.plan()["plan/backups"])
                elapsed = time.perf_counter() - start
                cost = float(backups + 1) if self.cost == "backups" else elapsed
                self.filtered_costs[i, state] = low_pass(
                    self.filtered_costs[i, state], cost, self.filter_weight
                )
                self.last_backups[i] = backups
                self._total_backups[i] += backups
                charged += cost
                seconds += elapsed
            probabilities = expert.action_probabilities(state)
            self.filtered_probabilities[i, state] = low_pass(
                self.filtered_probabilities[i, state], probabilities, self.filter_weight
            )
            if i == winner:
                winner_probabilities = probabilities
        assert winner_probabilities is not None
        action = int(sample_categorical(winner_probabilities, self.rng))
        self.last_winner = winner
        self.last_cost = charged if self.cost_accounting == "actual" else stored_cost
        self.last_seconds = seconds
        self._previous = (state, action)
        return action
