r"""The trial loop and the four replay agents shared by experiments 1 and 2 of Massi et al. (2022).

E. Massi et al. (2022), "Model-Based and Model-Free Replay Mechanisms for Reinforcement Learning
in Neurobotics", *Front. Neurorobot.* 16:864380, sections 2 and 3 (Tables 1 and 2). The agents:

* ``mf-no-replay``: Q-learning (Eq. 1)
  :math:`Q(s,a) \leftarrow Q(s,a) + \alpha[r + \gamma \max_{a'} Q(s',a') - Q(s,a)]`, decisions by
  the softmax of Eq. 2 over the allowed actions.
* ``mf-backward``: the same, plus, in the replay phase, repeated passes of Eq. 1 over the ``N``
  most recent transitions, newest first (Lin 1992), until a pass changes Q by less than
  :math:`\epsilon`.
* ``mf-shuffled``: the same passes over one random permutation of that buffer, drawn when the
  replay phase starts.
* ``mb-prioritized-sweeping``: a learned model (Eq. 3,
  :math:`\hat T(s,a,s') = V_N(s,a,s')/V_N(s,a)`, kept in running form) and value-iteration
  backups (Eq. 4) :math:`Q(s,a) \leftarrow \sum_{s'} \hat T(s,a,s')[\hat R + \gamma \max_k Q(s',k)]`
  ordered by a priority queue of (state, action) pairs (Moore & Atkeson 1993; Peng & Williams
  1993) whose priority is the absolute change a backup would make.

The whole life of one simulated individual runs in one compiled function, :func:`simulate`
(numba, ``cache=True``): the paper's 80,000 agent-trials of experiment 2 take seconds instead of
the reference code's minutes. Without numba the same code runs as plain Python (slow but
identical, which a test checks). All draws use ``rng.random()`` of an explicit
``numpy.random.Generator``: one per decision (inverse CDF of the softmax), one per environment
step (inverse CDF of ``T(s, a, .)``), and one per element of a Fisher-Yates shuffle.

Choices common to both reference codes and kept here: the bootstrap :math:`\max_k Q(s',k)`
runs over all actions of :math:`s'` (disallowed ones keep ``Q = 0`` for the MF agents); the goal
of experiment 2 is not treated as terminal by the update rules (its Q-values stay 0 until the
reward moves away from it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

F = TypeVar("F", bound=Callable[..., Any])

try:  # numba is an optional accelerator: the functions below are plain Python without it
    from numba import njit as _numba_njit  # type: ignore[import-not-found,unused-ignore]

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is absent
    HAVE_NUMBA = False


def _jit(function: F) -> F:
    """Compile with numba (cached on disk) when it is installed; keep ``py_func`` readable."""
    if not HAVE_NUMBA:
        function.py_func = function  # type: ignore[attr-defined]
        return function
    compiled = _numba_njit(cache=True)(function)
    return cast(F, compiled)


FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

AGENTS = ("mf-no-replay", "mf-backward", "mf-shuffled", "mb-prioritized-sweeping")
"""The four agents of Tables 1 and 2, in the paper's order."""

AGENT_KIND = {name: k for k, name in enumerate(AGENTS)}

ERROR_TRIAL_TOO_LONG = 1
ERROR_REPLAY_CAP = 2

MF_STOP = {"l1_table": 0, "abs_sum": 1, "signed_sum": 2}
"""MF replay stop rules: L1 change of the whole table over a pass (E1), sum of |dQ| over the
pass (E2 paper), signed sum of dQ (E2 reference, X11)."""

PS_STOP = {"l1_table": 0, "queue_empty": 1, "signed_block_sum": 2}
"""Prioritized-sweeping stop rules: L1 change over a cycle of N backups (E1), empty queue (E2
paper), signed sum of dQ over a block (E2 reference, X12)."""


@dataclass(frozen=True, slots=True)
class AgentParameters:
    """Parameters and switches of the four agents (one object for E1 and E2).

    The experiment configs build it; see Tables 1 and 2 of the paper and section 5 of the spec
    for the options (X-numbers) that the ``reference`` presets switch on.
    """

    alpha: float
    """MF learning rate (Eq. 1); prioritized sweeping never uses it."""
    gamma: float
    """Discount factor."""
    beta: float
    """Softmax inverse temperature (Eq. 2)."""
    epsilon: float
    """Replay convergence threshold, also the queue's insertion threshold."""
    buffer_size: int
    """N: MF buffer length, queue capacity and PS cycle length."""
    mf_stop: Literal["l1_table", "abs_sum", "signed_sum"] = "l1_table"
    """Stop rule of MF replay."""
    ps_stop: Literal["l1_table", "queue_empty", "signed_block_sum"] = "l1_table"
    """Stop rule of the PS replay phase."""
    max_repetitions: int = 1000
    """Safety cap on MF passes / PS cycles in one replay phase (exceeding it is an error)."""
    fixed_repetitions: int = 0
    """If > 0, exactly this many MF passes per replay phase (X20); 0: run to convergence."""
    shuffle_reference: bool = False
    """E2 reference shuffled buffer (X14): the new trial is prepended to the previous, already
    shuffled buffer, so older entries are a random subset."""
    reshuffle_each_pass: bool = False
    """Draw a new permutation for every MF pass (X15); default one per replay phase."""
    ps_reinsert: bool = True
    """Re-insert the popped pair with the |dQ| of its backup (X5)."""
    ps_predecessor_rule: Literal["visited", "above_uniform"] = "visited"
    """Predecessors of x: pairs with ``N(s'',a'',x) >= 1`` (paper) or ``T(s'',a'',x) > 1/S``
    (both refs, X6)."""
    ps_priority: Literal["predecessor", "arrival"] = "predecessor"
    """Predecessor priority: its own |backup - Q| (paper) or ``p_popped * T(s'',a'',x)`` (X19)."""
    ps_online_predecessors: bool = True
    """After a real step with |dQ| > epsilon, also queue the predecessors of s (E1)."""
    ps_predecessors_only_if_changed: bool = True
    """In replay, search predecessors only when the backup changed Q by more than epsilon (E1);
    the E2 reference searches after every pop."""
    ps_shuffle_predecessors: bool = False
    """Insert the predecessors in random order (E2 reference; matters for ties and capacity)."""
    ps_evict_lowest: bool = False
    """When the queue is full, a higher priority evicts the lowest (X17 option); default: the
    reference rule, a new pair is rejected."""
    reward_per_transition: bool = True
    """Reward model R(s,a,s') = last reward of that transition (default, X16), else R(s,a) =
    last reward after (s,a) (both refs)."""
    model_init_uniform: bool = True
    """Initial transition model 1/S (E1 ref, X37) or zeros (E2 ref)."""
    pretrain_steps: int = 0
    """Random-walk steps that train the model before the task (E1 ref: 10,000; X3)."""
    pretrain_start: int = 0
    """Start state of the pre-training walk."""
    max_steps_per_trial: int = 100_000
    """Safety cap: a longer trial raises an error."""
    ps_unbounded_tail: bool = False
    """E1 reference queue (X4): no capacity; each replay phase keeps only its N lowest-priority
    entries and discards the others."""

    def __post_init__(self) -> None:
        """Check ranges and option names."""
        checks = [
            (0.0 <= self.alpha <= 1.0, f"alpha must lie in [0, 1], got {self.alpha}"),
            (0.0 <= self.gamma < 1.0, f"gamma must lie in [0, 1), got {self.gamma}"),
            (self.beta >= 0.0, f"beta must be >= 0, got {self.beta}"),
            (self.epsilon > 0.0, f"epsilon must be > 0, got {self.epsilon}"),
            (self.buffer_size >= 1, f"buffer_size must be >= 1, got {self.buffer_size}"),
            (self.mf_stop in MF_STOP, f"mf_stop must be one of {list(MF_STOP)}"),
            (self.ps_stop in PS_STOP, f"ps_stop must be one of {list(PS_STOP)}"),
            (self.max_repetitions >= 1, "max_repetitions must be >= 1"),
            (self.fixed_repetitions >= 0, "fixed_repetitions must be >= 0"),
            (
                self.ps_predecessor_rule in ("visited", "above_uniform"),
                "ps_predecessor_rule must be 'visited' or 'above_uniform'",
            ),
            (
                self.ps_priority in ("predecessor", "arrival"),
                "ps_priority must be 'predecessor' or 'arrival'",
            ),
            (self.pretrain_steps >= 0, "pretrain_steps must be >= 0"),
            (self.max_steps_per_trial >= 1, "max_steps_per_trial must be >= 1"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(f"AgentParameters: {message}")


@dataclass(frozen=True)
class Task:
    """A task as arrays: the MDP, its reward phases and where trials end and replays happen."""

    transition: FloatArray
    """``T[s, a, s']`` of the world, ``(S, A, S)``."""
    allowed: BoolArray
    """Actions the agent may choose, ``(S, A)``."""
    rewards: FloatArray
    """Reward of each transition per phase, ``(P, S, A, S)``."""
    trial_end_states: IntArray
    """State whose entry ends a trial, per phase ``(P,)`` (E1: 24 always; E2: the goal)."""
    phase_starts: IntArray
    """First trial (or step, see ``phase_by_step``) of each phase, ``(P,)``, starting at 0."""
    start_state: int
    """Where every trial starts."""
    n_trials: int
    """Trials to run (step schedule: the most trials that may be run)."""
    phase_by_step: bool = False
    """Switch phases on the global step count (E1 reference, X2) instead of the trial count."""
    total_steps: int = -1
    """Step schedule: stop at the first trial end after this many steps; -1: off."""
    replay_at_trial_end: bool = True
    """Run the replay phase after every trial (the paper)."""
    replay_states: BoolArray | None = None
    """Also replay on every arrival in these states (E1 reference: 23, X1)."""
    pretrain_actions: BoolArray | None = None
    """Moves of the pre-training walk (E1: non-bumping moves); default ``allowed``."""
    cdf: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        """Check shapes and precompute the transition CDF."""
        n_states = self.transition.shape[0]
        if self.rewards.shape[1:] != self.transition.shape:
            raise ValueError(f"rewards shape {self.rewards.shape} does not match the transitions")
        n_phases = self.rewards.shape[0]
        if self.trial_end_states.shape != (n_phases,) or self.phase_starts.shape != (n_phases,):
            raise ValueError("trial_end_states and phase_starts need one entry per reward phase")
        if self.phase_starts[0] != 0 or np.any(np.diff(self.phase_starts) <= 0):
            raise ValueError(f"phase_starts must start at 0 and increase: {self.phase_starts}")
        if not 0 <= self.start_state < n_states:
            raise ValueError(f"start state {self.start_state} out of range [0, {n_states})")
        object.__setattr__(self, "cdf", np.cumsum(self.transition, axis=-1))


@dataclass(frozen=True)
class Simulation:
    """What one individual did: per-trial arrays and the step log."""

    reward: FloatArray
    """Reward collected in each trial."""
    n_actions: IntArray
    """Actions (environment steps) of each trial."""
    replay_iterations: IntArray
    """Value updates of the replay phase(s) of each trial (MF: passes x buffer length, PS:
    backups)."""
    replay_repetitions: IntArray
    """MF passes or PS cycles in each trial's replay phase(s)."""
    phase: IntArray
    """Reward phase in force at the first step of each trial."""
    states: IntArray
    """Departure state of every step, all trials concatenated."""
    actions: IntArray
    """Action of every step."""
    next_states: IntArray
    """Arrival state of every step."""
    q_snapshots: FloatArray
    """Q after the replay phase of each requested trial, ``(K, S, A)``."""
    replay_counts: IntArray
    """Updates of each (s, a) during the replay phase of each requested trial, ``(K, S, A)``."""
    q_final: FloatArray
    """Q at the end."""

    @property
    def n_trials(self) -> int:
        """Number of trials run."""
        return int(self.n_actions.shape[0])

    def trajectory(self, trial: int) -> IntArray:
        """Visited states of one trial: every departure state, then the final arrival."""
        offsets = np.concatenate([[0], np.cumsum(self.n_actions)])
        lo, hi = offsets[trial], offsets[trial + 1]
        out: IntArray = np.concatenate([self.states[lo:hi], self.next_states[hi - 1 : hi]])
        return out


# --- compiled building blocks ------------------------------------------------------------------


@_jit
def _softmax_sample(q_row: FloatArray, allowed_row: BoolArray, beta: float, u: float) -> int:
    """Eq. 2 over the allowed actions, sampled by inverse CDF with one uniform draw ``u``."""
    n_actions = q_row.shape[0]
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


@_jit
def _sample_index(cdf_row: FloatArray, u: float) -> int:
    """Inverse CDF: the first index whose cumulative probability exceeds ``u * total``."""
    threshold = u * cdf_row[-1]
    for k in range(cdf_row.shape[0]):
        if threshold < cdf_row[k]:
            return k
    return int(cdf_row.shape[0] - 1)


@_jit
def _state_value(q: FloatArray, s: int) -> float:
    """``max_k Q(s, k)`` over all actions (both reference codes)."""
    best = q[s, 0]
    for k in range(1, q.shape[1]):
        best = max(best, q[s, k])
    return float(best)


@_jit
def _mb_backup(
    q: FloatArray,
    model: FloatArray,
    reward_sas: FloatArray,
    reward_sa: FloatArray,
    per_transition: bool,
    gamma: float,
    s: int,
    a: int,
) -> float:
    r"""Eq. 4: :math:`\sum_{s'} \hat T(s,a,s') [\hat R + \gamma \max_k Q(s',k)]`."""
    value = 0.0
    for s_next in range(model.shape[2]):
        p = model[s, a, s_next]
        if p > 0.0:
            r = reward_sas[s, a, s_next] if per_transition else reward_sa[s, a]
            value += p * (r + gamma * _state_value(q, s_next))
    return value


@_jit
def _pq_remove(pq_s: IntArray, pq_a: IntArray, pq_p: FloatArray, size: int, index: int) -> int:
    for k in range(index, size - 1):
        pq_s[k] = pq_s[k + 1]
        pq_a[k] = pq_a[k + 1]
        pq_p[k] = pq_p[k + 1]
    return size - 1


@_jit
def _pq_place(
    pq_s: IntArray, pq_a: IntArray, pq_p: FloatArray, size: int, s: int, a: int, p: float
) -> int:
    """Insert keeping ascending order; after any equal priorities, so it pops first (X18)."""
    position = size
    while position > 0 and pq_p[position - 1] > p:
        position -= 1
    for k in range(size, position, -1):
        pq_s[k] = pq_s[k - 1]
        pq_a[k] = pq_a[k - 1]
        pq_p[k] = pq_p[k - 1]
    pq_s[position] = s
    pq_a[position] = a
    pq_p[position] = p
    return size + 1


@_jit
def _pq_insert(
    pq_s: IntArray,
    pq_a: IntArray,
    pq_p: FloatArray,
    size: int,
    s: int,
    a: int,
    p: float,
    epsilon: float,
    evict_lowest: bool,
) -> int:
    """Queue (s, a) with priority p > epsilon: at most one entry per pair, capacity fixed."""
    if p <= epsilon:
        return size
    for k in range(size):
        if pq_s[k] == s and pq_a[k] == a:
            if p > pq_p[k]:
                size = _pq_remove(pq_s, pq_a, pq_p, size, k)
                return _pq_place(pq_s, pq_a, pq_p, size, s, a, p)
            return size
    if size < pq_s.shape[0]:
        return _pq_place(pq_s, pq_a, pq_p, size, s, a, p)
    if evict_lowest and p > pq_p[0]:
        size = _pq_remove(pq_s, pq_a, pq_p, size, 0)
        return _pq_place(pq_s, pq_a, pq_p, size, s, a, p)
    return size


@_jit
def _shuffle(order: IntArray, length: int, rng: np.random.Generator) -> None:
    """Fisher-Yates on ``order[:length]`` with one ``rng.random()`` per position."""
    for i in range(length - 1, 0, -1):
        j = int(rng.random() * (i + 1))
        order[i], order[j] = order[j], order[i]


@_jit
def _queue_predecessors(
    x: int,
    popped_priority: float,
    q: FloatArray,
    model: FloatArray,
    model_counts: FloatArray,
    reward_sas: FloatArray,
    reward_sa: FloatArray,
    pq_s: IntArray,
    pq_a: IntArray,
    pq_p: FloatArray,
    size: int,
    gamma: float,
    epsilon: float,
    rule_above_uniform: bool,
    priority_arrival: bool,
    per_transition: bool,
    shuffle: bool,
    evict_lowest: bool,
    rng: np.random.Generator,
) -> int:
    """Queue every (s'', a'') that leads to x, with the priority of the chosen rule."""
    n_states, n_actions, _ = model.shape
    threshold = 1.0 / n_states
    cand_s = np.empty(n_states * n_actions, dtype=np.int64)
    cand_a = np.empty(n_states * n_actions, dtype=np.int64)
    n_cand = 0
    for a in range(n_actions):
        for s in range(n_states):
            leads = model[s, a, x] > threshold if rule_above_uniform else model_counts[s, a, x] >= 1
            if leads:
                cand_s[n_cand] = s
                cand_a[n_cand] = a
                n_cand += 1
    order = np.arange(n_cand)
    if shuffle:
        _shuffle(order, n_cand, rng)
    for k in range(n_cand):
        s, a = cand_s[order[k]], cand_a[order[k]]
        error = abs(
            _mb_backup(q, model, reward_sas, reward_sa, per_transition, gamma, s, a) - q[s, a]
        )
        if error > 0.0:
            priority = popped_priority * model[s, a, x] if priority_arrival else error
            size = _pq_insert(pq_s, pq_a, pq_p, size, s, a, priority, epsilon, evict_lowest)
    return size


@_jit
def _mf_replay(
    q: FloatArray,
    buf_s: IntArray,
    buf_a: IntArray,
    buf_r: FloatArray,
    buf_n: IntArray,
    length: int,
    shuffled: bool,
    reshuffle_each_pass: bool,
    alpha: float,
    gamma: float,
    epsilon: float,
    stop_rule: int,
    fixed_repetitions: int,
    max_repetitions: int,
    counts: IntArray,
    record: bool,
    rng: np.random.Generator,
) -> int:
    """Passes of Eq. 1 over the buffer until a pass changes Q by less than epsilon.

    Returns the number of passes, or -1 if ``max_repetitions`` passes did not converge.
    """
    order = np.arange(length)
    if shuffled:
        _shuffle(order, length, rng)
    passes = 0
    while True:
        if fixed_repetitions == 0 and passes >= max_repetitions:
            return -1
        if shuffled and reshuffle_each_pass and passes > 0:
            _shuffle(order, length, rng)
        before = q.copy() if stop_rule == 0 else q[:1]
        abs_sum = 0.0
        signed_sum = 0.0
        for k in range(length):
            i = order[k]
            s, a = buf_s[i], buf_a[i]
            delta = alpha * (buf_r[i] + gamma * _state_value(q, buf_n[i]) - q[s, a])
            q[s, a] += delta
            abs_sum += abs(delta)
            signed_sum += delta
            if record:
                counts[s, a] += 1
        passes += 1
        if fixed_repetitions > 0:
            if passes >= fixed_repetitions:
                return passes
            continue
        if stop_rule == 0:
            change = np.sum(np.abs(q - before))
            if change < epsilon:
                return passes
        elif stop_rule == 1:
            if abs_sum < epsilon:
                return passes
        elif signed_sum <= epsilon:
            return passes


@_jit
def _ps_replay(
    q: FloatArray,
    model: FloatArray,
    model_counts: FloatArray,
    reward_sas: FloatArray,
    reward_sa: FloatArray,
    pq_s: IntArray,
    pq_a: IntArray,
    pq_p: FloatArray,
    size_in: int,
    cycle_length: int,
    gamma: float,
    epsilon: float,
    stop_rule: int,
    max_repetitions: int,
    reinsert: bool,
    only_if_changed: bool,
    rule_above_uniform: bool,
    priority_arrival: bool,
    per_transition: bool,
    shuffle: bool,
    evict_lowest: bool,
    counts: IntArray,
    record: bool,
    rng: np.random.Generator,
) -> tuple[int, int, int]:
    """Cycles of up to ``cycle_length`` prioritized backups; returns (backups, cycles, size).

    ``cycles`` is -1 when ``max_repetitions`` cycles did not meet the stop rule.
    """
    size = size_in
    backups = 0
    cycles = 0
    while True:
        if cycles >= max_repetitions:
            return backups, -1, size
        before = q.copy() if stop_rule == 0 else q[:1]
        signed_sum = 0.0
        for _ in range(cycle_length):
            if size == 0:
                break
            size -= 1
            s, a, popped = pq_s[size], pq_a[size], pq_p[size]
            new_value = _mb_backup(q, model, reward_sas, reward_sa, per_transition, gamma, s, a)
            delta = new_value - q[s, a]
            q[s, a] = new_value
            backups += 1
            signed_sum += delta
            if record:
                counts[s, a] += 1
            if reinsert:
                size = _pq_insert(pq_s, pq_a, pq_p, size, s, a, abs(delta), epsilon, evict_lowest)
            if abs(delta) > epsilon or not only_if_changed:
                size = _queue_predecessors(
                    s, popped, q, model, model_counts, reward_sas, reward_sa, pq_s, pq_a,
                    pq_p, size, gamma, epsilon, rule_above_uniform, priority_arrival,
                    per_transition, shuffle, evict_lowest, rng,
                )  # fmt: skip
        cycles += 1
        if stop_rule == 0:
            if np.sum(np.abs(q - before)) < epsilon:
                return backups, cycles, size
        elif stop_rule == 1:
            if size == 0:
                return backups, cycles, size
        elif signed_sum <= epsilon or size == 0:
            return backups, cycles, size


@_jit
def _grow(array: IntArray, needed: int) -> IntArray:
    if needed <= array.shape[0]:
        return array
    bigger = np.empty(max(needed, 2 * array.shape[0]), dtype=np.int64)
    bigger[: array.shape[0]] = array
    return bigger


@_jit
def _phase_at(phase_starts: IntArray, count: int) -> int:
    phase = 0
    for k in range(phase_starts.shape[0]):
        if count >= phase_starts[k]:
            phase = k
    return phase


@_jit
def _simulate_kernel(  # noqa: C901 - one individual's whole life, kept in one compiled loop
    agent_kind: int,
    transition_cdf: FloatArray,
    allowed: BoolArray,
    rewards: FloatArray,
    trial_end_states: IntArray,
    phase_starts: IntArray,
    phase_by_step: bool,
    start_state: int,
    n_trials: int,
    total_steps: int,
    replay_at_trial_end: bool,
    replay_states: BoolArray,
    pretrain_actions: BoolArray,
    real_params: FloatArray,
    int_params: IntArray,
    snapshot_trials: IntArray,
    rng: np.random.Generator,
) -> tuple[
    FloatArray, IntArray, IntArray, IntArray, IntArray, IntArray, IntArray, IntArray,
    FloatArray, IntArray, FloatArray, int, int, int,
]:  # fmt: skip
    alpha, gamma, beta, epsilon = real_params[0], real_params[1], real_params[2], real_params[3]
    buffer_size, mf_stop, ps_stop = int_params[0], int_params[1], int_params[2]
    max_repetitions, fixed_repetitions = int_params[3], int_params[4]
    shuffle_reference, reshuffle_each_pass = int_params[5] != 0, int_params[6] != 0
    ps_reinsert, rule_above_uniform = int_params[7] != 0, int_params[8] != 0
    priority_arrival, online_predecessors = int_params[9] != 0, int_params[10] != 0
    only_if_changed, shuffle_predecessors = int_params[11] != 0, int_params[12] != 0
    evict_lowest, per_transition = int_params[13] != 0, int_params[14] != 0
    model_uniform, pretrain_steps = int_params[15] != 0, int_params[16]
    pretrain_start, max_steps_per_trial = int_params[17], int_params[18]
    unbounded_tail = int_params[19] != 0

    n_states, n_actions, _ = transition_cdf.shape
    q = np.zeros((n_states, n_actions))
    # Model of the MB agent (Eq. 3, running form) and its reward model.
    model = np.full((n_states, n_actions, n_states), 1.0 / n_states if model_uniform else 0.0)
    model_counts = np.zeros((n_states, n_actions, n_states))
    visits = np.zeros((n_states, n_actions))
    reward_sas = np.zeros((n_states, n_actions, n_states))
    reward_sa = np.zeros((n_states, n_actions))
    # One entry per pair at most: an "unbounded" queue (X4) never holds more than S * A.
    pq_capacity = n_states * n_actions if unbounded_tail else buffer_size
    pq_s = np.zeros(pq_capacity, dtype=np.int64)
    pq_a = np.zeros(pq_capacity, dtype=np.int64)
    pq_p = np.zeros(pq_capacity)
    pq_size = 0
    # MF replay buffer, newest first (or the persisting shuffled order of X14).
    buf_s = np.zeros(buffer_size, dtype=np.int64)
    buf_a = np.zeros(buffer_size, dtype=np.int64)
    buf_n = np.zeros(buffer_size, dtype=np.int64)
    buf_r = np.zeros(buffer_size)
    tmp_s = np.zeros(buffer_size, dtype=np.int64)
    tmp_a = np.zeros(buffer_size, dtype=np.int64)
    tmp_n = np.zeros(buffer_size, dtype=np.int64)
    tmp_r = np.zeros(buffer_size)
    buf_len = 0

    trial_reward = np.zeros(n_trials)
    trial_actions = np.zeros(n_trials, dtype=np.int64)
    trial_replays = np.zeros(n_trials, dtype=np.int64)
    trial_repetitions = np.zeros(n_trials, dtype=np.int64)
    trial_phase = np.zeros(n_trials, dtype=np.int64)
    log_s = np.zeros(1024, dtype=np.int64)
    log_a = np.zeros(1024, dtype=np.int64)
    log_n = np.zeros(1024, dtype=np.int64)
    log_r = np.zeros(1024)
    n_snap = snapshot_trials.shape[0]
    q_snapshots = np.zeros((n_snap, n_states, n_actions))
    replay_counts = np.zeros((n_snap, n_states, n_actions), dtype=np.int64)
    dummy_counts = np.zeros((n_states, n_actions), dtype=np.int64)

    # Pre-training (E1 reference, X3): a random walk that trains only the model.
    s = pretrain_start
    for _ in range(pretrain_steps if agent_kind == 3 else 0):
        n_moves = 0
        for a in range(n_actions):
            if pretrain_actions[s, a]:
                n_moves += 1
        pick = int(rng.random() * n_moves)
        a = 0
        for b in range(n_actions):
            if pretrain_actions[s, b]:
                if pick == 0:
                    a = b
                    break
                pick -= 1
        s_next = _sample_index(transition_cdf[s, a], rng.random())
        visits[s, a] += 1.0
        model_counts[s, a, s_next] += 1.0
        for k in range(n_states):
            model[s, a, k] *= 1.0 - 1.0 / visits[s, a]
        model[s, a, s_next] += 1.0 / visits[s, a]
        s = s_next

    step = 0
    last_replay_step = 0
    n_done = 0
    error_code = 0
    error_trial = -1
    for trial in range(n_trials):
        snap = -1
        for k in range(n_snap):
            if snapshot_trials[k] == trial:
                snap = k
        record = snap >= 0
        counts = replay_counts[snap] if record else dummy_counts
        s = start_state
        phase = _phase_at(phase_starts, step if phase_by_step else trial)
        trial_phase[trial] = phase
        n_steps = 0
        while True:
            if phase_by_step:
                phase = _phase_at(phase_starts, step)
            a = _softmax_sample(q[s], allowed[s], beta, rng.random())
            s_next = _sample_index(transition_cdf[s, a], rng.random())
            r = rewards[phase, s, a, s_next]
            log_s = _grow(log_s, step + 1)
            log_a = _grow(log_a, step + 1)
            log_n = _grow(log_n, step + 1)
            if step + 1 > log_r.shape[0]:
                bigger = np.zeros(2 * log_r.shape[0])
                bigger[: log_r.shape[0]] = log_r
                log_r = bigger
            log_s[step], log_a[step], log_n[step], log_r[step] = s, a, s_next, r
            trial_reward[trial] += r
            if agent_kind == 3:
                visits[s, a] += 1.0
                model_counts[s, a, s_next] += 1.0
                for k in range(n_states):
                    model[s, a, k] *= 1.0 - 1.0 / visits[s, a]
                model[s, a, s_next] += 1.0 / visits[s, a]
                reward_sas[s, a, s_next] = r
                reward_sa[s, a] = r
                new_value = _mb_backup(q, model, reward_sas, reward_sa, per_transition, gamma, s, a)
                change = abs(new_value - q[s, a])
                q[s, a] = new_value
                pq_size = _pq_insert(pq_s, pq_a, pq_p, pq_size, s, a, change, epsilon, evict_lowest)
                if online_predecessors and change > epsilon:
                    pq_size = _queue_predecessors(
                        s, change, q, model, model_counts, reward_sas, reward_sa, pq_s, pq_a,
                        pq_p, pq_size, gamma, epsilon, rule_above_uniform, priority_arrival,
                        per_transition, shuffle_predecessors, evict_lowest, rng,
                    )  # fmt: skip
            else:
                q[s, a] += alpha * (r + gamma * _state_value(q, s_next) - q[s, a])
            step += 1
            n_steps += 1
            end = s_next == trial_end_states[phase]
            due = (end and replay_at_trial_end) or replay_states[s_next]
            if due and agent_kind != 0:
                # The replay phase: MF buffers take the transitions since the last replay.
                if agent_kind == 3:
                    if unbounded_tail:
                        # X4: the phase keeps only the N lowest entries (the front of the list)
                        pq_size = min(pq_size, buffer_size)
                    backups, cycles, pq_size = _ps_replay(
                        q, model, model_counts, reward_sas, reward_sa, pq_s, pq_a, pq_p,
                        pq_size, buffer_size, gamma, epsilon, ps_stop, max_repetitions, ps_reinsert,
                        only_if_changed, rule_above_uniform, priority_arrival, per_transition,
                        shuffle_predecessors, evict_lowest, counts, record, rng,
                    )  # fmt: skip
                    passes = cycles
                else:
                    n_new = min(step - last_replay_step, buffer_size)
                    keep = min(buf_len, buffer_size - n_new)
                    for k in range(n_new):
                        i = step - 1 - k
                        tmp_s[k], tmp_a[k], tmp_n[k], tmp_r[k] = (
                            log_s[i],
                            log_a[i],
                            log_n[i],
                            log_r[i],
                        )
                    for k in range(keep):
                        tmp_s[n_new + k], tmp_a[n_new + k] = buf_s[k], buf_a[k]
                        tmp_n[n_new + k], tmp_r[n_new + k] = buf_n[k], buf_r[k]
                    buf_len = n_new + keep
                    for k in range(buf_len):
                        buf_s[k], buf_a[k], buf_n[k], buf_r[k] = (
                            tmp_s[k],
                            tmp_a[k],
                            tmp_n[k],
                            tmp_r[k],
                        )
                    shuffled = agent_kind == 2
                    if shuffled and shuffle_reference:
                        order = np.arange(buf_len)
                        _shuffle(order, buf_len, rng)
                        for k in range(buf_len):
                            j = order[k]
                            buf_s[k], buf_a[k], buf_n[k], buf_r[k] = (
                                tmp_s[j],
                                tmp_a[j],
                                tmp_n[j],
                                tmp_r[j],
                            )
                        shuffled = False  # the buffer itself is now in its replay order
                    passes = _mf_replay(
                        q, buf_s, buf_a, buf_r, buf_n, buf_len, shuffled, reshuffle_each_pass,
                        alpha, gamma, epsilon, mf_stop, fixed_repetitions, max_repetitions,
                        counts, record, rng,
                    )  # fmt: skip
                    backups = passes * buf_len
                last_replay_step = step
                if passes < 0:
                    error_code = ERROR_REPLAY_CAP
                    error_trial = trial
                    break
                trial_replays[trial] += backups
                trial_repetitions[trial] += passes
            s = s_next
            if end:
                break
            if n_steps >= max_steps_per_trial:
                error_code = ERROR_TRIAL_TOO_LONG
                error_trial = trial
                break
        trial_actions[trial] = n_steps
        n_done = trial + 1
        if record:
            q_snapshots[snap] = q
        if error_code != 0:
            break
        if total_steps >= 0 and step >= total_steps:
            break
    return (
        trial_reward[:n_done], trial_actions[:n_done], trial_replays[:n_done],
        trial_repetitions[:n_done], trial_phase[:n_done], log_s[:step], log_a[:step],
        log_n[:step], q_snapshots, replay_counts, q, error_code, error_trial, step,
    )  # fmt: skip


class SimulationError(RuntimeError):
    """An individual's run broke a safety cap (a trial too long, a replay that never stops)."""


def _int_params(params: AgentParameters) -> IntArray:
    return np.array(
        [
            params.buffer_size,
            MF_STOP[params.mf_stop],
            PS_STOP[params.ps_stop],
            params.max_repetitions,
            params.fixed_repetitions,
            params.shuffle_reference,
            params.reshuffle_each_pass,
            params.ps_reinsert,
            params.ps_predecessor_rule == "above_uniform",
            params.ps_priority == "arrival",
            params.ps_online_predecessors,
            params.ps_predecessors_only_if_changed,
            params.ps_shuffle_predecessors,
            params.ps_evict_lowest,
            params.reward_per_transition,
            params.model_init_uniform,
            params.pretrain_steps,
            params.pretrain_start,
            params.max_steps_per_trial,
            params.ps_unbounded_tail,
        ],
        dtype=np.int64,
    )


def simulate(
    task: Task,
    agent: str,
    params: AgentParameters,
    rng: np.random.Generator,
    snapshot_trials: tuple[int, ...] = (),
    compiled: bool = True,
) -> Simulation:
    """Run one individual of one agent type through all trials of a task.

    Args:
        task: the environment, reward phases and replay locations.
        agent: one of :data:`AGENTS`.
        params: the agent parameters (Table 1 or 2 and the reference switches).
        rng: the individual's generator (its only source of randomness).
        snapshot_trials: 0-based trials after whose replay phase Q is saved (Figs 1A, 6).
        compiled: use the numba-compiled kernel (``False``: the same code as plain Python).

    Raises:
        ValueError: unknown agent name.
        SimulationError: a trial exceeded ``max_steps_per_trial`` steps, or a replay phase
            exceeded ``max_repetitions`` passes or cycles.
    """
    if agent not in AGENT_KIND:
        raise ValueError(f"unknown agent {agent!r}; valid agents: {list(AGENTS)}")
    n_states = task.transition.shape[0]
    replay_states = (
        task.replay_states if task.replay_states is not None else np.zeros(n_states, dtype=bool)
    )
    pretrain_actions = task.pretrain_actions if task.pretrain_actions is not None else task.allowed
    kernel: Callable[..., Any] = _simulate_kernel
    if not compiled:
        kernel = _simulate_kernel.py_func  # type: ignore[attr-defined]
    out = kernel(
        AGENT_KIND[agent],
        task.cdf,
        np.ascontiguousarray(task.allowed, dtype=np.bool_),
        np.ascontiguousarray(task.rewards, dtype=np.float64),
        np.ascontiguousarray(task.trial_end_states, dtype=np.int64),
        np.ascontiguousarray(task.phase_starts, dtype=np.int64),
        task.phase_by_step,
        task.start_state,
        task.n_trials,
        task.total_steps,
        task.replay_at_trial_end,
        np.ascontiguousarray(replay_states, dtype=np.bool_),
        np.ascontiguousarray(pretrain_actions, dtype=np.bool_),
        np.array([params.alpha, params.gamma, params.beta, params.epsilon]),
        _int_params(params),
        np.array(snapshot_trials, dtype=np.int64),
        rng,
    )
    (reward, n_actions, replays, repetitions, phase, states, actions, next_states) = out[:8]
    q_snapshots, replay_counts, q_final, error_code, error_trial, _ = out[8:]
    if error_code == ERROR_TRIAL_TOO_LONG:
        raise SimulationError(
            f"{agent}: trial {error_trial} exceeded max_steps_per_trial = "
            f"{params.max_steps_per_trial} steps (the agent never reached the end of the trial)"
        )
    if error_code == ERROR_REPLAY_CAP:
        raise SimulationError(
            f"{agent}: the replay phase of trial {error_trial} did not stop within "
            f"max_repetitions = {params.max_repetitions} passes/cycles"
        )
    return Simulation(
        reward=reward,
        n_actions=n_actions,
        replay_iterations=replays,
        replay_repetitions=repetitions,
        phase=phase,
        states=states,
        actions=actions,
        next_states=next_states,
        q_snapshots=q_snapshots,
        replay_counts=replay_counts,
        q_final=q_final,
    )


# --- helpers shared by the experiment modules -------------------------------------------------


def check_agents(agents: tuple[str, ...], where: str) -> None:
    """Raise a clear error for an unknown or repeated agent name."""
    unknown = [a for a in agents if a not in AGENT_KIND]
    if unknown or not agents or len(set(agents)) != len(agents):
        raise ValueError(
            f"{where}: agents must be distinct names from {list(AGENTS)}, got {list(agents)}"
        )


def individual_blocks(n_individuals: int, block_size: int) -> list[int]:
    """Indices of the blocks of ``block_size`` individuals that make the work units."""
    return list(range((n_individuals + block_size - 1) // block_size))


def block_members(block: int, block_size: int, n_individuals: int) -> range:
    """The individuals of one block."""
    return range(block * block_size, min((block + 1) * block_size, n_individuals))


def individual_rng(
    unit_seed: np.random.SeedSequence, identity: dict[str, str | int]
) -> np.random.Generator:
    """An individual's generator, from the run seed and its identity only.

    The unit's SeedSequence carries the run seed as its entropy; deriving each individual's
    stream from ``(run seed, identity)`` makes results independent of how individuals are
    grouped into units.
    """
    from neurorl.runner.units import unit_seed_sequence

    run_seed = unit_seed.entropy
    if not isinstance(run_seed, int):
        raise TypeError("the unit seed sequence must carry an integer run seed as its entropy")
    return np.random.default_rng(unit_seed_sequence(run_seed, identity))
