r"""Arbitration between experts: entropy, low-pass filters and the Entropy-and-Cost criterion.

Massi et al. (2022) §4.1.3, after Dromnelle et al. (2020b). For each expert :math:`E` in the
current state :math:`s` a meta-controller keeps a low-pass filtered action distribution
:math:`f_E(s)` and a filtered planning cost :math:`C_E(s)`; it turns them into an *expertise*
:math:`EX_E` and gives control to one expert.

- Eq. 12: :math:`H_E = -\sum_a f_E(a) \log_2 f_E(a)` (bits; a zero probability counts as
  ``1e-7``), normalised :math:`\hat H_E = H_E / \log_2 |A|`.
- Eq. 13, printed: :math:`EX_E = -(H_E + \kappa C_E)`. The paper gives no :math:`\kappa` and
  mixes bits and seconds; its text says :math:`\kappa` weighs the cost more when the MF entropy is
  low. The reference code (and Dromnelle's) computes
  :math:`EX_E = -(\hat H_E + e^{-\kappa H_{MF}} \hat C_E)` with
  :math:`\hat C_E = C_E / \max_{E'} C_{E'}` and the raw MF entropy :math:`H_{MF}` in bits: when MF
  is certain the cost counts fully (the cheap expert wins), when MF is uncertain the lower-entropy
  expert wins. That form is the default (``formula="reference"``); ``"literal_eq13"`` is the
  printed one.
- Selection: the paper draws the winner from :math:`\mathrm{softmax}(\beta_{MC} EX)`; the
  reference code takes the arg-max with random tie-break.

Everything here is a pure function of its arguments (the random generator excepted).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neurorl.rules.selection import (
    greedy_random_tiebreak,
    sample_categorical,
    softmax_probabilities,
)

FloatArray = NDArray[np.float64]

ENTROPY_FLOOR = 1e-7
"""Probability substituted for 0 in Eq. 12 (reference code), so that log2 is finite."""
COST_FLOOR = 1e-12
"""Floor of the cost normaliser max_E C_E (reference code), so that C_hat is defined at 0 cost."""

ExpertiseFormula = Literal["reference", "literal_eq13"]
Selection = Literal["softmax", "argmax"]


def low_pass(previous: ArrayLike, new: ArrayLike, weight: float) -> FloatArray:
    r"""First-order low-pass filter: :math:`f \leftarrow (1-\lambda) f + \lambda x`.

    Args:
        previous: the filtered value so far.
        new: the new sample.
        weight: :math:`\lambda \in [0, 1]`, the weight of the new sample (paper: "time constant
            0.67"; reference code: 0.6).

    >>> low_pass(0.0, 1.0, 0.6).item()
    0.6
    """
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"the filter weight must lie in [0, 1], got {weight}")
    out: FloatArray = (1.0 - weight) * np.asarray(previous, dtype=np.float64) + weight * np.asarray(
        new, dtype=np.float64
    )
    return out


def entropy_bits(probabilities: ArrayLike) -> FloatArray:
    r"""Shannon entropy in bits of distributions on the last axis (Eq. 12).

    The rows are renormalised to sum 1 first (a filtered distribution may drift by rounding),
    and a zero probability is replaced by :data:`ENTROPY_FLOOR` as in the reference code.

    >>> round(float(entropy_bits([0.5, 0.5])), 6)
    1.0
    """
    p = np.asarray(probabilities, dtype=np.float64)
    if np.any(p < 0) or not np.all(np.isfinite(p)):
        raise ValueError("probabilities must be finite and >= 0")
    total = p.sum(axis=-1, keepdims=True)
    if np.any(total <= 0):
        raise ValueError("a probability row sums to 0")
    p = p / total
    p = np.where(p == 0.0, ENTROPY_FLOOR, p)
    h: FloatArray = -np.sum(p * np.log2(p), axis=-1)
    return h


def normalised_entropy(probabilities: ArrayLike) -> FloatArray:
    r""":math:`\hat H = H / \log_2 |A|` in [0, 1] (up to the floor of Eq. 12)."""
    p = np.asarray(probabilities, dtype=np.float64)
    if p.shape[-1] < 2:
        raise ValueError("normalised entropy needs at least 2 actions")
    h: FloatArray = entropy_bits(p) / np.log2(p.shape[-1])
    return h


def entropy_and_cost_expertise(
    entropies: ArrayLike,
    costs: ArrayLike,
    n_actions: int,
    mf_entropy: float,
    kappa: float = 1.0,
    formula: ExpertiseFormula = "reference",
) -> FloatArray:
    r"""Expertise of each expert under the Entropy-and-Cost criterion (Eq. 13).

    Args:
        entropies: :math:`H_E` in bits, shape ``(E,)``.
        costs: filtered costs :math:`C_E \ge 0`, shape ``(E,)``.
        n_actions: :math:`|A|`, for :math:`\hat H = H/\log_2|A|`.
        mf_entropy: :math:`H_{MF}` in bits (the MF expert's raw entropy; with no MF expert,
            Dromnelle's code uses the experts' mean entropy).
        kappa: :math:`\kappa` (reference: 1.0).
        formula: ``"reference"``: :math:`EX = -(\hat H + e^{-\kappa H_{MF}} \hat C)`, with
            :math:`\hat C = C / \max(\max_E C_E, 10^{-12})`; ``"literal_eq13"``:
            :math:`EX = -(H + \kappa C)` as printed (bits plus raw cost units).

    Returns:
        :math:`EX_E`, shape ``(E,)``; higher is better.

    >>> entropy_and_cost_expertise([0.0, 3.0], [10.0, 1.0], 8, mf_entropy=3.0).round(4).tolist()
    [-0.0498, -1.005]
    """
    h = np.asarray(entropies, dtype=np.float64)
    c = np.asarray(costs, dtype=np.float64)
    if h.shape != c.shape or h.ndim != 1:
        raise ValueError(f"entropies {h.shape} and costs {c.shape} must be 1-D of equal length")
    if np.any(c < 0):
        raise ValueError(f"costs must be >= 0, got {c.tolist()}")
    if n_actions < 2:
        raise ValueError(f"n_actions must be >= 2, got {n_actions}")
    if formula == "literal_eq13":
        literal: FloatArray = -(h + kappa * c)
        return literal
    if formula != "reference":
        raise ValueError(
            f"unknown expertise formula {formula!r}; use 'reference' or 'literal_eq13'"
        )
    h_hat = h / np.log2(n_actions)
    c_hat = c / max(float(c.max()), COST_FLOOR)
    expertise: FloatArray = -(h_hat + np.exp(-kappa * mf_entropy) * c_hat)
    return expertise


def entropy_only_expertise(entropies: ArrayLike, n_actions: int) -> FloatArray:
    r"""Expertise without cost (Viejo, Khamassi et al. 2015 style): :math:`EX = -\hat H`."""
    h = np.asarray(entropies, dtype=np.float64)
    expertise: FloatArray = -h / np.log2(n_actions)
    return expertise


def select_expert(
    expertise: ArrayLike,
    rng: np.random.Generator,
    selection: Selection = "softmax",
    beta: float = 50.0,
) -> int:
    r"""Pick the winning expert.

    Args:
        expertise: :math:`EX_E`, shape ``(E,)``.
        rng: the generator (one uniform draw either way).
        selection: ``"softmax"``: draw from :math:`\mathrm{softmax}(\beta EX)` (paper);
            ``"argmax"``: the best, ties at random (reference code).
        beta: :math:`\beta_{MC}` (Table 3: 50), used by ``"softmax"``.
    """
    ex = np.asarray(expertise, dtype=np.float64)
    if selection == "softmax":
        return int(sample_categorical(softmax_probabilities(ex, beta), rng))
    if selection == "argmax":
        return int(greedy_random_tiebreak(ex, rng))
    raise ValueError(f"unknown selection {selection!r}; use 'softmax' or 'argmax'")


def activation_decay(replay_constant: float, epsilon: float) -> float:
    r"""Decay of the replay activations, Eq. 11: :math:`\tau = (\epsilon_{MF}/RB)^{1/RB}`.

    >>> round(activation_decay(100, 0.1), 6)
    0.933254
    """
    if replay_constant <= 0 or epsilon <= 0:
        raise ValueError(f"RB and epsilon must be > 0, got RB={replay_constant}, eps={epsilon}")
    return float((epsilon / replay_constant) ** (1.0 / replay_constant))
