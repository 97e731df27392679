r"""A world model: transition model + reward model + terminal/absorbing states.

:meth:`WorldModel.backup` is the value-iteration backup of Massi et al. (2022), Eq. 4, on the
learned model:

.. math:: Q(s,a) \leftarrow \hat R(s,a) + \gamma \sum_{s'} \hat T(s,a,s') \max_k Q(s',k)

One application to one ``(s, a)`` is one *backup*, the unit of planning cost. The value
:math:`\max_k Q(s',k)` is read from a list ``v`` kept by :class:`neurorl.replay.ValueTable`,
which holds 0 for terminal and absorbing states.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from neurorl.models.reward import RewardKind, RewardModel, make_reward_model
from neurorl.models.transition import Estimate, Prior, TransitionModel, WindowMode, check_index
from neurorl.rules.scalar import backup_term

FloatArray = NDArray[np.float64]


class WorldModel:
    """Transition and reward models learned together from ``(s, a, r, s', terminal)``.

    Args:
        n_states: number of states.
        n_actions: number of actions.
        window: sliding window of outcomes per pair (``None``: all), see :class:`TransitionModel`.
        estimate: ``"counts"`` or ``"running"``.
        prior: ``"zero"`` or ``"uniform"`` for unvisited pairs.
        reward: reward model name, see :func:`neurorl.models.reward.make_reward_model`.
        window_mode: ``"exact"`` or ``"reference"`` (E3 reference window, X30).

    Attributes:
        transitions: the :class:`TransitionModel`.
        rewards: the reward model.
        terminal: ``(S,)`` states observed as terminal (their value is 0 in backups).
        absorbing: ``(S,)`` states treated as absorbing: never backed up, value 0 (E3's goal).

    >>> model = WorldModel(2, 1)
    >>> model.observe(0, 0, 1.0, 1, terminal=True)
    >>> model.backup([0.0, 5.0], 0, 0, gamma=0.9)  # V(1) is 0 in a ValueTable; here 5 is used
    5.5
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        window: int | None = None,
        estimate: Estimate = "counts",
        prior: Prior = "zero",
        reward: RewardKind = "last_per_transition",
        window_mode: WindowMode = "exact",
    ) -> None:
        self.n_states = n_states
        self.n_actions = n_actions
        self.transitions = TransitionModel(
            n_states, n_actions, window, estimate, prior, window_mode
        )
        self.rewards: RewardModel = make_reward_model(reward, n_states, n_actions)
        self.terminal: NDArray[np.bool_] = np.zeros(n_states, dtype=bool)
        self.absorbing: NDArray[np.bool_] = np.zeros(n_states, dtype=bool)

    def observe(
        self, state: int, action: int, reward: float, next_state: int, terminal: bool = False
    ) -> None:
        """Learn from one real transition (raises ``ValueError`` for indices out of range)."""
        self.transitions.observe(state, action, next_state)
        self.rewards.observe(
            int(state), int(action), float(reward), int(next_state), self.transitions
        )
        if terminal:
            self.terminal[int(next_state)] = True

    def backup(self, v: Sequence[float], state: int, action: int, gamma: float) -> float:
        r"""Eq. 4 for one pair, with ``v[s'] = max_k Q(s', k)``; does not modify anything.

        :math:`\sum_{s'} \hat T(s,a,s')[\hat R(s,a,s') + \gamma v(s')]`, one
        :func:`~neurorl.rules.scalar.backup_term` per observed successor.
        """
        total = 0.0
        reward = self.rewards.reward
        for s2, p in self.transitions.successors(state, action):
            total += backup_term(p, reward(state, action, s2), gamma, v[s2])
        return total

    def expected_value(self, v: Sequence[float], state: int, action: int) -> float:
        r""":math:`\sum_{s'} \hat T(s,a,s')\, v(s')` over the observed successors."""
        total = 0.0
        for s2, p in self.transitions.successors(state, action):
            total += p * v[s2]
        return total

    def known_pairs(self) -> list[tuple[int, int]]:
        """Pairs with at least one outcome, excluding absorbing states, in ``(s, a)`` order."""
        known = self.transitions.known_pairs() & ~self.absorbing[:, None]
        return [(s, a) for s, a in np.argwhere(known).tolist()]

    def predecessors(self, state: int, threshold: float | None = None) -> list[tuple[int, int]]:
        """Pairs leading to ``state`` (see :meth:`TransitionModel.predecessors`), minus absorbing."""
        pairs = self.transitions.predecessors(state, threshold)
        if not self.absorbing.any():
            return pairs
        return [(s, a) for s, a in pairs if not self.absorbing[s]]

    def predecessor_items(
        self, state: int, threshold: float | None = None
    ) -> list[tuple[tuple[int, int], float]]:
        """``[((s'', a''), T(s'', a'', state)), ...]`` for the pairs of :meth:`predecessors`."""
        items = self.transitions.leading_to(state)
        absorbing = self.absorbing.tolist() if self.absorbing.any() else None
        return [
            (pair, p)
            for pair, p in items
            if (threshold is None or p > threshold)
            and (absorbing is None or not absorbing[pair[0]])
        ]

    def set_absorbing(self, state: int, absorbing: bool = True) -> None:
        """Mark ``state`` absorbing (E3: a goal's outgoing transitions are ignored)."""
        self.absorbing[check_index(state, self.n_states, "state", "WorldModel.set_absorbing")] = (
            absorbing
        )

    def zero_value_states(self) -> NDArray[np.bool_]:
        """``(S,)`` states whose value is 0 in backups (terminal or absorbing)."""
        mask: NDArray[np.bool_] = self.terminal | self.absorbing
        return mask
