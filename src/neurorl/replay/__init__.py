r"""Replay and model-based planning: memories, strategies, stop criteria, budgets, cost.

Replay is composition: **storage** (:class:`EpisodicMemory`,
:class:`PriorityBuffer`, a :class:`neurorl.models.WorldModel`) + **strategy**
(:class:`ReplayStrategy`: what to back up, in which order) + **stop criterion**
(:class:`StopCriterion`) + **budget** (maximum number of backups). Every phase returns a
:class:`ReplayCost` (backups applied, passes, wall-clock seconds, why it stopped).

Public API (stable):

* base: :class:`Transition`, :class:`ValueTable`, :class:`ReplayCost`, the protocols
  :class:`ReplayStrategy` and :class:`StopCriterion`.
* storage: :class:`EpisodicMemory` (FIFO, capacity N, episodes), :class:`PriorityBuffer`
  (one entry per (s, a), replace-if-higher, reject/evict when full, LIFO/FIFO ties).
* model-free strategies (Eq. 1): :class:`BackwardReplay`, :class:`ShuffledReplay`,
  :class:`UniformReplay`, :class:`PrioritizedReplay`.
* model-based strategies (Eq. 4): :class:`PrioritizedSweeping`, :class:`ValueIterationSweep`,
  :class:`DynaPlanning`.
* stop criteria: :class:`SumDeltaBelow`, :class:`ActivationDecay` (Eqs. 9-11),
  :class:`BellmanResidualBelow` (Eqs. 7-8), :class:`UntilExhausted`, :class:`MaxPasses`,
  :class:`AnyOf`; frozen :class:`StopConfig` + :func:`build_stop`.
* :class:`Trigger`: end of trial, on arrival in given states, every step, never.

Usage, one phase of backward replay (the strategy updates ``values`` in place)::

    memory = EpisodicMemory(54, n_states, n_actions)
    strategy = BackwardReplay(memory, alpha=0.2, gamma=0.99)
    strategy.add(Transition(s, a, r, s_next), values, delta_q)   # after every real step
    cost = strategy.replay(values, rng, SumDeltaBelow(0.001, measure="table"), budget=None)
"""

from neurorl.core.protocols import ReplayStrategy, StopCriterion
from neurorl.core.types import NO_REPLAY, ReplayCost, Transition, ValueTable
from neurorl.replay.config import StopConfig, StopKind, build_stop
from neurorl.replay.memory import EpisodicMemory
from neurorl.replay.model_based import DynaPlanning, PrioritizedSweeping, ValueIterationSweep
from neurorl.replay.model_free import (
    BackwardReplay,
    PrioritizedReplay,
    ShuffledReplay,
    UniformReplay,
)
from neurorl.replay.priority import PriorityBuffer
from neurorl.replay.stopping import (
    ActivationDecay,
    AnyOf,
    BellmanResidualBelow,
    MaxPasses,
    ReplayCapWarning,
    ReplayDidNotConverge,
    SumDeltaBelow,
    UntilExhausted,
    activation_tau,
)
from neurorl.replay.triggers import Trigger, TriggerKind

__all__ = [
    "NO_REPLAY",
    "ActivationDecay",
    "AnyOf",
    "BackwardReplay",
    "BellmanResidualBelow",
    "DynaPlanning",
    "EpisodicMemory",
    "MaxPasses",
    "PrioritizedReplay",
    "PrioritizedSweeping",
    "PriorityBuffer",
    "ReplayCapWarning",
    "ReplayCost",
    "ReplayDidNotConverge",
    "ReplayStrategy",
    "ShuffledReplay",
    "StopConfig",
    "StopCriterion",
    "StopKind",
    "SumDeltaBelow",
    "Transition",
    "Trigger",
    "TriggerKind",
    "UniformReplay",
    "UntilExhausted",
    "ValueIterationSweep",
    "ValueTable",
    "activation_tau",
    "build_stop",
]
