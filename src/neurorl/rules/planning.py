r"""Pure planning rules: the Eq. 4 backup, value iteration, policy evaluation, sweeping priorities.

Sources: Sutton & Barto (2018) ch. 4 and §8.4; Massi et al. (2022), Eqs. 4, 7-8; Moore & Atkeson
(1993); Peng & Williams (1993).

Conventions: ``transition`` has shape ``(S, A, S')``; ``reward`` is ``(S, A)`` (expected
immediate reward) or ``(S, A, S')`` (per transition, reduced to
:math:`\sum_{s'}T(s,a,s')R(s,a,s')`); ``allowed`` ``(S, A)`` restricts the max of
:math:`V(s) = \max_{a\in A(s)}Q(s,a)`; ``terminal`` ``(S,)`` states have value 0. Inputs are never
modified.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _as_model(transition: ArrayLike, reward: ArrayLike) -> tuple[FloatArray, FloatArray]:
    p = np.asarray(transition, dtype=np.float64)
    if p.ndim != 3 or p.shape[0] != p.shape[2]:
        raise ValueError(f"transition must have shape (S, A, S), got {p.shape}")
    r = np.asarray(reward, dtype=np.float64)
    if r.shape == p.shape:
        r = np.einsum("sat,sat->sa", p, r)
    elif r.shape != p.shape[:2]:
        raise ValueError(f"reward must have shape {p.shape[:2]} or {p.shape}, got {r.shape}")
    return p, r


def state_values(
    q: ArrayLike, allowed: ArrayLike | None = None, terminal: ArrayLike | None = None
) -> FloatArray:
    r""":math:`V(s) = \max_{a \in A(s)} Q(s,a)`, 0 for terminal states. ``q``: ``(..., S, A)``."""
    q_arr = np.asarray(q, dtype=np.float64)
    masked = q_arr if allowed is None else np.where(np.asarray(allowed, bool), q_arr, -np.inf)
    v: FloatArray = masked.max(axis=-1)
    if terminal is not None:
        v = np.where(np.asarray(terminal, dtype=bool), 0.0, v)
    return v


def q_value_backup(
    transition_sa: ArrayLike, reward_sa: ArrayLike, gamma: float, v: ArrayLike
) -> FloatArray:
    r"""Eq. 4 of Massi et al. (2022) for one or many pairs.

    .. math:: Q(s,a) \leftarrow R(s,a) + \gamma \sum_{s'} T(s,a,s') \max_k Q(s',k)

    Args:
        transition_sa: :math:`T(s,a,\cdot)`, shape ``(..., S)``.
        reward_sa: :math:`R(s,a)`, shape ``(...)``.
        gamma: discount.
        v: :math:`\max_k Q(s',k)`, shape ``(S,)``.

    >>> float(q_value_backup([0.5, 0.5], 1.0, 0.9, [2.0, 4.0]))
    3.7
    """
    backup: FloatArray = np.asarray(reward_sa, dtype=np.float64) + gamma * (
        np.asarray(transition_sa, dtype=np.float64) @ np.asarray(v, dtype=np.float64)
    )
    return backup


def _iterate_to_fixed_point(
    sweep: Callable[[FloatArray], FloatArray],
    q: FloatArray,
    tol: float,
    max_iterations: int,
    name: str,
) -> tuple[FloatArray, int]:
    """Apply ``sweep`` until the max-norm change of one sweep is below ``tol``.

    Returns ``(q, n_sweeps)``; raises ``ValueError`` naming ``name`` after ``max_iterations``.
    """
    for iteration in range(1, max_iterations + 1):
        q_next = sweep(q)
        change = float(np.max(np.abs(q_next - q))) if q.size else 0.0
        q = q_next
        if change < tol:
            return q, iteration
    raise ValueError(f"{name} did not converge to tol={tol} in {max_iterations} sweeps")


def value_iteration(
    transition: ArrayLike,
    reward: ArrayLike,
    gamma: float,
    tol: float = 1e-12,
    max_iterations: int = 1_000_000,
    allowed: ArrayLike | None = None,
    terminal: ArrayLike | None = None,
    q0: ArrayLike | None = None,
) -> tuple[FloatArray, int]:
    r"""Synchronous value iteration on Q (Sutton & Barto 2018 §4.4).

    :math:`Q_{k+1}(s,a) = R(s,a) + \gamma\sum_{s'}T(s,a,s')\max_{a'}Q_k(s',a')`, from ``q0``
    (default 0), until :math:`\max|Q_{k+1}-Q_k| <` ``tol``.

    Returns:
        ``(q, n_iterations)``: the ``(S, A)`` fixed point (disallowed actions keep their backup
        but never enter the max) and the number of sweeps.

    Raises:
        ValueError: bad shapes, ``tol <= 0``, or no convergence within ``max_iterations``.

    >>> q, n = value_iteration(np.ones((1, 1, 1)), np.ones((1, 1)), gamma=0.5, tol=1e-10)
    >>> round(float(q[0, 0]), 8)  # 1 / (1 - 0.5)
    2.0
    """
    p, r = _as_model(transition, reward)
    if not tol > 0:
        raise ValueError(f"value_iteration: tol must be > 0, got {tol}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"value_iteration: gamma must lie in [0, 1], got {gamma}")
    q = np.zeros(r.shape) if q0 is None else np.array(q0, dtype=np.float64)
    return _iterate_to_fixed_point(
        lambda q_k: r + gamma * (p @ state_values(q_k, allowed, terminal)),
        q,
        tol,
        max_iterations,
        "value_iteration",
    )


def policy_evaluation(
    transition: ArrayLike,
    reward: ArrayLike,
    gamma: float,
    policy: ArrayLike,
    tol: float = 1e-12,
    max_iterations: int = 1_000_000,
    terminal: ArrayLike | None = None,
) -> tuple[FloatArray, int]:
    r"""Iterative policy evaluation of :math:`Q^\pi` (Sutton & Barto 2018 §4.1).

    :math:`Q_{k+1}(s,a) = R(s,a) + \gamma\sum_{s'}T(s,a,s')\sum_{a'}\pi(a'|s')Q_k(s',a')`.

    Args:
        transition: ``(S, A, S)``.
        reward: ``(S, A)`` or ``(S, A, S)``.
        gamma: discount.
        policy: ``(S, A)`` action probabilities, rows summing to 1.
        tol: stop when the max-norm change of a sweep is below ``tol`` (> 0).
        max_iterations: raise ``ValueError`` beyond this many sweeps.
        terminal: ``(S,)`` states of value 0.

    Returns:
        ``(q, n_iterations)``.
    """
    p, r = _as_model(transition, reward)
    pi = np.asarray(policy, dtype=np.float64)
    if pi.shape != r.shape or not np.allclose(pi.sum(axis=1), 1.0):
        raise ValueError(f"policy must have shape {r.shape} with rows summing to 1")
    if not tol > 0:
        raise ValueError(f"policy_evaluation: tol must be > 0, got {tol}")
    done = np.zeros(r.shape[0], bool) if terminal is None else np.asarray(terminal, bool)
    return _iterate_to_fixed_point(
        lambda q_k: r + gamma * (p @ np.where(done, 0.0, (pi * q_k).sum(axis=1))),
        np.zeros(r.shape),
        tol,
        max_iterations,
        "policy_evaluation",
    )


def bellman_residual(
    q: ArrayLike,
    transition: ArrayLike,
    reward: ArrayLike,
    gamma: float,
    allowed: ArrayLike | None = None,
    terminal: ArrayLike | None = None,
) -> FloatArray:
    r"""Eq. 8: :math:`\delta_{s,a} = \sum_{s'}T(s,a,s')[R_{s,a} + \gamma V(s')] - Q(s,a)`."""
    p, r = _as_model(transition, reward)
    q_arr = np.asarray(q, dtype=np.float64)
    residual: FloatArray = r + gamma * (p @ state_values(q_arr, allowed, terminal)) - q_arr
    return residual


def prioritized_sweeping_priority(backup_value: float, q_value: float) -> float:
    r"""Peng & Williams (1993) priority of a pair: :math:`|\mathrm{backup}(s,a) - Q(s,a)|`.

    The paper's predecessor priority, "the corresponding absolute prediction error" (§2.1).

    >>> prioritized_sweeping_priority(0.5, 0.2)
    0.3
    """
    return abs(backup_value - q_value)


def arrival_priority(popped_priority: float, transition_probability: float) -> float:
    r"""Moore & Atkeson (1993) predecessor priority :math:`p \cdot \hat T(s'',a'',s)`."""
    return popped_priority * transition_probability


def sample_weighted_priority(
    transition_probability: float, reward: float, gamma: float, v_next: float, q_value: float
) -> float:
    r"""E1 reference priority :math:`\hat T(s''\to s)\,|\hat R(s'',a'') + \gamma V(s) - Q(s'',a'')|`."""
    return transition_probability * abs(reward + gamma * v_next - q_value)
