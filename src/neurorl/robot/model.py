r"""From transition counts to an MDP: probabilities, the deterministic world, entropy (Eq. 5).

Massi et al. (2022), section 3.1.2. The robot executes random actions and counts
:math:`C(s, a, s')`; the transition model is

.. math:: p(s' \mid s, a) = \frac{C(s, a, s')}{\sum_x C(s, a, x)},

defined where :math:`\sum_x C(s, a, x) > 0`; the other pairs are *forbidden* (excluded from the
allowed actions, so a softmax gives them probability 0). The deterministic world keeps the most
probable successor, :math:`s^* = \arg\max_x p(x \mid s, a)`, with probability 1. The uncertainty
of a state is the largest outcome entropy over its allowed actions (Eq. 5):

.. math:: H_{env}(s) = \max_{a \in \mathcal{A}(s)} -\sum_{s'} p(s' \mid s, a) \log_2 p(s' \mid s, a).

All functions are pure and accept any leading shape ``(S, A, S)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

TieRule = Literal["first", "second"]
"""How :func:`deterministic_transition` breaks a tie between equally likely successors.

``"first"``: the lowest tied id (``numpy.argmax``). ``"second"``: the second tied id in
increasing order, the reference code's rule (``np.where(T == max)[0][1]``); with the two-way ties
of the circular maze it is the larger id.
"""


def _as_counts(counts: ArrayLike) -> FloatArray:
    c = np.asarray(counts, dtype=np.float64)
    if c.ndim != 3 or c.shape[0] != c.shape[2]:
        raise ValueError(f"counts must have shape (S, A, S), got {c.shape}")
    if not np.all(np.isfinite(c)):
        s, a, s2 = np.argwhere(~np.isfinite(c))[0]
        raise ValueError(f"count ({s}, {a} -> {s2}) is not finite")
    if np.any(c < 0):
        s, a, s2 = np.argwhere(c < 0)[0]
        raise ValueError(f"count ({s}, {a} -> {s2}) = {c[s, a, s2]:g} is negative")
    return c


def allowed_actions_from_counts(counts: ArrayLike) -> BoolArray:
    """``(S, A)`` mask of the pairs with at least one observed transition."""
    allowed: BoolArray = _as_counts(counts).sum(axis=-1) > 0
    return allowed


def forbidden_pairs(allowed_actions: ArrayLike) -> list[tuple[int, int]]:
    """The ``(s, a)`` pairs a mask forbids, in increasing order."""
    mask = np.asarray(allowed_actions, dtype=bool)
    return [(int(s), int(a)) for s, a in np.argwhere(~mask)]


def transition_from_counts(counts: ArrayLike) -> FloatArray:
    """Maximum-likelihood ``p(s'|s,a) = C(s,a,s') / sum_x C(s,a,x)``; rows without data are 0."""
    c = _as_counts(counts)
    totals = c.sum(axis=-1, keepdims=True)
    transition: FloatArray = np.divide(c, totals, out=np.zeros_like(c), where=totals > 0)
    return transition


def crop_counts(counts: ArrayLike, n_states: int) -> FloatArray:
    """Keep states ``0..n_states-1`` and the counts between them (``C[:n, :, :n]``).

    The circular maze keeps 36 of the 45 states found by the robot (Massi 2022 spec 3.1): the
    counts towards the dropped states are discarded, not redistributed.
    """
    c = _as_counts(counts)
    if not 0 < n_states <= c.shape[0]:
        raise ValueError(f"cannot crop {c.shape[0]} states to {n_states}")
    return c[:n_states, :, :n_states].copy()


def most_likely_successor(
    transition: ArrayLike, *, tie_rule: TieRule = "first", tolerance: float = 0.0
) -> NDArray[np.int64]:
    """``(S, A)`` arg-max successor per pair (-1 where the row is all zero).

    Args:
        transition: ``(S, A, S)`` probabilities or counts (the arg-max is the same).
        tie_rule: see :data:`TieRule`.
        tolerance: values within ``tolerance`` of the row maximum count as tied (0: exact,
            which is right for probabilities computed from integer counts).
    """
    t = np.asarray(transition, dtype=np.float64)
    if tie_rule not in ("first", "second"):
        raise ValueError(f"tie_rule must be 'first' or 'second', got {tie_rule!r}")
    row_max = t.max(axis=-1, keepdims=True)
    tied = (t >= row_max - tolerance) & (row_max > 0)
    first = np.argmax(tied, axis=-1)
    successor: NDArray[np.int64] = first.astype(np.int64)
    if tie_rule == "second":
        # drop the first tied index and look for the next one; keep the first when alone
        later = tied.copy()
        np.put_along_axis(later, first[..., None], False, axis=-1)
        has_second = later.any(axis=-1)
        successor = np.where(has_second, np.argmax(later, axis=-1), first).astype(np.int64)
    successor[row_max[..., 0] <= 0] = -1
    return successor


def deterministic_transition(
    transition: ArrayLike, *, tie_rule: TieRule = "first", tolerance: float = 0.0
) -> FloatArray:
    """The deterministic world: ``p(s*|s,a) = 1`` for the most likely ``s*``, 0 elsewhere.

    Rows without data stay all zero (forbidden pairs). With ``tie_rule="second"`` and the
    circular maze's counts this reproduces ``transitions_deterministic.txt`` exactly.
    """
    t = np.asarray(transition, dtype=np.float64)
    successor = most_likely_successor(t, tie_rule=tie_rule, tolerance=tolerance)
    deterministic = np.zeros_like(t)
    rows = successor >= 0
    s_idx, a_idx = np.nonzero(rows)
    deterministic[s_idx, a_idx, successor[rows]] = 1.0
    return deterministic


def tied_pairs(transition: ArrayLike, tolerance: float = 0.0) -> list[tuple[int, int]]:
    """The ``(s, a)`` pairs whose maximum successor probability is shared by several states."""
    t = np.asarray(transition, dtype=np.float64)
    row_max = t.max(axis=-1, keepdims=True)
    n_tied = ((t >= row_max - tolerance) & (row_max > 0)).sum(axis=-1)
    return [(int(s), int(a)) for s, a in np.argwhere(n_tied > 1)]


def outcome_entropy(transition: ArrayLike) -> FloatArray:
    r"""``(S, A)`` entropy in bits of each outcome distribution, :math:`-\sum p \log_2 p` (0 log 0 = 0)."""
    p = np.asarray(transition, dtype=np.float64)
    terms = np.zeros_like(p)
    positive = p > 0
    terms[positive] = -p[positive] * np.log2(p[positive])
    entropy: FloatArray = terms.sum(axis=-1)
    # -0.0 and round-off below 0 for one-hot rows
    return np.maximum(entropy, 0.0)


def state_entropy(transition: ArrayLike, allowed_actions: ArrayLike | None = None) -> FloatArray:
    r"""Eq. 5: :math:`H_{env}(s) = \max_{a \in \mathcal{A}(s)} H(p(\cdot \mid s, a))`, in bits.

    Args:
        transition: ``(S, A, S)`` probabilities.
        allowed_actions: ``(S, A)`` mask of :math:`\mathcal{A}(s)`; default: the pairs whose row
            is not all zero. A state with no allowed action gets 0.
    """
    p = np.asarray(transition, dtype=np.float64)
    mask = p.sum(axis=-1) > 0 if allowed_actions is None else np.asarray(allowed_actions, bool)
    per_pair = np.where(mask, outcome_entropy(p), 0.0)
    entropy: FloatArray = per_pair.max(axis=-1)
    return entropy
