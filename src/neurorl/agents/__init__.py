"""Agents behind one protocol (:class:`Agent`): model-free tabular agents, replay agents."""

from neurorl.agents.replay_agents import (
    DynaQAgent,
    DynaQConfig,
    ModelBasedAgent,
    ModelBasedConfig,
    QReplayAgent,
    QReplayConfig,
)
from neurorl.agents.tabular import TabularAgent, TabularAgentConfig
from neurorl.core.protocols import Agent, Planner

__all__ = [
    "Agent",
    "DynaQAgent",
    "DynaQConfig",
    "ModelBasedAgent",
    "ModelBasedConfig",
    "Planner",
    "QReplayAgent",
    "QReplayConfig",
    "TabularAgent",
    "TabularAgentConfig",
]
