r"""Action selection: softmax (Boltzmann), epsilon-greedy and greedy with random tie-break.

All functions take action values of shape ``(..., A)`` and an optional boolean ``mask`` of the
same shape (``True`` = allowed), and broadcast over the leading axes. Sampling uses one uniform
draw per decision and the inverse CDF, as the Massi et al. (2022) reference implementations do,
so that a given ``numpy.random.Generator`` state always yields the same choices.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _mask_or_all(values: FloatArray, mask: ArrayLike | None) -> NDArray[np.bool_]:
    if mask is None:
        return np.ones(values.shape, dtype=bool)
    allowed = np.broadcast_to(np.asarray(mask, dtype=bool), values.shape)
    if not np.all(allowed.any(axis=-1)):
        bad = np.argwhere(~allowed.any(axis=-1))
        raise ValueError(f"no allowed action at batch index {tuple(bad[0])}: the mask is all False")
    return allowed


def softmax_probabilities(
    q_values: ArrayLike, beta: ArrayLike, mask: ArrayLike | None = None
) -> FloatArray:
    r"""Softmax policy with inverse temperature ``beta`` (lecture 000; Massi et al. 2022 Eq. 2).

    .. math:: P(a \mid s) = \frac{\exp(\beta Q(s,a))}{\sum_{b \in A(s)} \exp(\beta Q(s,b))}

    The maximum of ``beta * Q`` over the allowed actions is subtracted before exponentiating,
    which is mathematically identical and never overflows. Disallowed actions get probability 0.

    Args:
        q_values: shape ``(..., A)``.
        beta: inverse temperature (``>= 0``), scalar or shape ``(...)``.
        mask: allowed actions, boolean ``(..., A)``; ``None`` allows all.

    Returns:
        Probabilities, shape ``(..., A)``, summing to 1 on the last axis.

    >>> softmax_probabilities([1000.0, 1000.0, -5.0], beta=1.0, mask=[True, True, False]).tolist()
    [0.5, 0.5, 0.0]
    """
    q = np.asarray(q_values, dtype=np.float64)
    beta_arr = np.asarray(beta, dtype=np.float64)
    if np.any(beta_arr < 0) or not np.all(np.isfinite(beta_arr)):
        raise ValueError(f"beta must be finite and >= 0, got {beta!r}")
    allowed = _mask_or_all(q, mask)
    logits = np.where(allowed, beta_arr[..., None] * q, -np.inf)
    logits = logits - logits.max(axis=-1, keepdims=True)
    weights = np.exp(logits)
    probs: FloatArray = weights / weights.sum(axis=-1, keepdims=True)
    return probs


def epsilon_greedy_probabilities(
    q_values: ArrayLike, epsilon: ArrayLike, mask: ArrayLike | None = None
) -> FloatArray:
    r"""Epsilon-greedy policy with ties among greedy actions split evenly (lecture 004).

    .. math:: \pi(a|s) = \frac{\epsilon}{|A(s)|} + (1-\epsilon)\frac{[a \in \arg\max Q]}{|\arg\max Q|}

    >>> epsilon_greedy_probabilities([0.0, 1.0, 1.0, 0.0], epsilon=0.4).tolist()
    [0.1, 0.4, 0.4, 0.1]
    """
    q = np.asarray(q_values, dtype=np.float64)
    eps = np.asarray(epsilon, dtype=np.float64)
    if np.any((eps < 0) | (eps > 1)):
        raise ValueError(f"epsilon must lie in [0, 1], got {epsilon!r}")
    allowed = _mask_or_all(q, mask)
    masked = np.where(allowed, q, -np.inf)
    is_best = allowed & (masked == masked.max(axis=-1, keepdims=True))
    n_allowed = allowed.sum(axis=-1, keepdims=True)
    n_best = is_best.sum(axis=-1, keepdims=True)
    probs: FloatArray = (
        eps[..., None] * allowed / n_allowed + (1.0 - eps[..., None]) * is_best / n_best
    )
    return probs


def sample_categorical(probs: ArrayLike, rng: np.random.Generator) -> IntArray:
    """Draw one action per row by inverse CDF with a single uniform number per row.

    Args:
        probs: shape ``(..., A)``, rows summing to 1.
        rng: the generator to draw from.

    Returns:
        Actions, shape ``(...)``.
    """
    p = np.asarray(probs, dtype=np.float64)
    cdf = np.cumsum(p, axis=-1)
    u = rng.random(p.shape[:-1])
    # Scale u by the row total so rounding in the cumulative sum never lets u exceed the last
    # entry; zero-probability actions have empty CDF intervals and are never chosen.
    u = u * cdf[..., -1]
    actions: IntArray = np.sum(cdf <= u[..., None], axis=-1).astype(np.intp)
    clipped: IntArray = np.minimum(actions, p.shape[-1] - 1)
    return clipped


def sample_softmax(
    q_values: ArrayLike, beta: ArrayLike, rng: np.random.Generator, mask: ArrayLike | None = None
) -> IntArray:
    """Sample from :func:`softmax_probabilities`."""
    return sample_categorical(softmax_probabilities(q_values, beta, mask), rng)


def sample_epsilon_greedy(
    q_values: ArrayLike, epsilon: ArrayLike, rng: np.random.Generator, mask: ArrayLike | None = None
) -> IntArray:
    """Sample from :func:`epsilon_greedy_probabilities`."""
    return sample_categorical(epsilon_greedy_probabilities(q_values, epsilon, mask), rng)


def greedy_random_tiebreak(
    q_values: ArrayLike, rng: np.random.Generator, mask: ArrayLike | None = None
) -> IntArray:
    """Arg-max over the allowed actions, breaking ties uniformly at random.

    >>> rng = np.random.default_rng(0)
    >>> int(greedy_random_tiebreak([0.0, 3.0, 1.0], rng))
    1
    """
    return sample_epsilon_greedy(q_values, 0.0, rng, mask)
