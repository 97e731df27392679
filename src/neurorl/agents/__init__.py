"""Agents behind one protocol (:class:`Agent`): tabular agents, agents composed from parts, experts.

* :class:`ReplayAgent` (:mod:`neurorl.agents.composed`): an agent assembled from a value table,
  an online learner, a replay strategy, a stop criterion, a trigger and a policy.
* :class:`QReplayAgent`, :class:`DynaQAgent` (:mod:`neurorl.agents.q_replay`) and
  :class:`ModelBasedAgent` (:mod:`neurorl.agents.model_based`): that agent with the parts their
  configs describe (``config.build(n_states, n_actions, rng)``).
* :class:`TabularAgent` (:mod:`neurorl.agents.tabular`): TD(0), SARSA, Q-learning, actor-critic.
* The experts and the meta-controller of Massi et al. (2022) experiment 3:
  :mod:`neurorl.agents.experts`, :mod:`neurorl.agents.meta_controller`.
"""

from neurorl.agents.composed import ModelLearning, QLearningUpdate, ReplayAgent
from neurorl.agents.model_based import ModelBasedAgent, ModelBasedConfig
from neurorl.agents.policies import EpsilonGreedyPolicy, Policy, SoftmaxPolicy
from neurorl.agents.q_replay import DynaQAgent, DynaQConfig, QReplayAgent, QReplayConfig
from neurorl.agents.tabular import TabularAgent, TabularAgentConfig
from neurorl.core.protocols import Agent, Planner

__all__ = [
    "Agent",
    "DynaQAgent",
    "DynaQConfig",
    "EpsilonGreedyPolicy",
    "ModelBasedAgent",
    "ModelBasedConfig",
    "ModelLearning",
    "Planner",
    "Policy",
    "QLearningUpdate",
    "QReplayAgent",
    "QReplayConfig",
    "ReplayAgent",
    "SoftmaxPolicy",
    "TabularAgent",
    "TabularAgentConfig",
]
