r"""The model-free and model-based experts of Massi et al. (2022) §4.1 (after Dromnelle et al. 2020b).

Both experts learn from every executed transition, whoever chose the action, and each can
*plan* (its "inference" phase) when a meta-controller allows it. :meth:`~MFExpert.plan` is the
:class:`~neurorl.core.protocols.Planner` protocol that every planning agent of the library
implements: one phase within a budget, its cost returned as metrics (``plan/backups``, the
deterministic cost that the meta-controller charges).

- :class:`MFExpert`: Q-learning (Eq. 1) and *shuffled replay* (MemR) of the last
  :math:`R_{tw}` real transitions, stopped by the activation-decay criterion (Eqs. 9-11) or a
  budget.
- :class:`MBExpert`: a transition model over the last :math:`T_{tw}` outcomes of each pair
  (Eq. 3), a reward model :math:`\hat R(s,a) = \sum_g \hat T(s,a,g) r_g` over the known goals, and
  value iteration (SimR) until :math:`\sum |\delta| < \epsilon_{MB}` (Eqs. 7-8) or a budget.

The two planning loops are plain Python functions (:func:`mf_replay`, :func:`mb_value_iteration`):
they are the readable reference. When numba is installed the experts call the *same* functions
compiled with ``numba.njit`` (``fast=True``); both consume the random generator identically
(only ``rng.random()``), so the two paths give bit-identical results (tested).

Deviations and interpretations: goals are absorbing in the MB model
and ``Q(goal, ·) = 0`` after each reward (reference behaviour, X35); the paper's shuffled replay
draws passes without replacement, reshuffled each pass (X29, ``sampling="with_replacement"`` is
the reference code's); the MB window is the exact last-30-outcomes window (X30,
``window="reference"`` reproduces the per-successor windows of the reference code).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from neurorl.core.types import check_state
from neurorl.rules.arbitration import activation_decay
from neurorl.rules.planning import bellman_residual
from neurorl.rules.scalar import q_learning_increment, shuffle_in_place, softmax_sample
from neurorl.rules.selection import softmax_probabilities

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

try:  # numba is optional: the experts fall back on the interpreted reference loops.
    import numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - depends on the environment
    HAVE_NUMBA = False

UNLIMITED_CAP = 10_000_000
"""Safety cap on the backups of one planning phase when no budget is set (never reached here)."""


def _combined_budget(budget: int | None, configured: int | None) -> int:
    """The tighter of the caller's and the config's budget (the safety cap when neither)."""
    limits = [b for b in (budget, configured) if b is not None]
    return min(limits, default=UNLIMITED_CAP)


class Expert(Protocol):
    """What a meta-controller needs from an expert."""

    name: str
    q_values: FloatArray

    def learn(self, state: int, action: int, reward: float, next_state: int) -> None:
        """Learn from one executed transition."""
        ...

    def reward_received(self, state: int) -> None:
        """The agent just got a reward on entering ``state`` (the goal)."""
        ...

    def plan(self, budget: int | None = None) -> dict[str, float]:
        """Run the inference phase (the :class:`~neurorl.core.protocols.Planner` protocol)."""
        ...

    def action_probabilities(self, state: int) -> FloatArray:
        """The expert's decision distribution in ``state`` (softmax, Eq. 2)."""
        ...


# --------------------------------------------------------------------------------------------
# Planning loops (reference Python; compiled with numba when available)


def mf_replay(
    q: FloatArray,
    buffer: FloatArray,
    n_stored: int,
    alpha: float,
    gamma: float,
    replay_constant: float,
    tau: float,
    epsilon: float,
    budget: int,
    with_replacement: bool,
    rng: np.random.Generator,
) -> int:
    r"""Shuffled replay of stored transitions with the activation-decay stop (Eqs. 1, 9-11).

    Each replayed tuple ``(s, a, r, s')`` gets the Q-learning update (Eq. 1) and
    :math:`\delta_{s,a} = |Q_{new} - Q_{old}|` (Eq. 10). A pair's activation is set to
    :math:`RB` the first time it is replayed in this call, and every activation decays by
    :math:`\tau` after each replay (Eq. 11). The replay stops once
    :math:`\sum_{s,a} \delta_{s,a}\,act_{s,a} < \epsilon_{MF}` (Eq. 9) or after ``budget`` replays.

    Args:
        q: Q-table ``(S, A)``, updated in place.
        buffer: ``(n, 4)`` rows ``(s, a, r, s')``; the first ``n_stored`` are used.
        n_stored: number of valid rows.
        alpha: learning rate.
        gamma: discount.
        replay_constant: :math:`RB`.
        tau: decay of Eq. 11.
        epsilon: :math:`\epsilon_{MF}`.
        budget: the most replays (a large cap for "no budget").
        with_replacement: draw tuples uniformly with replacement (reference code) instead of
            shuffled passes without replacement, reshuffled each pass (paper).
        rng: random generator.

    Returns:
        The number of replayed updates.
    """
    if n_stored == 0 or budget <= 0:
        return 0
    n_actions = q.shape[1]
    activation = np.zeros(q.shape[0] * n_actions)
    delta = np.zeros(q.shape[0] * n_actions)
    touched = np.empty(q.shape[0] * n_actions, dtype=np.int64)
    n_touched = 0
    order = np.arange(n_stored)
    position = n_stored
    count = 0
    while True:
        if with_replacement:
            row = min(int(rng.random() * n_stored), n_stored - 1)
        else:
            if position == n_stored:
                shuffle_in_place(order, n_stored, rng)
                position = 0
            row = order[position]
            position += 1
        s, a, r, s_next = (
            int(buffer[row, 0]),
            int(buffer[row, 1]),
            buffer[row, 2],
            int(buffer[row, 3]),
        )
        old = q[s, a]
        q[s, a] = old + q_learning_increment(old, r, gamma, np.max(q[s_next]), False, alpha)
        pair = s * n_actions + a
        delta[pair] = abs(q[s, a] - old)
        if activation[pair] == 0.0:
            activation[pair] = replay_constant
            touched[n_touched] = pair
            n_touched += 1
        criterion = 0.0
        for k in range(n_touched):
            activation[touched[k]] *= tau
            criterion += delta[touched[k]] * activation[touched[k]]
        count += 1
        if criterion < epsilon or count >= budget:
            return count


def mb_value_iteration(
    q: FloatArray,
    transition: FloatArray,
    known_pair: NDArray[np.bool_],
    goal_value: FloatArray,
    known_goal: NDArray[np.bool_],
    credited: NDArray[np.bool_],
    gamma: float,
    epsilon: float,
    budget: int,
    rng: np.random.Generator,
) -> int:
    r"""Value iteration on the learned model until :math:`\sum|\delta| < \epsilon_{MB}` (Eqs. 7-8).

    .. math::
        \delta_{s,a} = \sum_{s'} \hat T(s,a,s')\,[\hat R(s,a) + \gamma V(s')] - Q(s,a),
        \qquad \hat R(s,a) = \sum_{g:\,(s,a) \to g \text{ credited}} \hat T(s,a,g)\, r_g

    over the known pairs, with :math:`V(s') = \max_k Q(s',k)` and :math:`V(g) = 0` for a known
    goal (absorbing). The pairs are swept in an order reshuffled at each full pass; each backup
    (Eq. 4) zeroes its own residual and adds :math:`\gamma\hat T(s'',a'',s)\Delta V(s)` to the
    residual of every predecessor :math:`(s'',a'')` of :math:`s` (the reference code's incremental
    update). The total is recomputed exactly at each pass so that rounding never accumulates.

    Args:
        q: Q-table ``(S, A)``, updated in place.
        transition: :math:`\hat T` ``(S, A, S)`` (rows of unknown pairs are ignored).
        known_pair: ``(S, A)``, the pairs in the model.
        goal_value: :math:`r_g` per state ``(S,)`` (0 where not a goal).
        known_goal: ``(S,)``.
        credited: ``(S, A, S)``, ``credited[s, a, g]``: the link ``(s, a) -> g`` earns
            :math:`r_g` in :math:`\hat R(s, a)` (spec §4.2: the pairs that delivered a reward on
            entering ``g``; all ``True`` for the credit-every-pair rule).
        gamma: discount.
        epsilon: :math:`\epsilon_{MB}`.
        budget: the most backups.
        rng: random generator (the pass order).

    Returns:
        The number of backups.
    """
    n_states, n_actions = q.shape
    pairs = np.flatnonzero(known_pair.ravel())
    n_pairs = pairs.shape[0]
    if n_pairs == 0 or budget <= 0:
        return 0
    value = np.zeros(n_states)
    for s in range(n_states):
        value[s] = 0.0 if known_goal[s] else np.max(q[s])
    # Successor lists of each known pair and predecessor lists of each state (CSR form).
    succ_start = np.zeros(n_pairs + 1, dtype=np.int64)
    succ_state = np.empty(n_pairs * n_states, dtype=np.int64)
    succ_prob = np.empty(n_pairs * n_states)
    pred_count = np.zeros(n_states, dtype=np.int64)
    reward = np.zeros(n_pairs)
    delta = np.zeros(n_pairs)
    for k in range(n_pairs):
        s, a = pairs[k] // n_actions, pairs[k] % n_actions
        n = succ_start[k]
        expected_value = 0.0
        for s_next in range(n_states):
            p = transition[s, a, s_next]
            if p > 0.0:
                succ_state[n], succ_prob[n] = s_next, p
                n += 1
                pred_count[s_next] += 1
                expected_value += p * value[s_next]
                if known_goal[s_next] and credited[s, a, s_next]:
                    reward[k] += p * goal_value[s_next]
        succ_start[k + 1] = n
        delta[k] = reward[k] + gamma * expected_value - q[s, a]
    pred_start = np.zeros(n_states + 1, dtype=np.int64)
    for s in range(n_states):
        pred_start[s + 1] = pred_start[s] + pred_count[s]
    fill = pred_start[:-1].copy()
    pred_pair = np.empty(pred_start[n_states], dtype=np.int64)
    pred_prob = np.empty(pred_start[n_states])
    for k in range(n_pairs):
        for n in range(succ_start[k], succ_start[k + 1]):
            pred_pair[fill[succ_state[n]]] = k
            pred_prob[fill[succ_state[n]]] = succ_prob[n]
            fill[succ_state[n]] += 1
    order = np.arange(n_pairs)
    count = 0
    total = 0.0
    while count < budget:
        if count % n_pairs == 0:
            total = np.sum(np.abs(delta))
            shuffle_in_place(order, n_pairs, rng)
        if total < epsilon:
            break
        k = order[count % n_pairs]
        s, a = pairs[k] // n_actions, pairs[k] % n_actions
        q[s, a] += delta[k]
        total -= abs(delta[k])
        delta[k] = 0.0
        new_value = 0.0 if known_goal[s] else np.max(q[s])
        change = new_value - value[s]
        if change != 0.0:
            value[s] = new_value
            for n in range(pred_start[s], pred_start[s + 1]):
                j = pred_pair[n]
                total -= abs(delta[j])
                delta[j] += gamma * pred_prob[n] * change
                total += abs(delta[j])
        count += 1
    return count


if HAVE_NUMBA:
    _mf_replay_fast: Callable[..., int] = numba.njit(cache=True)(mf_replay)
    _mb_value_iteration_fast: Callable[..., int] = numba.njit(cache=True)(mb_value_iteration)
else:  # pragma: no cover
    _mf_replay_fast = mf_replay
    _mb_value_iteration_fast = mb_value_iteration


def warm_up() -> None:
    """Compile the fast planning loops now, so that timing a first plan does not include it."""
    q = np.zeros((2, 1))
    buffer = np.array([[0.0, 0.0, 1.0, 1.0]])
    rng = np.random.default_rng(0)
    _mf_replay_fast(q, buffer, 1, 0.5, 0.9, 100.0, 0.9, 0.1, 2, False, rng)
    transition = np.zeros((2, 1, 2))
    transition[0, 0, 1] = 1.0
    known_pair = np.array([[True], [False]])
    known_goal = np.array([False, True])
    credited = np.ones((2, 1, 2), dtype=bool)
    _mb_value_iteration_fast(
        q, transition, known_pair, np.zeros(2), known_goal, credited, 0.9, 0.1, 2, rng
    )


# --------------------------------------------------------------------------------------------
# Configs


@dataclass(frozen=True, slots=True)
class MFExpertConfig:
    """Parameters of the model-free expert (Massi et al. 2022, Table 3)."""

    alpha: float = 0.6
    """Learning rate of Eq. 1 (Table 3: 0.6)."""
    gamma: float = 0.9
    """Discount factor (Table 3: 0.9)."""
    beta: float = 50.0
    """Softmax inverse temperature of the decision (Table 3: 50)."""
    q_init: float = 1.0
    """Initial Q-values (reference code: 1, optimistic; the paper is silent)."""
    replay: bool = False
    """Whether the expert replays (MemR) when it plans."""
    replay_budget: int | None = None
    """The most replayed updates per planning phase (None: the criterion of Eq. 9 alone)."""
    buffer_size: int = 100
    r"""$R_{tw}$: the replay buffer holds the last this-many real transitions (Table 3: 100)."""
    replay_constant: float = 100.0
    """RB of Eqs. 9-11 (Table 3: 100)."""
    epsilon: float = 0.1
    r"""$\epsilon_{MF}$ of Eq. 9 (Table 3: 0.1)."""
    sampling: Literal["shuffled", "with_replacement"] = "shuffled"
    """Paper: shuffled passes without replacement; reference code: uniform with replacement (X29)."""

    def __post_init__(self) -> None:
        if not 0 < self.alpha <= 1:
            raise ValueError(f"MFExpertConfig.alpha must lie in (0, 1], got {self.alpha}")
        if not 0 <= self.gamma < 1:
            raise ValueError(f"MFExpertConfig.gamma must lie in [0, 1), got {self.gamma}")
        if self.beta < 0:
            raise ValueError(f"MFExpertConfig.beta must be >= 0, got {self.beta}")
        if self.replay_budget is not None and self.replay_budget < 0:
            raise ValueError(f"MFExpertConfig.replay_budget must be >= 0, got {self.replay_budget}")
        if self.buffer_size < 1 or self.replay_constant <= 0 or self.epsilon <= 0:
            raise ValueError("MFExpertConfig: buffer_size, replay_constant, epsilon must be > 0")
        if self.sampling not in ("shuffled", "with_replacement"):
            raise ValueError(f"MFExpertConfig.sampling: unknown {self.sampling!r}")


@dataclass(frozen=True, slots=True)
class MBExpertConfig:
    """Parameters of the model-based expert (Massi et al. 2022, Table 3)."""

    gamma: float = 0.95
    """Discount factor (Table 3: 0.95)."""
    beta: float = 50.0
    """Softmax inverse temperature of the decision (Table 3: 50)."""
    epsilon: float = 0.01
    r"""$\epsilon_{MB}$ of Eq. 7 (Table 3: 0.01)."""
    window: int = 30
    r"""$T_{tw}$: outcomes per pair in the transition model (Table 3: 30)."""
    window_rule: Literal["exact", "reference"] = "exact"
    """``exact``: the last T_tw outcomes of each pair; ``reference``: one T_tw-slot window per
    successor, a new successor starting a fresh window (X30)."""
    q_init: float = 1.0
    """Initial Q-values (reference code: 1, optimistic)."""
    budget: int | None = None
    """The most backups per inference phase (None: until the criterion of Eq. 7)."""
    reward_credit: Literal["delivering_pairs", "every_pair"] = "delivering_pairs"
    """Which pairs earn a goal's reward in R^(s, a): ``delivering_pairs``, the pairs from which a
    reward was received on entering the goal (spec §4.2 and the reference code); ``every_pair``,
    every known pair with T^(s, a, g) > 0 (this library before issue 17)."""
    old_goal: Literal["relearn", "absorbing"] = "relearn"
    """A known goal entered without reward (the goal has moved): ``relearn`` forgets it as a goal,
    so its outgoing transitions are learned again (the reference code); ``absorbing`` keeps it
    absorbing with value 0 for ever (this library before issue 17)."""

    def __post_init__(self) -> None:
        if not 0 <= self.gamma < 1:
            raise ValueError(f"MBExpertConfig.gamma must lie in [0, 1), got {self.gamma}")
        if self.reward_credit not in ("delivering_pairs", "every_pair"):
            raise ValueError(f"MBExpertConfig.reward_credit: unknown {self.reward_credit!r}")
        if self.old_goal not in ("relearn", "absorbing"):
            raise ValueError(f"MBExpertConfig.old_goal: unknown {self.old_goal!r}")
        if self.beta < 0 or self.epsilon <= 0 or self.window < 1:
            raise ValueError("MBExpertConfig: beta >= 0, epsilon > 0 and window >= 1 required")
        if self.budget is not None and self.budget < 0:
            raise ValueError(f"MBExpertConfig.budget must be >= 0, got {self.budget}")
        if self.window_rule not in ("exact", "reference"):
            raise ValueError(f"MBExpertConfig.window_rule: unknown {self.window_rule!r}")


# --------------------------------------------------------------------------------------------
# Experts


class _StandaloneAgent:
    """What both experts share: Q, the softmax decision, and the Agent lifecycle.

    The :class:`~neurorl.agents.Agent` methods serve an expert acting alone; the meta-controller
    calls :meth:`plan`, :meth:`action_probabilities`, ``learn`` and :meth:`reward_received`.
    """

    config: MFExpertConfig | MBExpertConfig
    rng: np.random.Generator
    q_values: FloatArray
    _previous: tuple[int, int] | None = None
    _backups: int = 0

    def _init_values(
        self,
        n_states: int,
        n_actions: int,
        config: MFExpertConfig | MBExpertConfig,
        rng: np.random.Generator,
    ) -> None:
        self.config = config
        self.rng = rng
        self.q_values = np.full((n_states, n_actions), config.q_init, dtype=np.float64)

    def reward_received(self, state: int) -> None:
        """Reset ``Q(goal, ·) = 0`` (reference behaviour, X35)."""
        self.q_values[state] = 0.0

    def action_probabilities(self, state: int) -> FloatArray:
        """Softmax of ``beta * Q(s, ·)`` (Eq. 2)."""
        return softmax_probabilities(self.q_values[state], self.config.beta)

    def plan(self, budget: int | None = None) -> dict[str, float]:
        """One inference phase within ``min(budget, the config's budget)`` backups (Planner).

        Returns ``plan/backups`` (the phase's deterministic cost), ``plan/passes`` (completed
        sweeps of the replay buffer or of the model's known pairs) and ``plan/seconds``.
        """
        if budget is not None and budget < 0:
            raise ValueError(
                f"{type(self).__name__}.plan: budget must be >= 0 or None, got {budget}"
            )
        start = time.perf_counter()
        backups, sweep = self._infer(_combined_budget(budget, self._config_budget()))
        return {
            "plan/backups": float(backups),
            "plan/passes": float(backups // sweep) if sweep else 0.0,
            "plan/seconds": time.perf_counter() - start,
        }

    def _config_budget(self) -> int | None:
        raise NotImplementedError

    def _infer(self, budget: int) -> tuple[int, int]:
        """Run the phase; return ``(backups, backups per sweep)``."""
        raise NotImplementedError

    def _act(self, state: int) -> int:
        self._backups += int(self.plan()["plan/backups"])
        row = self.q_values[state]
        action = softmax_sample(
            row, np.ones(row.shape[0], dtype=bool), self.config.beta, self.rng.random()
        )
        self._previous = (state, action)
        return action

    def _check_state(self, state: int, where: str) -> int:
        return check_state(state, self.q_values.shape[0], f"{type(self).__name__}.{where}")

    def _check_transition(self, state: int, action: int, next_state: int) -> None:
        n_states, n_actions = self.q_values.shape
        if 0 <= state < n_states and 0 <= next_state < n_states and 0 <= action < n_actions:
            return  # the hot path: three comparisons
        raise ValueError(
            f"{type(self).__name__}.learn: transition ({state}, {action}, {next_state}) lies "
            f"outside {n_states} states x {n_actions} actions"
        )

    def begin_episode(self, observation: int, info: dict[str, Any]) -> int:
        """Plan in the first state and draw an action."""
        return self._act(self._check_state(observation, "begin_episode"))

    def step(self, reward: float, observation: int, info: dict[str, Any]) -> int:
        """Learn from the last transition, plan, and draw the next action."""
        s = self._check_state(observation, "step")
        self.end_episode(reward, s, terminated=False)
        return self._act(s)

    def end_episode(self, reward: float, observation: int, terminated: bool) -> None:
        """Learn from the last transition; a terminal or rewarded state gets ``Q = 0`` first."""
        observation = self._check_state(observation, "end_episode")
        if terminated or reward > 0:
            self.reward_received(observation)
        if self._previous is not None:
            s, a = self._previous
            self.learn(s, a, reward, int(observation))  # type: ignore[attr-defined]
        self._previous = None

    def metrics(self) -> dict[str, float]:
        """Total backups since construction."""
        return {"plan/backups": float(self._backups)}


class MFExpert(_StandaloneAgent):
    """Q-learning with shuffled memory replay (Massi et al. 2022 §4.1.2)."""

    name = "mf"
    config: MFExpertConfig

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: MFExpertConfig,
        rng: np.random.Generator,
        fast: bool = True,
    ) -> None:
        self._init_values(n_states, n_actions, config, rng)
        self._buffer = np.zeros((config.buffer_size, 4), dtype=np.float64)
        self._n_stored = 0
        self._next_row = 0
        self._tau = activation_decay(config.replay_constant, config.epsilon)
        self._replay = _mf_replay_fast if fast else mf_replay

    @property
    def buffer(self) -> FloatArray:
        """The stored transitions ``(s, a, r, s')``, oldest first."""
        if self._n_stored < self.config.buffer_size:
            return self._buffer[: self._n_stored].copy()
        return np.roll(self._buffer, -self._next_row, axis=0)

    def learn(self, state: int, action: int, reward: float, next_state: int) -> None:
        r"""Eq. 1, :math:`Q(s,a) \mathrel{+}= \alpha[r + \gamma\max_k Q(s',k) - Q(s,a)]`, then store."""
        self._check_transition(state, action, next_state)
        q, cfg = self.q_values, self.config
        v_next = q[next_state].max()
        q[state, action] += q_learning_increment(
            q[state, action], reward, cfg.gamma, v_next, False, cfg.alpha
        )
        self._buffer[self._next_row] = (state, action, reward, next_state)
        self._next_row = (self._next_row + 1) % self.config.buffer_size
        self._n_stored = min(self._n_stored + 1, self.config.buffer_size)

    def _config_budget(self) -> int | None:
        return self.config.replay_budget

    def _infer(self, budget: int) -> tuple[int, int]:
        """Replay (MemR) if enabled; a sweep is ``R_tw`` (or fewer stored) replays."""
        cfg = self.config
        if not cfg.replay:
            return 0, self._n_stored
        backups = int(
            self._replay(
                self.q_values,
                self._buffer,
                self._n_stored,
                cfg.alpha,
                cfg.gamma,
                cfg.replay_constant,
                self._tau,
                cfg.epsilon,
                budget,
                cfg.sampling == "with_replacement",
                self.rng,
            )
        )
        return backups, self._n_stored


class MBExpert(_StandaloneAgent):
    """Value iteration on a windowed transition model (Massi et al. 2022 §4.1.1)."""

    name = "mb"
    config: MBExpertConfig

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: MBExpertConfig,
        rng: np.random.Generator,
        fast: bool = True,
    ) -> None:
        self._init_values(n_states, n_actions, config, rng)
        self.transition = np.zeros((n_states, n_actions, n_states), dtype=np.float64)
        self.known_pair = np.zeros((n_states, n_actions), dtype=bool)
        self.known_goal = np.zeros(n_states, dtype=bool)
        self.goal_value = np.zeros(n_states, dtype=np.float64)
        # credited[s, a, g]: (s, a) earns r_g in R^(s, a) (every pair under "every_pair")
        self.credited = np.full(
            (n_states, n_actions, n_states), config.reward_credit == "every_pair", dtype=bool
        )
        self._outcomes: dict[tuple[int, int], deque[int]] = {}
        self._windows: dict[tuple[int, int], dict[int, int]] = {}
        self._iterate = _mb_value_iteration_fast if fast else mb_value_iteration

    def learn(self, state: int, action: int, reward: float, next_state: int) -> None:
        r"""Update the transition model of ``(s, a)`` and the reward model of ``s'`` (spec §4.2).

        A first reward on entering ``s'`` makes it a known goal: its outgoing pairs leave the
        model and it becomes absorbing. The pair ``(s, a)`` that delivered a reward is credited
        with it: :math:`\hat R(s,a) = \sum_g \hat T(s,a,g) r_g` over the goals it is credited for
        (``reward_credit="every_pair"``: every pair with :math:`\hat T(s,a,g) > 0`). ``r_g`` is
        overwritten at every entry into ``g``; entering a known goal without reward (it has
        moved) makes it an ordinary state again, whose transitions are learned
        (``old_goal="absorbing"``: it stays absorbing with value 0).
        """
        self._check_transition(state, action, next_state)
        if self.known_goal[state]:
            return  # absorbing: a goal has no outgoing transitions in the model
        if self.config.window_rule == "exact":
            row = self._exact_window_row(state, action, next_state)
        else:
            row = self._reference_window_row(state, action, next_state)
        self.transition[state, action] = row
        self.known_pair[state, action] = True
        if reward > 0:
            if not self.known_goal[next_state]:
                self.known_goal[next_state] = True
                self.known_pair[next_state] = False
                self.transition[next_state] = 0.0
            self.credited[state, action, next_state] = True
        if self.known_goal[next_state]:
            self.goal_value[next_state] = reward
            if reward == 0.0 and self.config.old_goal == "relearn":
                self._forget_goal(next_state)

    def _forget_goal(self, goal: int) -> None:
        """The goal has moved: ``goal`` is an ordinary, unvisited state again."""
        self.known_goal[goal] = False
        self.goal_value[goal] = 0.0
        if self.config.reward_credit == "delivering_pairs":
            self.credited[:, :, goal] = False

    def _exact_window_row(self, state: int, action: int, next_state: int) -> FloatArray:
        window = self._outcomes.setdefault((state, action), deque(maxlen=self.config.window))
        window.append(next_state)
        row = np.zeros(self.transition.shape[2])
        np.add.at(row, np.fromiter(window, dtype=np.int64), 1.0)
        normalised: FloatArray = row / len(window)
        return normalised

    def _reference_window_row(self, state: int, action: int, next_state: int) -> FloatArray:
        windows = self._windows.setdefault((state, action), {})
        mask = (1 << self.config.window) - 1
        if next_state not in windows:
            windows[next_state] = 1  # fresh window; the others are not shifted
        else:
            for successor, bits in windows.items():
                windows[successor] = ((bits << 1) | (successor == next_state)) & mask
        row = np.zeros(self.transition.shape[2])
        for successor, bits in windows.items():
            row[successor] = bits.bit_count()
        normalised: FloatArray = row / row.sum()
        return normalised

    def _config_budget(self) -> int | None:
        return self.config.budget

    def _infer(self, budget: int) -> tuple[int, int]:
        """Value iteration (SimR); a sweep is one backup of every known pair."""
        cfg = self.config
        backups = int(
            self._iterate(
                self.q_values,
                self.transition,
                self.known_pair,
                self.goal_value,
                self.known_goal,
                self.credited,
                cfg.gamma,
                cfg.epsilon,
                budget,
                self.rng,
            )
        )
        return backups, int(self.known_pair.sum())

    def expected_reward(self) -> FloatArray:
        r""":math:`\hat R(s,a) = \sum_g \hat T(s,a,g)\, r_g` over the goals ``(s, a)`` is credited for."""
        credited_transition = np.where(self.credited, self.transition, 0.0)
        goals = self.known_goal
        reward: FloatArray = credited_transition[:, :, goals] @ self.goal_value[goals]
        return reward

    def residual(self) -> float:
        r""":math:`\sum_{known} |\delta_{s,a}|` of Eq. 7 for the current Q and model."""
        delta = bellman_residual(
            self.q_values,
            self.transition,
            self.expected_reward(),
            self.config.gamma,
            terminal=self.known_goal,
        )
        return float(np.abs(delta)[self.known_pair].sum())
