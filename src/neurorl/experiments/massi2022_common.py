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
(numba, ``cache=True``; the kernel is in :mod:`neurorl.replay.compiled`): the
paper's 80,000 agent-trials of experiment 2 take seconds instead of the reference code's minutes. Without numba the same code runs as plain Python (slow but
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
from typing import Any, Literal

import numpy as np

from neurorl.replay.compiled import (
    ERROR_REPLAY_CAP,
    ERROR_TRIAL_TOO_LONG,
    BoolArray,
    FloatArray,
    IntArray,
    _simulate_kernel,
)
from neurorl.replay.compiled import (
    HAVE_NUMBA as HAVE_NUMBA,  # re-exported: whether the kernel is compiled
)

AGENTS = ("mf-no-replay", "mf-backward", "mf-shuffled", "mb-prioritized-sweeping")
"""The four agents of Tables 1 and 2, in the paper's order."""

AGENT_KIND = {name: k for k, name in enumerate(AGENTS)}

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
