"""A tabular MDP defined entirely by data, as a Gymnasium environment.

The model is exposed in two forms: dense numpy arrays for vectorised
planners, ``transition`` ``(S, A, S')`` and ``reward`` ``(S, A, S')``, and Gymnasium's toy-text
``P[s][a] -> [(prob, s', r, terminated)]`` for compatibility.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

PROBABILITY_TOLERANCE = 1e-6


class MDPValidationError(ValueError):
    """An MDP's data are inconsistent; the message names the offending state and action."""


def as_reward_tensor(reward: ArrayLike, n_states: int, n_actions: int) -> FloatArray:
    """Broadcast a reward given per ``s'`` ``(S,)``, per ``(s, a)`` or per ``(s, a, s')``.

    A vector of length S is the reward for *entering* each state; ``(S, A)`` is the reward of
    taking ``a`` in ``s`` whatever the outcome; ``(S, A, S)`` is the full form.
    """
    r = np.asarray(reward, dtype=np.float64)
    if r.shape == (n_states,):
        return np.broadcast_to(r[None, None, :], (n_states, n_actions, n_states)).copy()
    if r.shape == (n_states, n_actions):
        return np.broadcast_to(r[:, :, None], (n_states, n_actions, n_states)).copy()
    if r.shape == (n_states, n_actions, n_states):
        return r.copy()
    raise MDPValidationError(
        f"reward has shape {r.shape}; expected ({n_states},), ({n_states}, {n_actions}) "
        f"or ({n_states}, {n_actions}, {n_states})"
    )


@dataclass(frozen=True)
class RewardSchedule:
    """Rewards that change during a run, as when the papers move the goal.

    ``phases`` is a sequence of ``(start, reward)``: from episode (or step, see ``unit``)
    ``start`` on, ``reward`` (any shape accepted by :func:`as_reward_tensor`) is in force. The
    first phase must start at 0.

    Example: the multiple T-maze rewards the left arm for trials 0-99 and the right arm from 100:
    ``RewardSchedule(((0, r_left), (100, r_right)))``.
    """

    phases: tuple[tuple[int, Any], ...]
    unit: Literal["episode", "step"] = "episode"

    def __post_init__(self) -> None:
        starts = [start for start, _ in self.phases]
        if not starts or starts[0] != 0:
            raise MDPValidationError("a reward schedule's first phase must start at 0")
        if any(b <= a for a, b in itertools.pairwise(starts)):
            raise MDPValidationError(f"reward phases must start in increasing order, got {starts}")
        if self.unit not in ("episode", "step"):
            raise MDPValidationError(f"unit must be 'episode' or 'step', got {self.unit!r}")

    def phase_index(self, count: int) -> int:
        """Index of the phase in force at episode/step ``count``."""
        starts = np.array([start for start, _ in self.phases])
        return int(np.searchsorted(starts, count, side="right") - 1)


@dataclass
class _Counters:
    episode: int = -1
    step: int = 0
    phase: int = field(default=0)


class TabularMDP(gym.Env[np.int64, np.int64]):
    """A finite MDP given by a transition tensor, rewards, starts, terminals and allowed actions.

    ## Description
    States and actions are integers. Taking action ``a`` in state ``s`` leads to ``s'`` with
    probability ``transition[s, a, s']`` and yields ``reward[s, a, s']``. An episode ends when a
    terminal state is entered (``terminated``); time limits are left to Gymnasium's
    ``TimeLimit`` wrapper (``truncated``). Continuing tasks simply have no terminal states.

    ## Action Space
    ``Discrete(n_actions)``. ``allowed_actions[s]`` says which actions may be taken in ``s``;
    taking a disallowed action raises ``ValueError``. The mask of the current state is in
    ``info["action_mask"]`` (int8, Gymnasium's convention).

    ## Observation Space
    ``Discrete(n_states)``: the state index.

    ## Starting State
    Drawn from ``start_distribution`` at every reset.

    ## Rewards
    ``reward[s, a, s']``, or the current phase of ``reward_schedule`` when one is given.

    ## Episode End
    Entering a state of ``terminal_states``.

    ## Arguments
    ``transition`` ``(S, A, S)``; ``reward`` ``(S,)``, ``(S, A)`` or ``(S, A, S)``;
    ``start_distribution`` ``(S,)`` or a state index; ``terminal_states`` (indices);
    ``allowed_actions`` boolean ``(S, A)``; ``reward_schedule``; ``state_labels`` (names for
    plots, e.g. the 1-based ids of MATLAB data); ``name``.

    ## Version History
    * v0: initial version.
    """

    metadata: dict[str, Any] = {"render_modes": ["ansi"]}  # noqa: RUF012

    def __init__(
        self,
        transition: ArrayLike,
        reward: ArrayLike | None = None,
        start_distribution: ArrayLike | int = 0,
        terminal_states: Sequence[int] | ArrayLike = (),
        allowed_actions: ArrayLike | None = None,
        reward_schedule: RewardSchedule | None = None,
        state_labels: Sequence[str] | None = None,
        name: str = "tabular-mdp",
        render_mode: str | None = None,
    ) -> None:
        p = np.asarray(transition, dtype=np.float64)
        if p.ndim != 3 or p.shape[0] != p.shape[2]:
            raise MDPValidationError(f"{name}: transition must have shape (S, A, S), got {p.shape}")
        n_states, n_actions, _ = p.shape
        self.name = name
        self.n_states = n_states
        self.n_actions = n_actions
        self.allowed_actions: BoolArray = _validate_allowed(
            allowed_actions, n_states, n_actions, name
        )
        _validate_transition(p, self.allowed_actions, name)
        self.transition: FloatArray = p
        self.terminal: BoolArray = _terminal_mask(terminal_states, n_states, name)
        self.start_distribution: FloatArray = _start_distribution(
            start_distribution, n_states, name
        )
        if reward_schedule is None:
            base = np.zeros(n_states) if reward is None else reward
            reward_schedule = RewardSchedule(((0, base),))
        elif reward is not None:
            raise MDPValidationError(f"{name}: give either reward or reward_schedule, not both")
        self.reward_schedule = reward_schedule
        self._phase_rewards = [
            as_reward_tensor(r, n_states, n_actions) for _, r in reward_schedule.phases
        ]
        for k, r in enumerate(self._phase_rewards):
            if not np.all(np.isfinite(r)):
                raise MDPValidationError(f"{name}: reward phase {k} contains NaN or inf")
        self.state_labels = (
            list(state_labels) if state_labels is not None else [str(s) for s in range(n_states)]
        )
        if len(self.state_labels) != n_states:
            raise MDPValidationError(
                f"{name}: {len(self.state_labels)} state labels for {n_states} states"
            )
        self._cdf = np.cumsum(p, axis=-1)
        self.observation_space = spaces.Discrete(n_states)
        self.action_space = spaces.Discrete(n_actions)
        self.render_mode = render_mode
        self._counters = _Counters()
        self._state: int | None = None

    # -- the model as data -------------------------------------------------------------------
    @property
    def reward(self) -> FloatArray:
        """The reward tensor ``(S, A, S)`` of the phase currently in force."""
        return self._phase_rewards[self._counters.phase]

    def reward_for_phase(self, phase: int) -> FloatArray:
        """The reward tensor ``(S, A, S)`` of phase ``phase`` of the schedule."""
        return self._phase_rewards[phase]

    @property
    def expected_reward(self) -> FloatArray:
        """``R(s, a) = sum_s' P(s'|s,a) r(s,a,s')`` for the current phase, shape ``(S, A)``."""
        expected: FloatArray = np.einsum("ijk,ijk->ij", self.transition, self.reward)
        return expected

    @property
    def P(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:
        """Gymnasium toy-text form ``P[s][a] = [(prob, s', r, terminated), ...]``."""
        table: dict[int, dict[int, list[tuple[float, int, float, bool]]]] = {}
        for s in range(self.n_states):
            table[s] = {}
            for a in np.flatnonzero(self.allowed_actions[s]):
                outcomes = np.flatnonzero(self.transition[s, a] > 0)
                table[s][int(a)] = [
                    (
                        float(self.transition[s, a, s2]),
                        int(s2),
                        float(self.reward[s, a, s2]),
                        bool(self.terminal[s2]),
                    )
                    for s2 in outcomes
                ]
        return table

    # -- phases of the reward schedule ---------------------------------------------------------
    @property
    def phase(self) -> int:
        """Index of the reward phase in force."""
        return self._counters.phase

    def set_phase(self, phase: int) -> None:
        """Force a reward phase (e.g. to start a run in the second phase)."""
        if not 0 <= phase < len(self._phase_rewards):
            raise ValueError(
                f"{self.name}: phase {phase} out of range [0, {len(self._phase_rewards)})"
            )
        self._counters.phase = phase

    def _update_phase(self) -> None:
        sched = self.reward_schedule
        count = self._counters.episode if sched.unit == "episode" else self._counters.step
        self._counters.phase = sched.phase_index(max(count, 0))

    # -- Gymnasium API -----------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        """Start an episode; ``options={"state": s}`` starts it in ``s``."""
        super().reset(seed=seed)
        if seed is not None:
            # Seed the action space too, so that code sampling it (Gymnasium's env checker, random
            # baselines) is reproducible; sample with ``mask=info["action_mask"]`` where some
            # actions are not allowed.
            self.action_space.seed(seed)
        self._counters.episode += 1
        self._update_phase()
        if options and "state" in options:
            start = int(options["state"])
            self._check_state(start)
        else:
            start = int(self.np_random.choice(self.n_states, p=self.start_distribution))
        self._state = start
        return np.int64(start), self._info(start)

    def step(self, action: np.int64 | int) -> tuple[np.int64, float, bool, bool, dict[str, Any]]:
        """Take ``action`` in the current state."""
        if self._state is None:
            raise RuntimeError(f"{self.name}: call reset() before step()")
        s, a = self._state, int(action)
        if not 0 <= a < self.n_actions:
            raise ValueError(f"{self.name}: action {a} out of range [0, {self.n_actions})")
        if not self.allowed_actions[s, a]:
            allowed = np.flatnonzero(self.allowed_actions[s]).tolist()
            raise ValueError(
                f"{self.name}: action {a} is not allowed in state {s}; allowed: {allowed}"
            )
        u = self.np_random.random()
        s_next = int(
            min(
                np.searchsorted(self._cdf[s, a], u * self._cdf[s, a, -1], side="right"),
                self.n_states - 1,
            )
        )
        r = float(self.reward[s, a, s_next])
        self._counters.step += 1
        if self.reward_schedule.unit == "step":
            self._update_phase()
        self._state = s_next
        return np.int64(s_next), r, bool(self.terminal[s_next]), False, self._info(s_next)

    def render(self) -> str | None:
        """Return the current state as text (``ansi`` mode)."""
        if self.render_mode != "ansi":
            return None
        label = "-" if self._state is None else self.state_labels[self._state]
        return f"{self.name}: state {label}\n"

    def _info(self, s: int) -> dict[str, Any]:
        return {"action_mask": self.allowed_actions[s].astype(np.int8), "phase": self.phase}

    def _check_state(self, s: int) -> None:
        if not 0 <= s < self.n_states:
            raise ValueError(f"{self.name}: state {s} out of range [0, {self.n_states})")

    # -- fast path for many agents ---------------------------------------------------------------
    def sample_next_states(
        self, states: ArrayLike, actions: ArrayLike, rng: np.random.Generator
    ) -> NDArray[np.intp]:
        """Sample ``s'`` for a batch of ``(s, a)`` pairs with one uniform draw each.

        This bypasses the Gymnasium bookkeeping so that hundreds of simulated individuals can
        step together; the distribution is the same as :meth:`step`'s.
        """
        s = np.asarray(states, dtype=np.intp)
        a = np.asarray(actions, dtype=np.intp)
        cdf = self._cdf[s, a]
        u = rng.random(s.shape) * cdf[..., -1]
        nxt: NDArray[np.intp] = np.minimum(np.sum(cdf <= u[..., None], axis=-1), self.n_states - 1)
        return nxt


def _validate_allowed(
    allowed_actions: ArrayLike | None, n_states: int, n_actions: int, name: str
) -> BoolArray:
    if allowed_actions is None:
        return np.ones((n_states, n_actions), dtype=bool)
    allowed = np.asarray(allowed_actions, dtype=bool)
    if allowed.shape != (n_states, n_actions):
        raise MDPValidationError(
            f"{name}: allowed_actions has shape {allowed.shape}, expected {(n_states, n_actions)}"
        )
    return allowed.copy()


def _validate_transition(p: FloatArray, allowed: BoolArray, name: str) -> None:
    if not np.all(np.isfinite(p)):
        s, a, s2 = np.argwhere(~np.isfinite(p))[0]
        raise MDPValidationError(f"{name}: transition[{s}, {a}, {s2}] is not finite")
    bad = np.argwhere((p < 0) | (p > 1))
    if bad.size:
        s, a, s2 = bad[0]
        raise MDPValidationError(
            f"{name}: transition[{s}, {a}, {s2}] = {p[s, a, s2]} is not a probability in [0, 1]"
        )
    sums = p.sum(axis=-1)
    wrong = np.argwhere(allowed & (np.abs(sums - 1.0) > PROBABILITY_TOLERANCE))
    if wrong.size:
        s, a = wrong[0]
        raise MDPValidationError(
            f"{name}: transition probabilities from state {s} under action {a} sum to "
            f"{sums[s, a]:.6g}, not 1 (tolerance {PROBABILITY_TOLERANCE})"
        )
    no_action = np.flatnonzero(~allowed.any(axis=1))
    if no_action.size:
        raise MDPValidationError(f"{name}: state {no_action[0]} has no allowed action")


def _terminal_mask(
    terminal_states: Sequence[int] | ArrayLike, n_states: int, name: str
) -> BoolArray:
    arr = np.asarray(terminal_states)
    if arr.dtype == bool:
        if arr.shape != (n_states,):
            raise MDPValidationError(
                f"{name}: terminal mask has shape {arr.shape}, need ({n_states},)"
            )
        return arr.copy()
    mask = np.zeros(n_states, dtype=bool)
    for s in arr.astype(int).ravel():
        if not 0 <= s < n_states:
            raise MDPValidationError(f"{name}: terminal state {s} out of range [0, {n_states})")
        mask[s] = True
    return mask


def _start_distribution(start: ArrayLike | int, n_states: int, name: str) -> FloatArray:
    arr = np.asarray(start, dtype=np.float64)
    if arr.ndim == 0:
        s = int(arr)
        if not 0 <= s < n_states:
            raise MDPValidationError(f"{name}: start state {s} out of range [0, {n_states})")
        dist = np.zeros(n_states)
        dist[s] = 1.0
        return dist
    if arr.shape != (n_states,):
        raise MDPValidationError(
            f"{name}: start distribution has shape {arr.shape}, need ({n_states},)"
        )
    if np.any(arr < 0) or abs(arr.sum() - 1.0) > PROBABILITY_TOLERANCE:
        raise MDPValidationError(f"{name}: start distribution must be non-negative and sum to 1")
    normalised: FloatArray = arr / arr.sum()
    return normalised
