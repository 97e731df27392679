r"""Reward models learned from experience (Massi et al. 2022 §2.1, §4.1.1; spec §1.4, X16).

Every model exposes the expected immediate reward of a pair, :math:`\hat R(s, a)`, which the
value-iteration backup (Eq. 4) uses:

.. math:: Q(s,a) \leftarrow \hat R(s,a) + \gamma \sum_{s'} \hat T(s,a,s') \max_k Q(s',k)

For models that keep a reward per transition, :math:`\hat R(s,a) = \sum_{s'} \hat T(s,a,s')\,
\hat R(s,a,s')`, which makes Eq. 4 equal to E3's form :math:`\sum_{s'}\hat T[\hat R + \gamma V]`.

* :class:`LastReward`: :math:`\hat R(s,a)` = reward of the last visit of ``(s, a)`` (E1/E2 refs,
  option ``reward_model="last_per_pair"``).
* :class:`LastTransitionReward`: :math:`\hat R(s,a,s')` = reward of the last ``(s,a,s')``
  (library default for E2, §4 rule).
* :class:`MeanTransitionReward`: running mean of the rewards of ``(s,a,s')`` (paper §2.1 text).
* :class:`GoalReward`: E3's reward model, :math:`\hat R(s,a) = \hat T(s,a,g)\,r_g` for every
  known goal ``g`` and every recorded link ``(s, a) -> g``; ``r_g`` is overwritten by the reward
  observed at each entry into ``g`` (so a moved goal's value becomes 0 when revisited).

Models keep their tables as Python lists (``rows``) so that per-backup reads are cheap; the numpy
``expected`` property is built on demand for vectorised code.
"""

from __future__ import annotations

from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from neurorl.models.transition import TransitionModel

FloatArray = NDArray[np.float64]

RewardKind = Literal["last_per_pair", "last_per_transition", "mean_per_transition", "goal"]


class RewardModel(Protocol):
    """What the planners need from a reward model."""

    rows: list[list[float]]
    r"""``rows[s][a]`` = :math:`\hat R(s,a)`, kept current by :meth:`observe`."""

    def observe(
        self, state: int, action: int, reward: float, next_state: int, transitions: TransitionModel
    ) -> None:
        """Learn from one transition; ``transitions`` has already counted it."""
        ...

    def reward(self, state: int, action: int, next_state: int) -> float:
        """Reward to use for a sampled outcome (Dyna-Q sample backups)."""
        ...

    @property
    def expected(self) -> FloatArray:
        r"""``(S, A)`` array of :math:`\hat R(s,a)` (a copy)."""
        ...


class _PairTable:
    def __init__(self, n_states: int, n_actions: int) -> None:
        self.n_states, self.n_actions = n_states, n_actions
        self.rows: list[list[float]] = [[0.0] * n_actions for _ in range(n_states)]

    @property
    def expected(self) -> FloatArray:
        """``(S, A)`` array of the expected immediate rewards."""
        return np.array(self.rows, dtype=np.float64)


class LastReward(_PairTable):
    r""":math:`\hat R(s,a) = r` of the last visit of ``(s, a)``, whatever the outcome."""

    def observe(
        self, state: int, action: int, reward: float, next_state: int, transitions: TransitionModel
    ) -> None:
        """Overwrite the pair's reward."""
        self.rows[state][action] = float(reward)

    def reward(self, state: int, action: int, next_state: int) -> float:
        """The pair's last reward."""
        return self.rows[state][action]


class _PerTransition(_PairTable):
    def __init__(self, n_states: int, n_actions: int) -> None:
        super().__init__(n_states, n_actions)
        self.per_transition: FloatArray = np.zeros((n_states, n_actions, n_states))

    def _refresh(self, state: int, action: int, transitions: TransitionModel) -> None:
        table = self.per_transition[state, action]
        self.rows[state][action] = sum(
            p * float(table[s2]) for s2, p in transitions.successors(state, action)
        )

    def reward(self, state: int, action: int, next_state: int) -> float:
        r""":math:`\hat R(s, a, s')`."""
        return float(self.per_transition[state, action, next_state])


class LastTransitionReward(_PerTransition):
    r""":math:`\hat R(s,a,s')` = reward of the last ``(s, a, s')``; :math:`\hat R(s,a)=\sum \hat T \hat R`."""

    def observe(
        self, state: int, action: int, reward: float, next_state: int, transitions: TransitionModel
    ) -> None:
        """Overwrite the transition's reward and refresh the pair's expectation."""
        self.per_transition[state, action, next_state] = reward
        self._refresh(state, action, transitions)


class MeanTransitionReward(_PerTransition):
    r""":math:`\hat R(s,a,s')` = mean reward of all visits of ``(s, a, s')`` (paper §2.1)."""

    def __init__(self, n_states: int, n_actions: int) -> None:
        super().__init__(n_states, n_actions)
        self._n: NDArray[np.int64] = np.zeros((n_states, n_actions, n_states), dtype=np.int64)

    def observe(
        self, state: int, action: int, reward: float, next_state: int, transitions: TransitionModel
    ) -> None:
        """Update the running mean and refresh the pair's expectation."""
        self._n[state, action, next_state] += 1
        n = self._n[state, action, next_state]
        old = self.per_transition[state, action, next_state]
        self.per_transition[state, action, next_state] = old + (reward - old) / n
        self._refresh(state, action, transitions)


class GoalReward(_PairTable):
    r"""E3's goal reward model (Massi et al. 2022 §4.1.1; spec §4.2).

    A state becomes a known goal the first time a non-zero reward is received on entering it.
    Each pair seen entering a known goal is a *link*. At every observation, for every link,
    :math:`\hat R(s,a) = \sum_g \hat T(s,a,g)\, r_g` with ``r_g`` the last reward observed on
    entering ``g``.

    Attributes:
        goals: ``{goal_state: last reward observed on entering it}``.
        links: ``{goal_state: {(s, a): None}}`` in first-seen order.
    """

    def __init__(self, n_states: int, n_actions: int) -> None:
        super().__init__(n_states, n_actions)
        self.goals: dict[int, float] = {}
        self.links: dict[int, dict[tuple[int, int], None]] = {}

    def observe(
        self, state: int, action: int, reward: float, next_state: int, transitions: TransitionModel
    ) -> None:
        r"""Record goals and links, then recompute :math:`\hat R` of every link."""
        if next_state in self.goals or reward != 0.0:
            self.goals[next_state] = float(reward)
            self.links.setdefault(next_state, {})[(state, action)] = None
        linked = {pair for pairs in self.links.values() for pair in pairs}
        p = transitions.probabilities
        for s, a in linked:
            self.rows[s][a] = sum(float(p[s, a, g]) * r_g for g, r_g in self.goals.items())

    def reward(self, state: int, action: int, next_state: int) -> float:
        """The goal's value if ``next_state`` is a known goal, else 0."""
        return self.goals.get(next_state, 0.0)


def make_reward_model(kind: RewardKind, n_states: int, n_actions: int) -> RewardModel:
    """Build a reward model by name (the option names of the Massi spec)."""
    if kind == "last_per_pair":
        return LastReward(n_states, n_actions)
    if kind == "last_per_transition":
        return LastTransitionReward(n_states, n_actions)
    if kind == "mean_per_transition":
        return MeanTransitionReward(n_states, n_actions)
    if kind == "goal":
        return GoalReward(n_states, n_actions)
    raise ValueError(
        f"unknown reward model {kind!r}; choose last_per_pair, last_per_transition, "
        "mean_per_transition or goal"
    )
