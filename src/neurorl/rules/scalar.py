r"""The scalar forms of the tabular rules: one definition each, for Python and numba alike.

Every agent of the library applies these functions and no other copy of them: the readable
replay layer (:mod:`neurorl.replay`), the generic agents (:mod:`neurorl.agents`), the experts of
experiment 3 (:mod:`neurorl.agents.experts`) and the compiled trial loop of experiments 1 and 2
(:mod:`neurorl.replay.compiled`). Each is registered with ``numba.extending.register_jitable``:
called from Python it is the plain function below, called from a ``numba.njit`` function it is
compiled into it (inlined at numba's IR level, so the compiled kernels pay nothing for the
indirection).
Without numba they are plain Python everywhere.

The batch forms in :mod:`neurorl.rules.td`, :mod:`neurorl.rules.selection` and
:mod:`neurorl.rules.planning` (numpy, leading batch axes, many agents at once) compute the same
quantities; ``tests/rules/test_scalar_rules.py`` checks each batch form against its scalar form.

Random draws: the samplers take the uniform number ``u`` (one ``rng.random()``) and the shuffle
draws only ``rng.random()``, so that a ``numpy.random.Generator`` gives the same numbers in
Python and in numba, and a given seed gives the same choices on every code path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

F = TypeVar("F", bound=Callable[..., Any])

try:  # numba is optional: without it the rules are plain Python functions.
    from numba.extending import register_jitable as _register_jitable  # type: ignore[import-not-found,unused-ignore]

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    HAVE_NUMBA = False


def jitable(function: F) -> F:
    """Make ``function`` callable from interpreted and from numba-compiled code alike."""
    if HAVE_NUMBA:
        # Inlined at numba's IR level: a call between two compiled functions is not inlined by
        # LLVM (each is its own library), and these run in the innermost loops of the kernels.
        registered: F = _register_jitable(inline="always")(function)
        return registered
    return function


@jitable
def q_learning_increment(
    q_sa: float, reward: float, gamma: float, v_next: float, terminal: bool, alpha: float
) -> float:
    r"""The change of :math:`Q(s,a)` by Q-learning (Watkins 1989; Massi et al. 2022, Eq. 1).

    .. math::
        \Delta Q(s,a) = \alpha\,[\,r + \gamma \max_{a'} Q(s',a') - Q(s,a)\,],
        \qquad Q(s,a) \leftarrow Q(s,a) + \Delta Q(s,a)

    Args:
        q_sa: :math:`Q(s,a)` before the update.
        reward: :math:`r`.
        gamma: :math:`\gamma`.
        v_next: :math:`\max_{a'} Q(s',a')` (the caller's max: over the allowed actions in the
            replay layer, over every action in the reference codes).
        terminal: no bootstrap (the target is :math:`r`).
        alpha: :math:`\alpha`.

    Returns:
        :math:`\Delta Q(s,a)`; add it to :math:`Q(s,a)`.

    >>> q_learning_increment(0.0, 1.0, 0.9, 2.0, False, 0.5)  # 0.5 * (1 + 0.9 * 2 - 0)
    1.4
    >>> q_learning_increment(1.0, 0.0, 0.9, 2.0, True, 0.5)  # terminal: 0.5 * (0 - 1)
    -0.5
    """
    target = reward if terminal else reward + gamma * v_next
    return alpha * (target - q_sa)


@jitable
def backup_term(probability: float, reward: float, gamma: float, v_next: float) -> float:
    r"""One successor's share of the model-based backup (Massi et al. 2022, Eq. 4).

    .. math::
        Q(s,a) \leftarrow \sum_{s'} \hat T(s,a,s')\,[\hat R(s,a,s') + \gamma \max_k Q(s',k)]

    The backup is the sum of this term over the successors :math:`s'` of :math:`(s,a)`, each
    caller iterating over its own model layout (a dense ``(S, A, S)`` array in the compiled
    kernel, a sparse successor list in :class:`~neurorl.models.WorldModel`). The sum is
    :math:`\hat R(s,a) + \gamma \sum_{s'} \hat T V(s')` in exact arithmetic; it is written per
    successor so that a per-transition reward model needs no second form.

    >>> 0.5 * (1.0 + 0.9 * 2.0) == backup_term(0.5, 1.0, 0.9, 2.0)
    True
    """
    return probability * (reward + gamma * v_next)


@jitable
def inverse_cdf_index(cumulative: NDArray[np.float64], u: float) -> int:
    r"""The first index whose cumulative weight exceeds :math:`u \cdot` (total weight).

    ``cumulative`` holds running sums of non-negative weights (not necessarily normalised);
    ``u`` is one uniform draw in :math:`[0, 1)`. Indices of zero weight have empty intervals and
    are never returned. The batch form is :func:`neurorl.rules.sample_categorical`.

    >>> inverse_cdf_index(np.array([0.25, 0.25, 1.0]), 0.3)
    2
    """
    threshold = u * cumulative[-1]
    for k in range(cumulative.shape[0]):
        if threshold < cumulative[k]:
            return k
    return int(cumulative.shape[0] - 1)


@jitable
def softmax_sample(
    q_row: Sequence[float] | NDArray[np.float64],
    allowed_row: Sequence[bool] | NDArray[np.bool_],
    beta: float,
    u: float,
) -> int:
    r"""Draw an action from the softmax of Eq. 2 with one uniform number ``u``.

    .. math:: P(a \mid s) = \frac{\exp(\beta Q(s,a))}{\sum_{b \in A(s)} \exp(\beta Q(s,b))}

    over the allowed actions, by inverse CDF on the unnormalised weights
    :math:`\exp(\beta Q(s,a) - \max_b \beta Q(s,b))` (the maximum is subtracted so that nothing
    overflows; the draw is that of the Massi et al. 2022 reference codes). The batch form is
    :func:`neurorl.rules.sample_softmax`.

    Args:
        q_row: :math:`Q(s,\cdot)`, length ``A``.
        allowed_row: the allowed actions, length ``A`` (at least one ``True``).
        beta: inverse temperature (``>= 0``).
        u: one uniform draw in :math:`[0, 1)`.

    Returns:
        The action.

    >>> softmax_sample(np.array([0.0, 0.0, 5.0]), np.array([True, True, False]), 1.0, 0.6)
    1
    """
    n_actions = len(q_row)
    top = -np.inf
    for a in range(n_actions):
        if allowed_row[a] and beta * q_row[a] > top:
            top = beta * q_row[a]
    weights = np.zeros(n_actions)
    total = 0.0
    for a in range(n_actions):
        if allowed_row[a]:
            weights[a] = np.exp(beta * q_row[a] - top)
            total += weights[a]
    threshold = u * total
    cumulative = 0.0
    last = 0
    for a in range(n_actions):
        if allowed_row[a]:
            cumulative += weights[a]
            last = a
            if threshold < cumulative:
                return a
    return last


@jitable
def shuffle_in_place(order: NDArray[np.int64], length: int, rng: np.random.Generator) -> None:
    r"""Fisher-Yates shuffle of ``order[:length]`` with one ``rng.random()`` per position.

    Position :math:`i = n-1, \dots, 1` swaps with :math:`j = \lfloor u (i+1) \rfloor`, a uniform
    index in :math:`0..i` (Durstenfeld 1964; Knuth, TAOCP vol. 2, Algorithm P), so every
    permutation has probability :math:`1/n!`. ``min(j, i)`` only documents the bound: a double
    ``u < 1`` times ``i + 1 < 2^{53}`` never rounds up to ``i + 1``.

    >>> order = np.arange(4)
    >>> shuffle_in_place(order, 4, np.random.default_rng(0))
    >>> sorted(order.tolist())
    [0, 1, 2, 3]
    """
    for i in range(length - 1, 0, -1):
        j = min(int(rng.random() * (i + 1)), i)
        order[i], order[j] = order[j], order[i]
