r"""Q-learning with model-free replay, and Dyna-Q, as configured agents (Massi et al. 2022; Sutton 1990).

* :class:`QReplayAgent`: Q-learning (Eq. 1) with a model-free replay strategy, trigger, stop
  criterion and budget: the MF no-replay, MF backward and MF shuffled agents of experiments 1
  and 2; with ``replay="dyna"`` it is Dyna-Q.
* :class:`DynaQAgent`: Dyna-Q with ``n`` planning steps after every real step.

Both are a :class:`~neurorl.agents.composed.ReplayAgent` whose parts their config names:
:class:`~neurorl.agents.composed.QLearningUpdate` online, a strategy of
:mod:`neurorl.replay.model_free` (or :class:`~neurorl.replay.DynaPlanning` on a learned
:class:`~neurorl.models.WorldModel`), the stop criterion of :func:`~neurorl.replay.build_stop` and
:class:`~neurorl.agents.policies.SoftmaxPolicy` (Eq. 2, one uniform draw per decision, the draw of
the compiled kernel). ``config.build(n_states, n_actions, rng)`` makes the agent.

The experts of experiment 3 are :class:`~neurorl.agents.experts.MFExpert` and
:class:`~neurorl.agents.experts.MBExpert`; these generic agents are not a second form of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.agents.composed import (
    QLearningUpdate,
    ReplayAgent,
    check_unit_interval,
)
from neurorl.agents.policies import SoftmaxPolicy
from neurorl.core.protocols import ReplayStrategy
from neurorl.core.types import ValueTable
from neurorl.models import WorldModel
from neurorl.replay import (
    BackwardReplay,
    DynaPlanning,
    EpisodicMemory,
    PrioritizedReplay,
    ShuffledReplay,
    StopConfig,
    Trigger,
    UniformReplay,
    build_stop,
)
from neurorl.replay.base import check_budget

MFReplay = Literal["none", "backward", "shuffled", "uniform", "prioritized", "dyna"]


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
        check_unit_interval("QReplayConfig.alpha", self.alpha, low_open=True)
        check_unit_interval("QReplayConfig.gamma", self.gamma)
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
        check_budget(self.budget, "QReplayConfig")
        never_empty = self.replay in ("uniform", "dyna")
        if never_empty and self.budget is None and not self.stop.can_stop_by_itself:
            raise ValueError(
                f"QReplayConfig: replay={self.replay!r} needs a budget or a stop criterion that can stop"
            )

    def build(
        self,
        n_states: int,
        n_actions: int,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> QReplayAgent:
        """The agent this config describes (``QReplayAgent(n_states, n_actions, self, rng)``)."""
        return QReplayAgent(n_states, n_actions, self, rng, allowed_actions)


class QReplayAgent(ReplayAgent):
    r"""Q-learning (Eq. 1) with model-free replay; see :class:`QReplayConfig`.

    The Massi agents' MF members: ``replay="none"`` (no replay), ``"backward"``, ``"shuffled"``.
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        config: QReplayConfig,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> None:
        self.config = config
        self.model: WorldModel | None = None
        memory = EpisodicMemory(config.buffer_size, n_states, n_actions)
        values = ValueTable(np.full((n_states, n_actions), config.initial_value), allowed_actions)
        strategy = self._build_strategy(config, memory, n_states, n_actions)
        super().__init__(
            values=values,
            learner=QLearningUpdate(config.alpha, config.gamma, self.model),
            strategy=strategy,
            stop=lambda: build_stop(config.stop),
            trigger=config.trigger if config.replay != "none" else Trigger("never"),
            policy=SoftmaxPolicy(config.beta),
            rng=rng,
            budget=config.budget,
            memory=memory,
        )

    def _build_strategy(
        self, cfg: QReplayConfig, memory: EpisodicMemory, n_states: int, n_actions: int
    ) -> ReplayStrategy | None:
        if cfg.replay == "none":
            return None
        if cfg.replay == "backward":
            return BackwardReplay(memory, cfg.alpha, cfg.gamma)
        if cfg.replay == "shuffled":
            return ShuffledReplay(
                memory,
                cfg.alpha,
                cfg.gamma,
                reshuffle_each_pass=cfg.reshuffle_each_pass,
                buffer=cfg.shuffle_buffer,
            )
        if cfg.replay == "uniform":
            return UniformReplay(memory, cfg.alpha, cfg.gamma)
        if cfg.replay == "prioritized":
            return PrioritizedReplay(
                n_states,
                n_actions,
                cfg.alpha,
                cfg.gamma,
                cfg.priority_threshold,
                capacity=cfg.buffer_size,
            )
        self.model = WorldModel(n_states, n_actions, window=cfg.model_window)
        return DynaPlanning(self.model, cfg.alpha, cfg.gamma, cfg.dyna_update)

    @property
    def beta(self) -> float:
        """The softmax inverse temperature of the decisions."""
        return self.config.beta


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

    def build(
        self,
        n_states: int,
        n_actions: int,
        rng: np.random.Generator,
        allowed_actions: NDArray[np.bool_] | None = None,
    ) -> DynaQAgent:
        """The agent this config describes (``DynaQAgent(n_states, n_actions, self, rng)``)."""
        return DynaQAgent(n_states, n_actions, self, rng, allowed_actions)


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
