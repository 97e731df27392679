r"""The linear "neural" Q-learner of lecture ``004_a2389cbe5b921094.txt``.

State and action are one-hot vectors ``s`` (size S) and ``a`` (size A); the action value is the
bilinear form

.. math:: Q(s, a) = \sum_{k,l} w_{kl}\, a_k\, s_l

and minimising ``E = 1/2 (r + gamma Q(s', a') - Q(s, a))^2`` by the semi-gradient gives the
Hebbian-like three-factor rule

.. math:: \Delta w_{ij} = \eta\, \delta\, a_i\, s_j.

The slide writes the Q-learning and SARSA lines without the ``Q(s, a) +`` on the right-hand
side; it is an increment. With one-hot inputs this is exactly tabular Q-learning on
``w.T``, which the tests check.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def linear_q_values(weights: ArrayLike, state_features: ArrayLike) -> FloatArray:
    """Action values ``Q(s, .) = W s`` for weights ``(..., A, S)`` and features ``(..., S)``."""
    w = np.asarray(weights, dtype=np.float64)
    s = np.asarray(state_features, dtype=np.float64)
    q: FloatArray = np.einsum("...as,...s->...a", w, s)
    return q


def linear_q_update(
    weights: ArrayLike,
    state_features: ArrayLike,
    action_features: ArrayLike,
    delta: ArrayLike,
    learning_rate: float,
) -> FloatArray:
    r"""Return ``W + eta * delta * outer(a, s)``, the rule :math:`\Delta w_{ij} = \eta\delta a_i s_j`.

    Args:
        weights: ``(..., A, S)``.
        state_features: ``s``, ``(..., S)`` (one-hot in the lecture, any features work).
        action_features: ``a``, ``(..., A)``.
        delta: TD error, ``(...)``.
        learning_rate: ``eta``.

    >>> w = linear_q_update(np.zeros((2, 3)), [0, 1, 0], [1, 0], delta=0.5, learning_rate=0.1)
    >>> w.tolist()
    [[0.0, 0.05, 0.0], [0.0, 0.0, 0.0]]
    """
    w = np.asarray(weights, dtype=np.float64)
    s = np.asarray(state_features, dtype=np.float64)
    a = np.asarray(action_features, dtype=np.float64)
    d = np.asarray(delta, dtype=np.float64)
    increment = learning_rate * d[..., None, None] * a[..., :, None] * s[..., None, :]
    new_w: FloatArray = w + increment
    return new_w
