r"""Temporal-difference errors for tabular value functions.

Naming follows rlax: ``*_tm1`` is the quantity at time t-1 (the state being updated), ``*_t``
the quantity at time t (the successor). ``discount_t`` is ``gamma`` times ``(1 - terminal)``, so
that a terminal successor contributes no bootstrap value.

All functions broadcast over leading batch axes: ``v_tm1`` of shape ``(B,)`` with ``r_t`` of shape
``(B,)`` gives ``(B,)`` errors, one per agent. Sources: Sutton & Barto (2018) ch. 6; lecture
``000_816b2510585d3e64.txt`` ("Different Temporal-Difference (TD) methods").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def td0_error(
    v_tm1: ArrayLike, r_t: ArrayLike, discount_t: ArrayLike, v_t: ArrayLike
) -> FloatArray:
    r"""TD(0) reward-prediction error of a state value.

    .. math:: \delta_{t+1} = r_{t+1} + \gamma V(s_{t+1}) - V(s_t)

    Args:
        v_tm1: ``V(s_t)``, shape ``(...)``.
        r_t: reward ``r_{t+1}``, shape ``(...)``.
        discount_t: ``gamma`` (0 at a terminal successor), shape ``(...)``.
        v_t: ``V(s_{t+1})``, shape ``(...)``.

    Returns:
        The error ``delta``, shape ``(...)``.

    Example (the lecture's first rewarded step, alpha = gamma = 0.9):

    >>> float(td0_error(0.0, 1.0, 0.0, 0.0))
    1.0
    """
    delta: FloatArray = (
        np.asarray(r_t, dtype=np.float64)
        + np.asarray(discount_t, dtype=np.float64) * np.asarray(v_t, dtype=np.float64)
        - np.asarray(v_tm1, dtype=np.float64)
    )
    return delta


def td0_update(
    v_tm1: ArrayLike, r_t: ArrayLike, discount_t: ArrayLike, v_t: ArrayLike, alpha: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    r"""TD(0) update ``V(s_t) <- V(s_t) + alpha * delta``; returns ``(new_v_tm1, delta)``.

    >>> v, delta = td0_update(0.0, 0.0, 0.9, 0.9, alpha=0.9)  # lecture: 0.81, then 0.729
    >>> round(float(delta), 12), round(float(v), 12)
    (0.81, 0.729)
    """
    delta = td0_error(v_tm1, r_t, discount_t, v_t)
    return np.asarray(v_tm1, dtype=np.float64) + np.asarray(alpha) * delta, delta


def actor_critic_td(
    v_tm1: ArrayLike, r_t: ArrayLike, discount_t: ArrayLike, v_t: ArrayLike
) -> FloatArray:
    r"""The critic's TD error, which also trains the actor (Barto, Sutton & Anderson 1983).

    .. math:: \delta = r + \gamma V(s') - V(s)

    The error is state dependent and independent of the action (lecture 000, "ACTOR-CRITIC").
    Use :func:`apply_actor_critic` to apply it to both the critic and the actor preferences.
    """
    return td0_error(v_tm1, r_t, discount_t, v_t)


def apply_actor_critic(
    values: NDArray[np.float64],
    preferences: NDArray[np.float64],
    state: NDArray[np.intp],
    action: NDArray[np.intp],
    delta: ArrayLike,
    alpha_critic: ArrayLike,
    alpha_actor: ArrayLike,
) -> tuple[FloatArray, FloatArray]:
    r"""Apply the critic's error to ``V`` and to the actor's preferences ``p``.

    .. math::
        V(s) \leftarrow V(s) + \alpha_c \delta, \qquad p(s, a) \leftarrow p(s, a) + \alpha_a \delta

    Args:
        values: ``V``, shape ``(B, S)``.
        preferences: actor preferences ``p``, shape ``(B, S, A)``; the policy is a softmax of them.
        state: ``s``, shape ``(B,)``.
        action: ``a``, shape ``(B,)``.
        delta: critic error, shape ``(B,)``.
        alpha_critic: critic learning rate.
        alpha_actor: actor learning rate.

    Returns:
        New ``(values, preferences)`` arrays (inputs are not mutated).
    """
    batch = np.arange(values.shape[0])
    new_values = values.copy()
    new_preferences = preferences.copy()
    d = np.broadcast_to(np.asarray(delta, dtype=np.float64), batch.shape)
    new_values[batch, state] += np.asarray(alpha_critic) * d
    new_preferences[batch, state, action] += np.asarray(alpha_actor) * d
    return new_values, new_preferences


def sarsa_td(
    q_tm1: ArrayLike,
    a_tm1: ArrayLike,
    r_t: ArrayLike,
    discount_t: ArrayLike,
    q_t: ArrayLike,
    a_t: ArrayLike,
) -> FloatArray:
    r"""SARSA error (Rummery & Niranjan 1994): on-policy, bootstraps on the next chosen action.

    .. math:: \delta = r + \gamma Q(s', a') - Q(s, a)

    Args:
        q_tm1: ``Q(s, .)``, shape ``(..., A)``.
        a_tm1: ``a``, shape ``(...)``.
        r_t: reward, shape ``(...)``.
        discount_t: ``gamma`` (0 when ``s'`` is terminal), shape ``(...)``.
        q_t: ``Q(s', .)``, shape ``(..., A)``.
        a_t: ``a'``, shape ``(...)``.

    Returns:
        ``delta``, shape ``(...)``.

    >>> float(sarsa_td([0.0, 0.5], 1, 0.0, 0.9, [1.0, 2.0], 0))
    0.4
    """
    q_sa = _take(q_tm1, a_tm1)
    q_next = _take(q_t, a_t)
    delta: FloatArray = np.asarray(r_t, dtype=np.float64) + np.asarray(discount_t) * q_next - q_sa
    return delta


def q_learning_td(
    q_tm1: ArrayLike, a_tm1: ArrayLike, r_t: ArrayLike, discount_t: ArrayLike, q_t: ArrayLike
) -> FloatArray:
    r"""Q-learning error (Watkins 1989; Massi et al. 2022 Eq. 1): bootstraps on the best action.

    .. math:: \delta = r + \gamma \max_{a'} Q(s', a') - Q(s, a)

    Shapes as in :func:`sarsa_td`. When some actions of ``s'`` are not allowed, pass ``q_t`` with
    those entries set to ``-inf`` (or use the masked value yourself).

    >>> float(q_learning_td([0.0, 0.5], 1, 0.0, 0.9, [1.0, 2.0]))
    1.3
    """
    q_sa = _take(q_tm1, a_tm1)
    q_next = np.max(np.asarray(q_t, dtype=np.float64), axis=-1)
    delta: FloatArray = np.asarray(r_t, dtype=np.float64) + np.asarray(discount_t) * q_next - q_sa
    return delta


def expected_sarsa_td(
    q_tm1: ArrayLike,
    a_tm1: ArrayLike,
    r_t: ArrayLike,
    discount_t: ArrayLike,
    q_t: ArrayLike,
    probs_a_t: ArrayLike,
) -> FloatArray:
    r"""Expected-SARSA error (van Seijen et al. 2009): bootstraps on the policy's expectation.

    .. math:: \delta = r + \gamma \sum_{a'} \pi(a' | s') Q(s', a') - Q(s, a)

    ``probs_a_t`` has the shape of ``q_t`` and sums to 1 on the last axis. With a greedy
    ``pi`` this equals Q-learning; with the sampling policy it is the expectation of SARSA.

    >>> round(float(expected_sarsa_td([0.0, 0.5], 1, 0.0, 0.9, [1.0, 2.0], [0.5, 0.5])), 12)
    0.85
    """
    q_sa = _take(q_tm1, a_tm1)
    expectation = np.sum(np.asarray(probs_a_t) * np.asarray(q_t, dtype=np.float64), axis=-1)
    delta: FloatArray = (
        np.asarray(r_t, dtype=np.float64) + np.asarray(discount_t) * expectation - q_sa
    )
    return delta


def _take(q: ArrayLike, a: ArrayLike) -> FloatArray:
    """``q[..., a]`` per batch element, via ``take_along_axis`` (broadcasts leading axes)."""
    q_arr = np.asarray(q, dtype=np.float64)
    a_arr = np.asarray(a, dtype=np.intp)
    a_arr = np.broadcast_to(a_arr, q_arr.shape[:-1])
    picked: FloatArray = np.take_along_axis(q_arr, a_arr[..., None], axis=-1)[..., 0]
    return picked
