r"""Generic agents with replay or model-based planning (Massi et al. 2022; Sutton 1990).

* :class:`QReplayAgent` -- Q-learning (Eq. 1) with a pluggable model-free replay strategy,
  trigger, stop criterion and budget: the MF no-replay, MF backward, MF shuffled agents of E1/E2
  and the MF expert of E3; with ``replay="dyna"`` it is Dyna-Q.
* :class:`ModelBasedAgent` -- a learned :class:`~neurorl.models.WorldModel`, optional online
  Eq. 4 backup, and prioritized sweeping (E1/E2 MB agent) or value iteration with the Bellman
  residual criterion (E3 MB expert).
* :class:`DynaQAgent` -- Dyna-Q with ``n`` planning steps after every real step.

All implement :class:`~neurorl.agents.Agent` and :class:`~neurorl.agents.Planner`. Decisions
use the softmax of Eq. 2, :math:`P(a|s) \propto \exp(\beta Q(s,a))` over the allowed actions,
sampled with one uniform draw and the inverse CDF (the same draws as
:func:`neurorl.rules.sample_categorical`).

Lower-level use (meta-controllers, custom loops): :meth:`~QReplayAgent.observe` learns from one
transition without acting; :meth:`~QReplayAgent.plan` runs one replay phase (its budget is
``min(budget, config.budget)``); :meth:`~QReplayAgent.policy` and :meth:`~QReplayAgent.act`
decide; ``agent.values`` is the live :class:`~neurorl.replay.ValueTable` (``values.fill_state(g,
0.0)`` resets a goal, as E3 does) and ``agent.q`` a numpy copy.

Cost: ``metrics()`` returns the episode's totals (``replay/backups``, ``replay/seconds``,
``replay/phases``, ``replay/passes``, ``train/online_updates``, ``train/steps``), and
``phase_costs`` lists the :class:`~neurorl.replay.ReplayCost` of every phase of the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.models import Estimate, Prior, RewardKind, WindowMode, WorldModel
from neurorl.replay import (
    NO_REPLAY,
    BackwardReplay,
    DynaPlanning,
    EpisodicMemory,
    PrioritizedReplay,
    PrioritizedSweeping,
    ReplayCost,
    ReplayStrategy,
    ShuffledReplay,
    StopConfig,
    StopCriterion,
    Transition,
    Trigger,
    UniformReplay,
    ValueIterationSweep,
    ValueTable,
    build_stop,
)
from neurorl.replay.model_based import PriorityRule
from neurorl.replay.priority import FullPolicy, TieOrder
from neurorl.rules import softmax_probabilities

FloatArray = NDArray[np.float64]
MFReplay = Literal["none", "backward", "shuffled", "uniform", "prioritized", "dyna"]


def _check_unit(name: str, value: float, low_open: bool = False) -> None:
    ok = (0.0 < value <= 1.0) if low_open else (0.0 <= value <= 1.0)
    if not ok:
        raise ValueError(f"{name} must lie in {'(0, 1]' if low_open else '[0, 1]'}, got {value}")


def _check_budget(budget: int | None, where: str) -> None:
    if budget is not None and budget < 0:
        raise ValueError(f"{where}: budget must be >= 0 backups or None, got {budget}")


@dataclass(frozen=True, slots=True)
class QReplayConfig:
    """Q-learning with model-free replay (defaults: Massi et al. 2022 Table 1, MF backward)."""

    alpha: float = 0.2
    """Learning rate of Eq. 1, online and in replay (Table 1: 0.2; Table 2: 0.8; Table 3: 0.6)."""
    gamma: float = 0.99
    """Discount factor (Table 1: 0.99; Table 2: 0.9; Table 3: 0.9)."""
    beta: float = 3.0
    """Softmax inverse temperature of Eq. 2 (Table 1: 3; Table 2: 15; Table 3: 50)."""
    initial_value: float = 0.0
    """Initial Q (E3 reference: 1)."""
    replay: MFReplay = "backward"
    """``none``, ``backward``, ``shuffled``, ``uniform`` (with replacement), ``prioritized``
    (by |RPE|) or ``dyna`` (Dyna-Q planning on a learned model)."""
    buffer_size: int = 54
    """Episodic memory size N (Table 1: 54; Table 2: 90; Table 3 R_tw: 100)."""
    reshuffle_each_pass: bool = False
    """``shuffled`` only: new permutation every pass (X15/X29); default once per phase."""
    shuffle_buffer: Literal["latest", "reference"] = "latest"
    """``shuffled`` only: ``reference`` reproduces the E2 reference buffer (X14)."""
    priority_threshold: float = 0.001
    """``prioritized`` only: |RPE| at or below this is not queued."""
    trigger: Trigger = field(default_factory=Trigger)
    """When replay runs (default: end of trial, the paper)."""
    stop: StopConfig = field(
        default_factory=lambda: StopConfig("sum_delta", 0.001, measure="table")
    )
    """Stop criterion (default: L1 change of Q over a pass < 0.001, Table 1 epsilon)."""
    budget: int | None = None
    """Maximum backups per phase (``None``: none; E3: 100 or 200)."""
    dyna_update: Literal["sample", "expected"] = "sample"
    """``dyna`` only: sample an outcome or use its expectation."""
    model_window: int | None = 1
    """``dyna`` only: outcomes kept per pair (1 = Dyna-Q's last-outcome table)."""

    def __post_init__(self) -> None:
        _check_unit("QReplayConfig.alpha", self.alpha, low_open=True)
        _check_unit("QReplayConfig.gamma", self.gamma)
        if not (self.beta >= 0 and math.isfinite(self.beta)):
            raise ValueError(f"QReplayConfig.beta must be finite and >= 0, got {self.beta}")
        if self.replay not in ("none", "backward", "shuffled", "uniform", "prioritized", "dyna"):
            raise ValueError(f"QReplayConfig.replay: unknown strategy {self.replay!r}")
        if self.buffer_size < 1:
            raise ValueError(f"QReplayConfig.buffer_size must be >= 1, got {self.buffer_size}")
        if not self.priority_threshold > 0:
            raise ValueError(
                f"QReplayConfig.priority_threshold must be > 0, got {self.priority_threshold}"
            )
        if self.model_window is not None and self.model_window < 1:
            raise ValueError(
                f"QReplayConfig.model_window must be >= 1 or None, got {self.model_window}"
            )
        _check_budget(self.budget, "QReplayConfig")
        never_empty = self.replay in ("uniform", "dyna")
        if never_empty and self.budget is None and not self.stop.can_stop_by_itself:
            raise ValueError(
                f"QReplayConfig: replay={self.replay!r} needs a budget or a stop criterion that can stop"
            )


@dataclass(frozen=True, slots=True)
class ModelBasedConfig:
    """Model-based agent (defaults: Massi et al. 2022 Table 1, MB prioritized sweeping)."""

    gamma: float = 0.99
    """Discount factor (Table 1: 0.99; Table 2: 0.9; Table 3: 0.95)."""
    beta: float = 3.0
    """Softmax inverse temperature (Table 1: 3; Table 2: 15; Table 3: 50)."""
    initial_value: float = 0.0
    """Initial Q (E3 reference: 1)."""
    planner: Literal["prioritized_sweeping", "value_iteration"] = "prioritized_sweeping"
    """Replay/inference method."""
    online_backup: bool = True
    """Apply one Eq. 4 backup of (s, a) after each real step (E1/E2: yes; E3: no)."""
    model_window: int | None = None
    """Outcomes kept per pair (E3 T_tw: 30); ``None`` keeps all."""
    model_window_mode: WindowMode = "exact"
    """``exact`` per-pair window (paper) or ``reference`` (the E3 reference's windows, X30)."""
    model_estimate: Estimate = "counts"
    """``counts`` (Eq. 3) or ``running`` (the E1/E2 running frequency)."""
    model_prior: Prior = "zero"
    """Unvisited rows: ``zero`` (E2) or ``uniform`` (E1 reference, X37)."""
    reward_model: RewardKind = "last_per_transition"
    """``last_per_transition`` (default), ``last_per_pair`` (E1/E2 refs, X16), ``mean_per_transition``
    (paper §2.1 text) or ``goal`` (E3)."""
    absorbing_goals: bool = False
    """Make a state absorbing (value 0, never backed up) once a reward is received entering it (E3)."""
    epsilon: float = 0.001
    """Prioritized sweeping insertion threshold (Table 1/2: 0.001)."""
    queue_capacity: int | None = 54
    """Priority queue size N (Table 1: 54; Table 2: 90; ``None``: unbounded, X4)."""
    full_policy: FullPolicy = "reject"
    """Full queue: ``reject`` a new pair (E2 ref) or ``evict_lowest`` (X17)."""
    ties: TieOrder = "lifo"
    """Equal priorities: newest first (``lifo``, E2 ref) or ``fifo`` (X18)."""
    reinsert: bool = True
    """Re-insert the popped pair with its new |Delta| (paper; E1 ref: False, X5)."""
    predecessor_threshold: Literal["seen", "1/n_states"] | float = "seen"
    """Predecessors: ``seen`` = N(s'',a'',s) >= 1 (paper), ``1/n_states`` = T > 1/|S| (refs, X6)."""
    priority_rule: PriorityRule = "predecessor"
    """Predecessor priority: ``predecessor`` (paper), ``arrival`` (X19) or ``sample_weighted`` (X7)."""
    gate_predecessors: bool = True
    """Search predecessors only when |Delta| > epsilon (E2 ref: False)."""
    online_predecessors: bool = True
    """Insert predecessors after real steps too (E1; E2 ref: False)."""
    shuffle_predecessors: bool = False
    """Insert predecessors in random order (E2 ref: True)."""
    cycle_length: int | None = None
    """Backups per pass/cycle (default: ``queue_capacity``; E2 ref block: 90)."""
    replay_slice: Literal["none", "tail"] = "none"
    """``tail``: keep the lowest ``cycle_length`` entries at each phase start (E1 ref, X4)."""
    trigger: Trigger = field(default_factory=Trigger)
    """When planning runs (default: end of trial)."""
    stop: StopConfig = field(default_factory=lambda: StopConfig("exhausted", max_passes=1000))
    """Stop criterion (default: empty queue, capped at 1000 passes)."""
    budget: int | None = None
    """Maximum backups per phase (E3: 100 or 200)."""

    def __post_init__(self) -> None:
        _check_unit("ModelBasedConfig.gamma", self.gamma)
        if not (self.beta >= 0 and math.isfinite(self.beta)):
            raise ValueError(f"ModelBasedConfig.beta must be finite and >= 0, got {self.beta}")
        if self.planner not in ("prioritized_sweeping", "value_iteration"):
            raise ValueError(f"ModelBasedConfig.planner: unknown planner {self.planner!r}")
        if not self.epsilon > 0:
            raise ValueError(f"ModelBasedConfig.epsilon must be > 0, got {self.epsilon}")
        if self.queue_capacity is not None and self.queue_capacity < 1:
            raise ValueError(
                f"ModelBasedConfig.queue_capacity must be >= 1 or None, got {self.queue_capacity}"
            )
        if self.model_window is not None and self.model_window < 1:
            raise ValueError(
                f"ModelBasedConfig.model_window must be >= 1 or None, got {self.model_window}"
            )
        if (
            self.planner == "prioritized_sweeping"
            and self.queue_capacity is None
            and self.cycle_length is None
        ):
            raise ValueError(
                "ModelBasedConfig: an unbounded queue needs cycle_length (E1 reference: 54)"
            )
        if self.model_window_mode == "reference" and self.model_window is None:
            raise ValueError("ModelBasedConfig: model_window_mode='reference' needs model_window")
        if isinstance(self.predecessor_threshold, str) and self.predecessor_threshold not in (
            "seen",
            "1/n_states",
        ):
            raise ValueError(
                f"ModelBasedConfig.predecessor_threshold: unknown {self.predecessor_threshold!r}"
            )
        _check_budget(self.budget, "ModelBasedConfig")
        if (
            self.planner == "value_iteration"
            and self.budget is None
            and not self.stop.can_stop_by_itself
        ):
            raise ValueError(
                "ModelBasedConfig: value_iteration needs a budget or a stop criterion that can stop"
            )

    def threshold_for(self, n_states: int) -> float | None:
        """The numeric predecessor threshold (``None`` = seen at least once)."""
        if self.predecessor_threshold == "seen":
            return None
        if self.predecessor_threshold == "1/n_states":
            return 1.0 / n_states
        return float(self.predecessor_threshold)


class _ReplayAgentBase:
    """Shared lifecycle: softmax decisions, triggers, cost bookkeeping."""

    trigger: Trigger
    strategy: ReplayStrategy | None
    budget: int | None
    beta: float

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        initial_value: float,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None,
    ) -> None:
        self.n_states, self.n_actions, self.rng = n_states, n_actions, rng
        self.allowed: NDArray[np.bool_] = (
            np.ones((n_states, n_actions), dtype=bool)
            if allowed_actions is None
            else np.array(allowed_actions, dtype=bool)
        )
        self.values = ValueTable(np.full((n_states, n_actions), initial_value), self.allowed)
        self.phase_costs: list[ReplayCost] = []
        self.total_backups = 0
        self._state, self._action = -1, -1
        self._online_updates = 0
        self._steps = 0

    # -- decisions ------------------------------------------------------------------------------
    @property
    def q(self) -> FloatArray:
        """A numpy copy of the Q-table, ``(S, A)``."""
        return self.values.to_array()

    def policy(self, state: int) -> FloatArray:
        """Eq. 2 softmax probabilities in ``state`` (disallowed actions: 0)."""
        return softmax_probabilities(self.values.rows[state], self.beta, self.allowed[state])

    def act(self, state: int) -> int:
        """Sample an action from Eq. 2 with one uniform draw (inverse CDF)."""
        row, allowed = self.values.rows[state], self.values.allowed_index[state]
        if not allowed:
            raise ValueError(f"{type(self).__name__}.act: state {state} has no allowed action")
        best = max([row[a] for a in allowed])
        weights = [math.exp(self.beta * (row[a] - best)) for a in allowed]
        threshold = self.rng.random() * math.fsum(weights)
        cumulative = 0.0
        for a, w in zip(allowed, weights, strict=True):
            cumulative += w
            if threshold < cumulative:
                return a
        return allowed[-1]

    # -- replay ---------------------------------------------------------------------------------
    def plan(self, budget: int | None = None) -> dict[str, float]:
        """Run one replay phase now (Planner protocol); returns its cost as metrics."""
        return self.replay_phase(budget).as_metrics("plan")

    def replay_phase(self, budget: int | None = None) -> ReplayCost:
        """Run one phase with the configured stop criterion, within ``min(budget, config)``."""
        if self.strategy is None:
            return NO_REPLAY
        limits = [b for b in (budget, self.budget) if b is not None]
        cost = self.strategy.replay(
            self.values, self.rng, self._make_stop(), min(limits, default=None)
        )
        self.phase_costs.append(cost)
        self.total_backups += cost.backups
        return cost

    def _make_stop(self) -> StopCriterion:
        raise NotImplementedError

    def _check(self, state: int, action: int, next_state: int) -> tuple[int, int, int]:
        s, a, s2 = int(state), int(action), int(next_state)
        if not (0 <= s < self.n_states and 0 <= s2 < self.n_states and 0 <= a < self.n_actions):
            raise ValueError(
                f"{type(self).__name__}.observe: transition ({state}, {action}, {next_state}) lies "
                f"outside {self.n_states} states x {self.n_actions} actions"
            )
        return s, a, s2

    def observe(
        self, state: int, action: int, reward: float, next_state: int, terminal: bool = False
    ) -> float:
        """Learn from one transition (no action chosen); returns the online change of Q(s, a)."""
        raise NotImplementedError

    # -- lifecycle ------------------------------------------------------------------------------
    def begin_episode(self, observation: int, info: dict[str, Any]) -> int:
        """Start an episode: reset the episode's cost log; return the first action."""
        self.phase_costs = []
        self._online_updates = self._steps = 0
        self._state = int(observation)
        self._action = self.act(self._state)
        return self._action

    def step(self, reward: float, observation: int, info: dict[str, Any]) -> int:
        """Learn from the last step, maybe replay (trigger), then choose the next action."""
        s_next = int(observation)
        self._learn_and_maybe_replay(reward, s_next, terminal=False, end_of_trial=False)
        self._state = s_next
        self._action = self.act(s_next)
        return self._action

    def end_episode(self, reward: float, observation: int, terminated: bool) -> None:
        """Learn from the last step (no bootstrap if ``terminated``), then maybe replay."""
        self._learn_and_maybe_replay(reward, int(observation), terminated, end_of_trial=True)

    def _learn_and_maybe_replay(
        self, reward: float, s_next: int, terminal: bool, end_of_trial: bool
    ) -> None:
        self.observe(self._state, self._action, reward, s_next, terminal)
        self._steps += 1
        if self.trigger.fires(s_next, end_of_trial):
            self.replay_phase()
        if end_of_trial:
            self._end_of_trial()

    def _end_of_trial(self) -> None:
        """Hook: mark the episode boundary in the memory."""

    def metrics(self) -> dict[str, float]:
        """Totals of the episode: replay cost and online work."""
        return {
            "replay/backups": float(sum(c.backups for c in self.phase_costs)),
            "replay/passes": float(sum(c.passes for c in self.phase_costs)),
            "replay/seconds": float(sum(c.seconds for c in self.phase_costs)),
            "replay/phases": float(len(self.phase_costs)),
            "train/online_updates": float(self._online_updates),
            "train/steps": float(self._steps),
        }


class QReplayAgent(_ReplayAgentBase):
    r"""Q-learning (Eq. 1) with model-free replay; see :class:`QReplayConfig`.

    The four Massi agents' MF members: ``replay="none"`` (no replay), ``"backward"``,
    ``"shuffled"``; the E3 MF expert is ``replay="shuffled", reshuffle_each_pass=True`` (paper)
    or ``"uniform"`` (reference, X29) with ``StopConfig("activation", 0.1)``.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: QReplayConfig,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> None:
        super().__init__(n_states, n_actions, config.initial_value, rng, allowed_actions)
        self.config = config
        self.beta, self.budget = config.beta, config.budget
        self.trigger = config.trigger if config.replay != "none" else Trigger("never")
        self.memory = EpisodicMemory(config.buffer_size, n_states, n_actions)
        self.model: WorldModel | None = None
        self.strategy = self._build_strategy(config)

    def _build_strategy(self, cfg: QReplayConfig) -> ReplayStrategy | None:
        if cfg.replay == "none":
            return None
        if cfg.replay == "backward":
            return BackwardReplay(self.memory, cfg.alpha, cfg.gamma)
        if cfg.replay == "shuffled":
            return ShuffledReplay(
                self.memory, cfg.alpha, cfg.gamma, cfg.reshuffle_each_pass, cfg.shuffle_buffer
            )
        if cfg.replay == "uniform":
            return UniformReplay(self.memory, cfg.alpha, cfg.gamma)
        if cfg.replay == "prioritized":
            return PrioritizedReplay(
                self.n_states,
                self.n_actions,
                cfg.alpha,
                cfg.gamma,
                cfg.priority_threshold,
                capacity=cfg.buffer_size,
            )
        self.model = WorldModel(self.n_states, self.n_actions, window=cfg.model_window)
        return DynaPlanning(self.model, cfg.alpha, cfg.gamma, cfg.dyna_update)

    def _make_stop(self) -> StopCriterion:
        return build_stop(self.config.stop)

    def observe(
        self, state: int, action: int, reward: float, next_state: int, terminal: bool = False
    ) -> float:
        """Eq. 1 online, then store the transition (and update the Dyna model)."""
        s, a, s2 = self._check(state, action, next_state)
        transition = Transition(s, a, float(reward), s2, bool(terminal))
        r, done = transition.reward, transition.done
        cfg, values = self.config, self.values
        old = values.rows[s][a]
        target = r if done else r + cfg.gamma * values.v[s2]
        new = old + cfg.alpha * (target - old)
        values.set(s, a, new)
        self._online_updates += 1
        if self.model is not None:
            self.model.observe(s, a, r, s2, done)
            if done:
                values.set_zero_value(s2)
        if self.strategy is not None:
            self.strategy.add(transition, values, new - old)
        return new - old

    def _end_of_trial(self) -> None:
        self.memory.end_episode()


class ModelBasedAgent(_ReplayAgentBase):
    r"""Model-based agent: world model (Eq. 3), Eq. 4 backups, PS or VI planning.

    Per real step (E1 reference order): the model learns ``(s, a, r, s')``; if
    ``online_backup``, one Eq. 4 backup of ``(s, a)`` gives :math:`\Delta Q`; the planner is told
    (prioritized sweeping queues ``(s, a)`` with :math:`|\Delta Q|` and maybe its predecessors);
    then the trigger may start a planning phase.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: ModelBasedConfig,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> None:
        super().__init__(n_states, n_actions, config.initial_value, rng, allowed_actions)
        self.config = config
        self.beta, self.budget, self.trigger = config.beta, config.budget, config.trigger
        self.model = WorldModel(
            n_states,
            n_actions,
            config.model_window,
            config.model_estimate,
            config.model_prior,
            config.reward_model,
            config.model_window_mode,
        )
        self.strategy: ReplayStrategy | None
        if config.planner == "prioritized_sweeping":
            self.strategy = PrioritizedSweeping(
                self.model,
                config.gamma,
                config.epsilon,
                config.queue_capacity,
                config.full_policy,
                config.ties,
                config.reinsert,
                config.threshold_for(n_states),
                config.priority_rule,
                config.gate_predecessors,
                config.online_predecessors,
                config.shuffle_predecessors,
                config.cycle_length,
                config.replay_slice,
            )
        else:
            self.strategy = ValueIterationSweep(self.model, config.gamma)

    def _make_stop(self) -> StopCriterion:
        return build_stop(self.config.stop, self.model, self.config.gamma)

    def observe(
        self, state: int, action: int, reward: float, next_state: int, terminal: bool = False
    ) -> float:
        """Update the model, maybe back up (s, a) online, and inform the planner."""
        s, a, s2 = self._check(state, action, next_state)
        self.model.observe(s, a, float(reward), s2, bool(terminal))
        values = self.values
        if terminal and not values.zero_value[s2]:
            values.set_zero_value(s2)
        if self.config.absorbing_goals and reward != 0.0 and not self.model.absorbing[s2]:
            self.model.set_absorbing(s2)
            values.set_zero_value(s2)
        change = 0.0
        if self.config.online_backup and not self.model.absorbing[s]:
            new = self.model.backup(values.v, s, a, self.config.gamma)
            change = new - values.set(s, a, new)
            self._online_updates += 1
        assert self.strategy is not None
        self.strategy.add(Transition(s, a, float(reward), s2, bool(terminal)), values, change)
        return change


@dataclass(frozen=True, slots=True)
class DynaQConfig:
    """Dyna-Q (Sutton 1990; Sutton & Barto 2018 §8.2, Figure 8.2 defaults where given)."""

    alpha: float = 0.1
    """Learning rate (real and simulated updates)."""
    gamma: float = 0.95
    """Discount factor."""
    beta: float = 5.0
    """Softmax inverse temperature."""
    planning_steps: int = 10
    """Planning updates after every real step (``n``)."""
    initial_value: float = 0.0
    """Initial Q."""
    model_window: int | None = 1
    """Outcomes kept per pair: 1 = the deterministic last-outcome model of tabular Dyna-Q."""
    update: Literal["sample", "expected"] = "sample"
    """Planning target: a sampled outcome, or the expectation under the model."""

    def __post_init__(self) -> None:
        if self.planning_steps < 0:
            raise ValueError(f"DynaQConfig.planning_steps must be >= 0, got {self.planning_steps}")
        self.as_replay_config()  # validates alpha, gamma, beta and the model window

    def as_replay_config(self) -> QReplayConfig:
        """The equivalent :class:`QReplayConfig` (validates the shared fields)."""
        return QReplayConfig(
            alpha=self.alpha,
            gamma=self.gamma,
            beta=self.beta,
            initial_value=self.initial_value,
            replay="dyna",
            trigger=Trigger("every_step"),
            stop=StopConfig("exhausted"),
            budget=self.planning_steps,
            dyna_update=self.update,
            model_window=self.model_window,
        )


class DynaQAgent(QReplayAgent):
    """Dyna-Q: Q-learning, a learned model and ``planning_steps`` planning updates per step."""

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: DynaQConfig,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> None:
        super().__init__(n_states, n_actions, config.as_replay_config(), rng, allowed_actions)
        self.dyna_config = config
