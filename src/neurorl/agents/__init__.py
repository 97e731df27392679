"""Agents behind one protocol (:class:`Agent`); model-free tabular agents."""

from neurorl.agents.protocol import Agent, Planner
from neurorl.agents.tabular import TabularAgent, TabularAgentConfig

__all__ = ["Agent", "Planner", "TabularAgent", "TabularAgentConfig"]
