r"""Decision rules as objects, for agents composed from parts (:class:`~neurorl.agents.ReplayAgent`).

A policy turns one row of the value table into a decision. It sees ``Q(s, ·)`` as a sequence of
floats and the allowed actions of ``s`` as a list of indices (the layout of
:class:`~neurorl.core.types.ValueTable`), and draws from the agent's generator.

* :class:`SoftmaxPolicy`: Eq. 2 of Massi et al. (2022), one uniform draw per decision
  (:func:`neurorl.rules.scalar.softmax_sample`, the draw of the compiled kernels).
* :class:`EpsilonGreedyPolicy`: a uniformly random allowed action with probability
  :math:`\epsilon`, else a greedy one with ties broken at random (lecture 004).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from neurorl.rules.scalar import inverse_cdf_index, softmax_sample
from neurorl.rules.selection import epsilon_greedy_probabilities, softmax_probabilities

FloatArray = NDArray[np.float64]


@runtime_checkable
class Policy(Protocol):
    """What a composed agent needs to decide."""

    def sample(
        self, q_row: Sequence[float], allowed: Sequence[int], rng: np.random.Generator
    ) -> int:
        """Draw an action among ``allowed`` (a non-empty list of indices)."""
        ...

    def probabilities(self, q_row: Sequence[float], allowed: Sequence[int]) -> FloatArray:
        """The decision distribution over all actions (0 for disallowed ones)."""
        ...


def _mask(n_actions: int, allowed: Sequence[int]) -> list[bool]:
    mask = [False] * n_actions
    for a in allowed:
        mask[a] = True
    return mask


@dataclass(frozen=True, slots=True)
class SoftmaxPolicy:
    r"""Softmax (Boltzmann) decisions, :math:`P(a|s) \propto \exp(\beta Q(s,a))` (Eq. 2).

    Args:
        beta: inverse temperature :math:`\beta \ge 0` (Massi et al. 2022: 3, 15, 50).

    >>> SoftmaxPolicy(beta=0.0).probabilities([1.0, 5.0, 2.0], [0, 2]).tolist()
    [0.5, 0.0, 0.5]
    """

    beta: float

    def __post_init__(self) -> None:
        if not (self.beta >= 0 and math.isfinite(self.beta)):
            raise ValueError(f"SoftmaxPolicy: beta must be finite and >= 0, got {self.beta}")

    def sample(
        self, q_row: Sequence[float], allowed: Sequence[int], rng: np.random.Generator
    ) -> int:
        """One uniform draw, inverse CDF over the allowed actions."""
        return softmax_sample(q_row, _mask(len(q_row), allowed), self.beta, rng.random())

    def probabilities(self, q_row: Sequence[float], allowed: Sequence[int]) -> FloatArray:
        """Eq. 2 over the allowed actions."""
        return softmax_probabilities(q_row, self.beta, _mask(len(q_row), allowed))


@dataclass(frozen=True, slots=True)
class EpsilonGreedyPolicy:
    r"""Epsilon-greedy decisions with random tie-breaking among the greedy actions.

    Args:
        epsilon: exploration probability :math:`\epsilon \in [0, 1]`.

    >>> EpsilonGreedyPolicy(epsilon=0.5).probabilities([0.0, 1.0, 1.0], [0, 1, 2]).round(4).tolist()
    [0.1667, 0.4167, 0.4167]
    """

    epsilon: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"EpsilonGreedyPolicy: epsilon must lie in [0, 1], got {self.epsilon}")

    def sample(
        self, q_row: Sequence[float], allowed: Sequence[int], rng: np.random.Generator
    ) -> int:
        """One uniform draw, inverse CDF over :meth:`probabilities`."""
        return inverse_cdf_index(np.cumsum(self.probabilities(q_row, allowed)), rng.random())

    def probabilities(self, q_row: Sequence[float], allowed: Sequence[int]) -> FloatArray:
        r""":math:`\epsilon/|A(s)|` each, plus :math:`(1-\epsilon)` shared by the greedy ones."""
        return epsilon_greedy_probabilities(q_row, self.epsilon, _mask(len(q_row), allowed))
