r"""The compiled trial loop of :mod:`neurorl.experiments.massi2022_common` (Massi et al. 2022, E1-E2).

One simulated individual's whole life runs in :func:`_simulate_kernel` (numba, ``cache=True``):
the softmax decision (Eq. 2), the environment step, the Q-learning update (Eq. 1), the MF replay
passes (:func:`_mf_replay`), the learned model (Eq. 3) and prioritized sweeping with the Eq. 4
backup (:func:`_ps_replay`). Without numba the same functions run as plain Python (``py_func``),
which the tests compare with the compiled kernel. Call it through
:func:`neurorl.experiments.massi2022_common.simulate`, which checks the inputs and decodes the
outputs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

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

ERROR_TRIAL_TOO_LONG = 1
"""Kernel error code: a trial exceeded ``max_steps_per_trial`` steps."""
ERROR_REPLAY_CAP = 2
"""Kernel error code: a replay phase exceeded ``max_repetitions`` passes or cycles."""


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
