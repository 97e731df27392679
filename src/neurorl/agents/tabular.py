r"""Model-free tabular agents: Q-learning, SARSA, expected SARSA and actor-critic.

Each agent owns its value tables and its ``numpy.random.Generator`` and applies the pure rules
of :mod:`neurorl.rules`. Action selection is softmax with inverse temperature ``beta`` or
epsilon-greedy, both restricted to the allowed actions of the state (``info["action_mask"]``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.core.types import check_state
from neurorl.rules import (
    actor_critic_td,
    epsilon_greedy_probabilities,
    expected_sarsa_td,
    q_learning_td,
    sample_categorical,
    sarsa_td,
    softmax_probabilities,
)

Algorithm = Literal["q-learning", "sarsa", "expected-sarsa", "actor-critic"]
Exploration = Literal["softmax", "epsilon-greedy"]


@dataclass(frozen=True, slots=True)
class TabularAgentConfig:
    """Parameters of a model-free tabular agent (lecture 000 defaults: alpha 0.1, gamma 0.9)."""

    algorithm: Algorithm = "q-learning"
    """Update rule: ``q-learning``, ``sarsa``, ``expected-sarsa`` or ``actor-critic``."""
    exploration: Exploration = "softmax"
    """Action selection: ``softmax`` (inverse temperature ``beta``) or ``epsilon-greedy``."""
    alpha: float = 0.1
    """Learning rate (critic's for actor-critic)."""
    alpha_actor: float = 0.1
    """Actor learning rate (actor-critic only)."""
    gamma: float = 0.9
    """Discount factor."""
    beta: float = 5.0
    """Softmax inverse temperature."""
    epsilon: float = 0.1
    """Exploration rate of epsilon-greedy."""
    initial_value: float = 0.0
    """Initial Q (or V and preferences)."""

    def __post_init__(self) -> None:
        if self.algorithm not in ("q-learning", "sarsa", "expected-sarsa", "actor-critic"):
            raise ValueError(f"unknown algorithm {self.algorithm!r}")
        if self.exploration not in ("softmax", "epsilon-greedy"):
            raise ValueError(f"unknown exploration {self.exploration!r}")
        # alpha = 0 is allowed: it freezes the table, to evaluate a learned policy greedily.
        for name in ("alpha", "alpha_actor", "gamma", "epsilon"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {value}")
        if self.beta < 0:
            raise ValueError(f"beta must be >= 0, got {self.beta}")


class TabularAgent:
    r"""A model-free tabular agent implementing :class:`neurorl.agents.Agent`.

    Updates (lecture 000, "Different Temporal-Difference (TD) methods"):

    * Q-learning: :math:`Q(s,a) \leftarrow Q(s,a) + \alpha[r + \gamma\max_{a'}Q(s',a') - Q(s,a)]`
    * SARSA: the same with :math:`Q(s', a')` of the action actually chosen next
    * expected SARSA: with :math:`\sum_{a'}\pi(a'|s')Q(s',a')`
    * actor-critic: critic :math:`V(s) \leftarrow V(s) + \alpha\delta`, actor preferences
      :math:`p(s,a) \leftarrow p(s,a) + \alpha_{actor}\delta`, policy = softmax/eps-greedy of ``p``.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: TabularAgentConfig,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> None:
        self.config = config
        self.rng = rng
        self.q: NDArray[np.float64] = np.full((n_states, n_actions), config.initial_value)
        self.v: NDArray[np.float64] = np.full(n_states, config.initial_value)
        self.allowed = (
            np.ones((n_states, n_actions), dtype=bool)
            if allowed_actions is None
            else np.asarray(allowed_actions, dtype=bool)
        )
        self._state = -1
        self._action = -1
        self._td_sum = 0.0
        self._steps = 0

    # -- policy -------------------------------------------------------------------------------
    def policy(self, state: int) -> NDArray[np.float64]:
        """Action probabilities in ``state``."""
        values = self.q[state]
        mask = self.allowed[state]
        if self.config.exploration == "softmax":
            return softmax_probabilities(values, self.config.beta, mask)
        return epsilon_greedy_probabilities(values, self.config.epsilon, mask)

    def _act(self, state: int) -> int:
        self._state = state
        self._action = int(sample_categorical(self.policy(state), self.rng))
        return self._action

    # -- lifecycle -----------------------------------------------------------------------------
    def begin_episode(self, observation: int, info: dict[str, Any]) -> int:
        """Start an episode; returns the first action."""
        self._td_sum, self._steps = 0.0, 0
        return self._act(check_state(observation, self.q.shape[0], "TabularAgent.begin_episode"))

    def step(self, reward: float, observation: int, info: dict[str, Any]) -> int:
        """Learn from ``(s, a, reward, observation)`` and choose the next action."""
        s_next = check_state(observation, self.q.shape[0], "TabularAgent.step")
        if self.config.algorithm == "sarsa":
            # SARSA needs a' before it can update: choose it first, then learn.
            s, a = self._state, self._action
            a_next = self._act(s_next)
            delta = float(sarsa_td(self.q[s], a, reward, self.config.gamma, self.q[s_next], a_next))
            self.q[s, a] += self.config.alpha * delta
            self._record(delta)
            return a_next
        self._learn(reward, s_next, self.config.gamma)
        return self._act(s_next)

    def end_episode(self, reward: float, observation: int, terminated: bool) -> None:
        """Learn from the final transition; a terminal successor has value 0."""
        discount = 0.0 if terminated else self.config.gamma
        s_next = check_state(observation, self.q.shape[0], "TabularAgent.end_episode")
        if self.config.algorithm == "sarsa" and not terminated:
            # Truncated episode: bootstrap on the policy's expectation, since no a' will be taken.
            self._learn(reward, s_next, discount, expected=True)
            return
        self._learn(reward, s_next, discount)

    def metrics(self) -> dict[str, float]:
        """Mean absolute TD error over the episode."""
        return {"train/mean_abs_td": self._td_sum / max(self._steps, 1)}

    # -- learning ------------------------------------------------------------------------------
    def _learn(self, reward: float, s_next: int, discount: float, expected: bool = False) -> None:
        s, a, cfg = self._state, self._action, self.config
        if cfg.algorithm == "actor-critic":
            delta = float(actor_critic_td(self.v[s], reward, discount, self.v[s_next]))
            self.v[s] += cfg.alpha * delta
            self.q[s, a] += cfg.alpha_actor * delta  # q holds the actor's preferences
        elif cfg.algorithm == "q-learning" and not expected:
            masked_next = np.where(self.allowed[s_next], self.q[s_next], -np.inf)
            delta = float(q_learning_td(self.q[s], a, reward, discount, masked_next))
            self.q[s, a] += cfg.alpha * delta
        else:
            probs = self.policy(s_next)
            delta = float(expected_sarsa_td(self.q[s], a, reward, discount, self.q[s_next], probs))
            self.q[s, a] += cfg.alpha * delta
        self._record(delta)

    def _record(self, delta: float) -> None:
        self._td_sum += abs(delta)
        self._steps += 1
