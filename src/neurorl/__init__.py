"""neurorl: neuro-inspired reinforcement learning.

The main classes and functions are available from the top level (``neurorl.QReplayAgent``,
``from neurorl import TabularMDP``); each is defined once, in the subpackage named below, and
loaded on first use, so that ``import neurorl`` stays fast and loads neither numba kernels nor
PyTorch until they are asked for. See the documentation page "Compose your own agent".

* protocols and shared types (:mod:`neurorl.core`): ``Agent``, ``Planner``, ``ReplayStrategy``,
  ``StopCriterion``, ``Transition``, ``ValueTable``, ``ReplayCost``;
* update rules (:mod:`neurorl.rules`): ``td0_update``, ``q_learning_td``, ``sarsa_td``,
  ``expected_sarsa_td``, ``actor_critic_td``, ``softmax_probabilities``, ``sample_categorical``,
  ``epsilon_greedy_probabilities``, ``value_iteration``, ``q_value_backup``;
* environments (:mod:`neurorl.envs`, :mod:`neurorl.robot`): ``TabularMDP``, ``gridworld``,
  ``chain``, ``multiple_tmaze``, ``circular_maze``, ``realistic_world``, ``mdp_from_counts``;
* world models and replay (:mod:`neurorl.models`, :mod:`neurorl.replay`): ``WorldModel``,
  ``EpisodicMemory``, ``PriorityBuffer``, ``BackwardReplay``, ``ShuffledReplay``,
  ``UniformReplay``, ``PrioritizedReplay``, ``PrioritizedSweeping``, ``ValueIterationSweep``,
  ``DynaPlanning``, ``StopConfig``, ``build_stop``, ``SumDeltaBelow``, ``ActivationDecay``,
  ``BellmanResidualBelow``, ``UntilExhausted``, ``MaxPasses``, ``AnyOf``, ``Trigger``;
* agents (:mod:`neurorl.agents`): ``TabularAgent``, ``QReplayAgent``, ``ModelBasedAgent``,
  ``DynaQAgent`` and their configs, the parts of a composed agent (``ReplayAgent``,
  ``QLearningUpdate``, ``ModelLearning``, ``SoftmaxPolicy``, ``EpsilonGreedyPolicy``),
  ``MFExpert``, ``MBExpert``, ``MetaController``, ``EntropyAndCost``;
* running (:mod:`neurorl.runner`): ``run_episode``, ``run_experiment``, ``ResultsDir``,
  ``Experiment``, ``Claim``, ``register``, ``get_experiment``;
* offline deep RL (:mod:`neurorl.offline`, needs the ``deep`` extra): ``OfflineDataset``,
  ``TD3BC``, ``CQL``.
"""

from __future__ import annotations

import importlib
from importlib import metadata as _metadata
from typing import TYPE_CHECKING, Any

# The version has one source, the package metadata (``version`` in pyproject.toml).
__version__ = _metadata.version("neurorl")

_PUBLIC: dict[str, str] = {
    **dict.fromkeys(
        ("Agent", "Planner", "ReplayStrategy", "StopCriterion", "Transition", "ValueTable",
         "ReplayCost"),
        "neurorl.core",
    ),
    **dict.fromkeys(
        ("td0_update", "q_learning_td", "sarsa_td", "expected_sarsa_td", "actor_critic_td",
         "softmax_probabilities", "sample_categorical", "epsilon_greedy_probabilities",
         "value_iteration", "q_value_backup"),
        "neurorl.rules",
    ),
    **dict.fromkeys(("TabularMDP", "gridworld", "chain"), "neurorl.envs"),
    "multiple_tmaze": "neurorl.envs.tmaze",
    **dict.fromkeys(("circular_maze", "realistic_world", "mdp_from_counts"), "neurorl.robot"),
    "WorldModel": "neurorl.models",
    **dict.fromkeys(
        ("EpisodicMemory", "PriorityBuffer", "BackwardReplay", "ShuffledReplay", "UniformReplay",
         "PrioritizedReplay", "PrioritizedSweeping", "ValueIterationSweep", "DynaPlanning",
         "StopConfig", "build_stop", "SumDeltaBelow", "ActivationDecay", "BellmanResidualBelow",
         "UntilExhausted", "MaxPasses", "AnyOf", "Trigger"),
        "neurorl.replay",
    ),
    **dict.fromkeys(
        ("TabularAgent", "TabularAgentConfig", "QReplayAgent", "QReplayConfig", "ModelBasedAgent",
         "ModelBasedConfig", "DynaQAgent", "DynaQConfig", "ReplayAgent", "QLearningUpdate",
         "ModelLearning", "SoftmaxPolicy", "EpsilonGreedyPolicy"),
        "neurorl.agents",
    ),
    **dict.fromkeys(("MFExpert", "MFExpertConfig", "MBExpert", "MBExpertConfig"),
                    "neurorl.agents.experts"),
    **dict.fromkeys(("MetaController", "EntropyAndCost"), "neurorl.agents.meta_controller"),
    **dict.fromkeys(("run_episode", "ResultsDir"), "neurorl.runner"),
    "run_experiment": "neurorl.runner.run",
    **dict.fromkeys(("Experiment", "Claim", "register", "get_experiment"),
                    "neurorl.runner.registry"),
    "OfflineDataset": "neurorl.offline",
    "TD3BC": "neurorl.offline.td3_bc",
    "CQL": "neurorl.offline.cql",
}  # fmt: skip
"""Public name -> the module that defines (or re-exports) it."""

__all__ = ["__version__", *sorted(_PUBLIC)]


def __getattr__(name: str) -> Any:
    """Load a public name from its subpackage on first use (PEP 562)."""
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'neurorl' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_PUBLIC])


if TYPE_CHECKING:  # the same names, for type checkers and IDEs
    from neurorl.agents import (
        DynaQAgent,
        DynaQConfig,
        EpsilonGreedyPolicy,
        ModelBasedAgent,
        ModelBasedConfig,
        ModelLearning,
        QLearningUpdate,
        QReplayAgent,
        QReplayConfig,
        ReplayAgent,
        SoftmaxPolicy,
        TabularAgent,
        TabularAgentConfig,
    )
    from neurorl.agents.experts import MBExpert, MBExpertConfig, MFExpert, MFExpertConfig
    from neurorl.agents.meta_controller import EntropyAndCost, MetaController
    from neurorl.core import (
        Agent,
        Planner,
        ReplayCost,
        ReplayStrategy,
        StopCriterion,
        Transition,
        ValueTable,
    )
    from neurorl.envs import TabularMDP, chain, gridworld
    from neurorl.envs.tmaze import multiple_tmaze
    from neurorl.models import WorldModel
    from neurorl.offline import OfflineDataset
    from neurorl.offline.cql import CQL
    from neurorl.offline.td3_bc import TD3BC
    from neurorl.replay import (
        ActivationDecay,
        AnyOf,
        BackwardReplay,
        BellmanResidualBelow,
        DynaPlanning,
        EpisodicMemory,
        MaxPasses,
        PrioritizedReplay,
        PrioritizedSweeping,
        PriorityBuffer,
        ShuffledReplay,
        StopConfig,
        SumDeltaBelow,
        Trigger,
        UniformReplay,
        UntilExhausted,
        ValueIterationSweep,
        build_stop,
    )
    from neurorl.robot import circular_maze, mdp_from_counts, realistic_world
    from neurorl.rules import (
        actor_critic_td,
        epsilon_greedy_probabilities,
        expected_sarsa_td,
        q_learning_td,
        q_value_backup,
        sample_categorical,
        sarsa_td,
        softmax_probabilities,
        td0_update,
        value_iteration,
    )
    from neurorl.runner import ResultsDir, run_episode
    from neurorl.runner.registry import Claim, Experiment, get_experiment, register
    from neurorl.runner.run import run_experiment
