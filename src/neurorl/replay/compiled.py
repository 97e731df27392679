r"""The compiled trial loop of experiments 1 and 2 of Massi et al. (2022): the four agents in numba.

:func:`_simulate_kernel` (numba, ``cache=True``) runs one simulated individual's whole life: the
softmax decision (Eq. 2), the environment step, the Q-learning update (Eq. 1), the model-free
replay passes (:func:`_mf_replay`), the learned model (Eq. 3) and prioritized sweeping with the
Eq. 4 backup (:func:`_ps_replay`). It is the fast twin of the readable replay layer
(:mod:`neurorl.replay.model_free`, :mod:`neurorl.replay.model_based`) and of the generic agents
of :mod:`neurorl.agents`; ``tests/experiments/test_massi2022_kernel_equivalence.py`` runs both on
the same seeds, trial by trial. The rules themselves are not written here: the Q update, the
Eq. 4 term, the softmax draw, the inverse-CDF draw and the shuffle are the functions of
:mod:`neurorl.rules.scalar`, compiled into this kernel.

The agent's whole state lives in one :class:`AgentState` (the Q table, the model, the priority
queue, the replay buffer) and its parameters in one :class:`KernelParams`; each step of the
loop is a function of a few lines over them. Without numba the same functions run as plain
Python (``py_func``). Call the kernel through :func:`neurorl.experiments.massi2022_common.simulate`,
which checks the inputs and decodes the outputs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from neurorl.rules.scalar import (
    backup_term,
    inverse_cdf_index,
    q_learning_increment,
    shuffle_in_place,
    softmax_sample,
)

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

ERROR_TRIAL_TOO_LONG = 1
"""Kernel error code: a trial exceeded ``max_steps_per_trial`` steps."""
ERROR_REPLAY_CAP = 2
"""Kernel error code: a replay phase exceeded ``max_repetitions`` passes or cycles."""

MF_NO_REPLAY, MF_BACKWARD, MF_SHUFFLED, MB_PRIORITIZED_SWEEPING = 0, 1, 2, 3
"""Agent kinds, in the order of :data:`neurorl.experiments.massi2022_common.AGENTS`."""

QUEUE, BUFFER = 0, 1
"""Indices into :attr:`AgentState.sizes`: the priority queue's length, the MF buffer's length."""


class KernelParams(NamedTuple):
    """The agent's parameters (Tables 1-2) and the switches of the reference presets."""

    alpha: float
    """Learning rate of Eq. 1."""
    gamma: float
    """Discount."""
    beta: float
    """Softmax inverse temperature of Eq. 2."""
    epsilon: float
    """Replay stop threshold; prioritized-sweeping insertion threshold."""
    buffer_size: int
    """MF buffer size N; PS queue capacity (and cycle length)."""
    mf_stop: int
    """MF stop rule: 0 L1 change of Q over a pass, 1 sum of |dQ|, 2 signed sum of dQ."""
    ps_stop: int
    """PS stop rule: 0 L1 change over a cycle, 1 empty queue, 2 signed block sum or empty."""
    max_repetitions: int
    """Safety cap on passes / cycles of one phase."""
    fixed_repetitions: int
    """MF: exactly this many passes (0: until the stop rule)."""
    shuffle_reference: bool
    """MF shuffled: the E2 reference buffer (X14)."""
    reshuffle_each_pass: bool
    """MF shuffled: a new permutation every pass (X15)."""
    ps_reinsert: bool
    """Re-insert the popped pair with its new |Delta| (X5)."""
    rule_above_uniform: bool
    """Predecessors: T > 1/|S| (references, X6) instead of N >= 1 (paper)."""
    priority_arrival: bool
    """Predecessor priority p_popped * T (X19) instead of |Eq. 4 - Q|."""
    online_predecessors: bool
    """Queue predecessors after real steps too (E1)."""
    only_if_changed: bool
    """Search predecessors only when |Delta| > epsilon."""
    shuffle_predecessors: bool
    """Queue predecessors in random order (E2 reference)."""
    evict_lowest: bool
    """A full queue evicts its lowest entry for a higher one (X17)."""
    per_transition: bool
    """Reward model per (s, a, s') instead of per (s, a) (X16)."""
    model_uniform: bool
    """Unvisited model rows start uniform (E1 reference, X37)."""
    pretrain_steps: int
    """Random-walk steps that train only the model (E1 reference, X3)."""
    pretrain_start: int
    """Start state of the pre-training walk."""
    max_steps_per_trial: int
    """Safety cap on one trial."""
    unbounded_tail: bool
    """Unbounded queue of which each phase keeps the N lowest entries (E1 reference, X4)."""


@_jit
def _unpack_params(real_params: FloatArray, int_params: IntArray) -> KernelParams:
    """The :class:`KernelParams` from the two flat arrays that ``simulate`` passes in."""
    return KernelParams(
        real_params[0], real_params[1], real_params[2], real_params[3],
        int_params[0], int_params[1], int_params[2], int_params[3], int_params[4],
        int_params[5] != 0, int_params[6] != 0, int_params[7] != 0, int_params[8] != 0,
        int_params[9] != 0, int_params[10] != 0, int_params[11] != 0, int_params[12] != 0,
        int_params[13] != 0, int_params[14] != 0, int_params[15] != 0,
        int_params[16], int_params[17], int_params[18], int_params[19] != 0,
    )  # fmt: skip


class AgentState(NamedTuple):
    """Everything an agent learns and keeps, in one structure (arrays are updated in place)."""

    q: FloatArray
    """Q table ``(S, A)``."""
    model: FloatArray
    r"""MB transition model :math:`\hat T` ``(S, A, S)`` (Eq. 3, running form)."""
    model_counts: FloatArray
    """Observed counts ``N(s, a, s')`` (the paper's predecessor rule)."""
    visits: FloatArray
    """Visits of each pair ``(S, A)``."""
    reward_sas: FloatArray
    """Last reward per transition ``(S, A, S)``."""
    reward_sa: FloatArray
    """Last reward per pair ``(S, A)``."""
    pq_s: IntArray
    """Priority queue, ascending priority (the top is the last entry): states."""
    pq_a: IntArray
    """Priority queue: actions."""
    pq_p: FloatArray
    """Priority queue: priorities."""
    buf_s: IntArray
    """MF replay buffer, newest first (or the persisting shuffled order of X14): states."""
    buf_a: IntArray
    """MF buffer: actions."""
    buf_n: IntArray
    """MF buffer: next states."""
    buf_r: FloatArray
    """MF buffer: rewards."""
    tmp_s: IntArray
    """Scratch copy of the buffer while it is refilled: states."""
    tmp_a: IntArray
    """Scratch: actions."""
    tmp_n: IntArray
    """Scratch: next states."""
    tmp_r: FloatArray
    """Scratch: rewards."""
    sizes: IntArray
    """``sizes[QUEUE]``: entries in the queue; ``sizes[BUFFER]``: transitions in the buffer."""


@_jit
def new_agent_state(n_states: int, n_actions: int, params: KernelParams) -> AgentState:
    """A fresh agent: Q = 0, an empty (or uniform, X37) model, an empty queue and buffer."""
    n = params.buffer_size
    # One entry per pair at most: an "unbounded" queue (X4) never holds more than S * A.
    capacity = n_states * n_actions if params.unbounded_tail else n
    return AgentState(
        np.zeros((n_states, n_actions)),
        np.full((n_states, n_actions, n_states), 1.0 / n_states if params.model_uniform else 0.0),
        np.zeros((n_states, n_actions, n_states)),
        np.zeros((n_states, n_actions)),
        np.zeros((n_states, n_actions, n_states)),
        np.zeros((n_states, n_actions)),
        np.zeros(capacity, dtype=np.int64),
        np.zeros(capacity, dtype=np.int64),
        np.zeros(capacity),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.int64),
        np.zeros(n),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.int64),
        np.zeros(n, dtype=np.int64),
        np.zeros(n),
        np.zeros(2, dtype=np.int64),
    )


class ModelArrays(NamedTuple):
    """The arrays of an :class:`AgentState` that the Eq. 4 backup reads."""

    q: FloatArray
    model: FloatArray
    model_counts: FloatArray
    reward_sas: FloatArray
    reward_sa: FloatArray


class QueueArrays(NamedTuple):
    """The priority queue of an :class:`AgentState`."""

    pq_s: IntArray
    pq_a: IntArray
    pq_p: FloatArray
    sizes: IntArray


@_jit
def _model_arrays(st: AgentState) -> ModelArrays:
    return ModelArrays(st.q, st.model, st.model_counts, st.reward_sas, st.reward_sa)


@_jit
def _queue_arrays(st: AgentState) -> QueueArrays:
    return QueueArrays(st.pq_s, st.pq_a, st.pq_p, st.sizes)


# --- rules on the agent's state -----------------------------------------------------------------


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
    r"""Eq. 4: :math:`\sum_{s'} \hat T(s,a,s') [\hat R + \gamma \max_k Q(s',k)]`.

    It takes the arrays of the :class:`AgentState` it reads and two scalars rather than the
    structures: a call passes its arguments by value (each array with a reference-count
    update), and this runs for every candidate predecessor of every backup.
    """
    value = 0.0
    for s_next in range(model.shape[2]):
        p = model[s, a, s_next]
        if p > 0.0:
            r = reward_sas[s, a, s_next] if per_transition else reward_sa[s, a]
            value += backup_term(p, r, gamma, _state_value(q, s_next))
    return value


@_jit
def _learn_transition(st: AgentState, s: int, a: int, s_next: int) -> None:
    r"""Eq. 3 in running form: :math:`\hat T(s,a,\cdot) \leftarrow (1 - 1/n)\hat T + 1/n\,[s']`."""
    visits, model = st.visits, st.model
    visits[s, a] += 1.0
    st.model_counts[s, a, s_next] += 1.0
    for k in range(model.shape[2]):
        model[s, a, k] *= 1.0 - 1.0 / visits[s, a]
    model[s, a, s_next] += 1.0 / visits[s, a]


# --- the priority queue (one entry per pair, ascending, the top last) ---------------------------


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


# --- prioritized sweeping -------------------------------------------------------------------------


@_jit
def _queue_predecessors(
    model_state: ModelArrays,
    queue: QueueArrays,
    params: KernelParams,
    x: int,
    popped_priority: float,
    rng: np.random.Generator,
) -> None:
    """Queue every (s'', a'') that leads to x, with the priority of the chosen rule.

    Candidates are scanned action-major (``for a: for s:``), as both reference codes do; the
    order decides ties in the queue and, with shuffled predecessors, what the shuffle permutes.
    It takes the two parts of the :class:`AgentState` it uses (a call passes its arguments by
    value, and this runs after every backup).
    """
    q, model, model_counts, reward_sas, reward_sa = model_state
    n_states, n_actions, _ = model.shape
    threshold = 1.0 / n_states
    above_uniform = params.rule_above_uniform
    cand_s = np.empty(n_states * n_actions, dtype=np.int64)
    cand_a = np.empty(n_states * n_actions, dtype=np.int64)
    n_cand = 0
    for a in range(n_actions):
        for s in range(n_states):
            leads = model[s, a, x] > threshold if above_uniform else model_counts[s, a, x] >= 1
            if leads:
                cand_s[n_cand] = s
                cand_a[n_cand] = a
                n_cand += 1
    order = np.arange(n_cand)
    if params.shuffle_predecessors:
        shuffle_in_place(order, n_cand, rng)
    pq_s, pq_a, pq_p, sizes = queue
    size = sizes[QUEUE]  # a local while the loop runs: stores to an array are not free
    for k in range(n_cand):
        s, a = cand_s[order[k]], cand_a[order[k]]
        error = abs(
            _mb_backup(q, model, reward_sas, reward_sa, params.per_transition, params.gamma, s, a)
            - q[s, a]
        )
        if error > 0.0:
            priority = popped_priority * model[s, a, x] if params.priority_arrival else error
            size = _pq_insert(
                pq_s, pq_a, pq_p, size, s, a, priority, params.epsilon, params.evict_lowest
            )
    sizes[QUEUE] = size


@_jit
def _ps_stops(params: KernelParams, st: AgentState, before: FloatArray, signed_sum: float) -> bool:
    """The PS stop rule at the end of a cycle (see :attr:`KernelParams.ps_stop`)."""
    if params.ps_stop == 0:
        return bool(np.sum(np.abs(st.q - before)) < params.epsilon)
    if params.ps_stop == 1:
        return bool(st.sizes[QUEUE] == 0)
    return bool(signed_sum <= params.epsilon or st.sizes[QUEUE] == 0)


@_jit
def _ps_replay(
    st: AgentState,
    params: KernelParams,
    counts: IntArray,
    record: bool,
    rng: np.random.Generator,
) -> tuple[int, int]:
    """Cycles of up to N prioritized Eq. 4 backups; returns ``(backups, cycles)``.

    ``cycles`` is -1 when ``max_repetitions`` cycles did not meet the stop rule.
    """
    model_state, queue = _model_arrays(st), _queue_arrays(st)
    q, model, reward_sas, reward_sa = st.q, st.model, st.reward_sas, st.reward_sa
    pq_s, pq_a, pq_p, sizes = queue
    backups = 0
    cycles = 0
    while True:
        if cycles >= params.max_repetitions:
            return backups, -1
        before = q.copy() if params.ps_stop == 0 else q[:1]
        signed_sum = 0.0
        for _ in range(params.buffer_size):
            if sizes[QUEUE] == 0:
                break
            top = sizes[QUEUE] - 1  # pop the highest priority (the last entry)
            sizes[QUEUE] = top
            s, a, popped = pq_s[top], pq_a[top], pq_p[top]
            new_value = _mb_backup(
                q, model, reward_sas, reward_sa, params.per_transition, params.gamma, s, a
            )
            delta = new_value - q[s, a]
            q[s, a] = new_value
            backups += 1
            signed_sum += delta
            if record:
                counts[s, a] += 1
            if params.ps_reinsert:
                sizes[QUEUE] = _pq_insert(
                    pq_s, pq_a, pq_p, sizes[QUEUE], s, a, abs(delta), params.epsilon,
                    params.evict_lowest,
                )  # fmt: skip
            if abs(delta) > params.epsilon or not params.only_if_changed:
                _queue_predecessors(model_state, queue, params, s, popped, rng)
        cycles += 1
        if _ps_stops(params, st, before, signed_sum):
            return backups, cycles


# --- model-free replay ----------------------------------------------------------------------------


@_jit
def _mf_stops(params: KernelParams, change: float, abs_sum: float, signed_sum: float) -> bool:
    """The MF stop rule at the end of a pass (see :attr:`KernelParams.mf_stop`)."""
    if params.mf_stop == 0:
        return change < params.epsilon
    if params.mf_stop == 1:
        return abs_sum < params.epsilon
    return signed_sum <= params.epsilon


@_jit
def _mf_replay(
    st: AgentState,
    params: KernelParams,
    shuffled: bool,
    counts: IntArray,
    record: bool,
    rng: np.random.Generator,
) -> int:
    """Passes of Eq. 1 over the buffer until a pass meets the stop rule.

    Returns the number of passes, or -1 if ``max_repetitions`` passes did not converge.
    """
    length = st.sizes[BUFFER]
    q, buf_s, buf_a, buf_n, buf_r = st.q, st.buf_s, st.buf_a, st.buf_n, st.buf_r
    gamma, alpha = params.gamma, params.alpha
    order = np.arange(length)
    if shuffled:
        shuffle_in_place(order, length, rng)
    passes = 0
    while True:
        if params.fixed_repetitions == 0 and passes >= params.max_repetitions:
            return -1
        if shuffled and params.reshuffle_each_pass and passes > 0:
            shuffle_in_place(order, length, rng)
        before = q.copy() if params.mf_stop == 0 else q[:1]
        abs_sum = 0.0
        signed_sum = 0.0
        for k in range(length):
            i = order[k]
            s, a = buf_s[i], buf_a[i]
            v_next = _state_value(q, buf_n[i])
            delta = q_learning_increment(q[s, a], buf_r[i], gamma, v_next, False, alpha)
            q[s, a] += delta
            abs_sum += abs(delta)
            signed_sum += delta
            if record:
                counts[s, a] += 1
        passes += 1
        if params.fixed_repetitions > 0:
            if passes >= params.fixed_repetitions:
                return passes
            continue
        change = np.sum(np.abs(q - before)) if params.mf_stop == 0 else 0.0
        if _mf_stops(params, change, abs_sum, signed_sum):
            return passes


@_jit
def _refill_buffer(
    st: AgentState,
    params: KernelParams,
    log_s: IntArray,
    log_a: IntArray,
    log_n: IntArray,
    log_r: FloatArray,
    step: int,
    last_replay_step: int,
) -> None:
    """Put the transitions since the last replay, newest first, before the kept old ones (max N)."""
    n = params.buffer_size
    n_new = min(step - last_replay_step, n)
    keep = min(st.sizes[BUFFER], n - n_new)
    for k in range(n_new):
        i = step - 1 - k
        st.tmp_s[k], st.tmp_a[k], st.tmp_n[k], st.tmp_r[k] = log_s[i], log_a[i], log_n[i], log_r[i]
    for k in range(keep):
        st.tmp_s[n_new + k], st.tmp_a[n_new + k] = st.buf_s[k], st.buf_a[k]
        st.tmp_n[n_new + k], st.tmp_r[n_new + k] = st.buf_n[k], st.buf_r[k]
    length = n_new + keep
    st.sizes[BUFFER] = length
    for k in range(length):
        st.buf_s[k], st.buf_a[k], st.buf_n[k], st.buf_r[k] = (
            st.tmp_s[k], st.tmp_a[k], st.tmp_n[k], st.tmp_r[k]
        )  # fmt: skip


@_jit
def _shuffle_reference_buffer(st: AgentState, rng: np.random.Generator) -> None:
    """X14: the buffer itself is stored in its shuffled replay order (which persists)."""
    length = st.sizes[BUFFER]
    order = np.arange(length)
    shuffle_in_place(order, length, rng)
    for k in range(length):
        j = order[k]
        st.buf_s[k], st.buf_a[k], st.buf_n[k], st.buf_r[k] = (
            st.tmp_s[j], st.tmp_a[j], st.tmp_n[j], st.tmp_r[j]
        )  # fmt: skip


# --- one individual's life --------------------------------------------------------------------


@_jit
def _pretrain(
    st: AgentState,
    params: KernelParams,
    transition_cdf: FloatArray,
    pretrain_actions: BoolArray,
    rng: np.random.Generator,
) -> None:
    """E1 reference (X3): a uniform random walk over ``pretrain_actions`` that trains the model."""
    n_actions = pretrain_actions.shape[1]
    s = params.pretrain_start
    for _ in range(params.pretrain_steps):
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
        s_next = inverse_cdf_index(transition_cdf[s, a], rng.random())
        _learn_transition(st, s, a, s_next)
        s = s_next


@_jit
def _mb_real_step(
    st: AgentState,
    params: KernelParams,
    s: int,
    a: int,
    r: float,
    s_next: int,
    rng: np.random.Generator,
) -> None:
    """The MB agent's real step: model (Eq. 3), one online Eq. 4 backup, queue |Delta Q|."""
    q, model, reward_sas, reward_sa = st.q, st.model, st.reward_sas, st.reward_sa
    _learn_transition(st, s, a, s_next)
    reward_sas[s, a, s_next] = r
    reward_sa[s, a] = r
    new_value = _mb_backup(
        q, model, reward_sas, reward_sa, params.per_transition, params.gamma, s, a
    )
    change = abs(new_value - q[s, a])
    q[s, a] = new_value
    st.sizes[QUEUE] = _pq_insert(
        st.pq_s, st.pq_a, st.pq_p, st.sizes[QUEUE], s, a, change, params.epsilon,
        params.evict_lowest,
    )  # fmt: skip
    if params.online_predecessors and change > params.epsilon:
        _queue_predecessors(_model_arrays(st), _queue_arrays(st), params, s, change, rng)


@_jit
def _replay_phase(
    st: AgentState,
    params: KernelParams,
    agent_kind: int,
    log_s: IntArray,
    log_a: IntArray,
    log_n: IntArray,
    log_r: FloatArray,
    step: int,
    last_replay_step: int,
    counts: IntArray,
    record: bool,
    rng: np.random.Generator,
) -> tuple[int, int]:
    """One replay phase; returns ``(backups, passes)``, passes -1 when the cap was hit."""
    if agent_kind == MB_PRIORITIZED_SWEEPING:
        if params.unbounded_tail:  # X4: the phase keeps only the N lowest entries
            st.sizes[QUEUE] = min(st.sizes[QUEUE], params.buffer_size)
        return _ps_replay(st, params, counts, record, rng)
    # The MF buffers take the transitions since the last replay.
    _refill_buffer(st, params, log_s, log_a, log_n, log_r, step, last_replay_step)
    shuffled = agent_kind == MF_SHUFFLED
    if shuffled and params.shuffle_reference:
        _shuffle_reference_buffer(st, rng)
        shuffled = False  # the buffer itself is now in its replay order
    passes = _mf_replay(st, params, shuffled, counts, record, rng)
    return passes * st.sizes[BUFFER], passes


@_jit
def _grow(array: IntArray, needed: int) -> IntArray:
    if needed <= array.shape[0]:
        return array
    bigger = np.empty(max(needed, 2 * array.shape[0]), dtype=np.int64)
    bigger[: array.shape[0]] = array
    return bigger


@_jit
def _grow_float(array: FloatArray, needed: int) -> FloatArray:
    if needed <= array.shape[0]:
        return array
    bigger = np.zeros(2 * array.shape[0])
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
def _snapshot_index(snapshot_trials: IntArray, trial: int) -> int:
    """Index of ``trial`` in ``snapshot_trials`` (the last one if repeated), -1 if absent."""
    snap = -1
    for k in range(snapshot_trials.shape[0]):
        if snapshot_trials[k] == trial:
            snap = k
    return snap


@_jit
def _simulate_kernel(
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
    """One individual's trials: decide (Eq. 2), step, learn (Eq. 1 or Eqs. 3-4), maybe replay."""
    params = _unpack_params(real_params, int_params)
    n_states, n_actions, _ = transition_cdf.shape
    st = new_agent_state(n_states, n_actions, params)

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

    if agent_kind == MB_PRIORITIZED_SWEEPING:
        _pretrain(st, params, transition_cdf, pretrain_actions, rng)

    q = st.q
    step = 0
    last_replay_step = 0
    n_done = 0
    error_code = 0
    error_trial = -1
    for trial in range(n_trials):
        snap = _snapshot_index(snapshot_trials, trial)
        record = snap >= 0
        counts = replay_counts[snap] if record else dummy_counts
        s = start_state
        phase = _phase_at(phase_starts, step if phase_by_step else trial)
        trial_phase[trial] = phase
        n_steps = 0
        while True:
            if phase_by_step:
                phase = _phase_at(phase_starts, step)
            a = softmax_sample(q[s], allowed[s], params.beta, rng.random())
            s_next = inverse_cdf_index(transition_cdf[s, a], rng.random())
            r = rewards[phase, s, a, s_next]
            log_s = _grow(log_s, step + 1)
            log_a = _grow(log_a, step + 1)
            log_n = _grow(log_n, step + 1)
            log_r = _grow_float(log_r, step + 1)
            log_s[step], log_a[step], log_n[step], log_r[step] = s, a, s_next, r
            trial_reward[trial] += r
            if agent_kind == MB_PRIORITIZED_SWEEPING:
                _mb_real_step(st, params, s, a, r, s_next, rng)
            else:
                v_next = _state_value(q, s_next)
                q[s, a] += q_learning_increment(
                    q[s, a], r, params.gamma, v_next, False, params.alpha
                )
            step += 1
            n_steps += 1
            end = s_next == trial_end_states[phase]
            due = (end and replay_at_trial_end) or replay_states[s_next]
            if due and agent_kind != MF_NO_REPLAY:
                backups, passes = _replay_phase(
                    st, params, agent_kind, log_s, log_a, log_n, log_r, step, last_replay_step,
                    counts, record, rng,
                )  # fmt: skip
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
            if n_steps >= params.max_steps_per_trial:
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
