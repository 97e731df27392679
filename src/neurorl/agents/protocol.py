"""The agent protocol that every agent, expert and meta-controller implements.

The lifecycle is dopamine's: the runner calls ``begin_episode`` with the
first observation, then ``step`` with each reward and observation, then ``end_episode``. Agents
learn inside these calls, return the next action, and report their own metrics as a
``dict[str, float]`` with namespaced keys (``"replay/backups"``); the runner decides where the
metrics go. An agent never imports the runner, the CLI or plotting.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Agent(Protocol):
    """An agent acting in a discrete environment."""

    def begin_episode(self, observation: int, info: dict[str, Any]) -> int:
        """Start an episode in ``observation``; return the first action."""
        ...

    def step(self, reward: float, observation: int, info: dict[str, Any]) -> int:
        """Learn from the last transition, which ended in ``observation``; return the next action."""
        ...

    def end_episode(self, reward: float, observation: int, terminated: bool) -> None:
        """Learn from the last transition of the episode (``terminated``: no bootstrapping)."""
        ...

    def metrics(self) -> dict[str, float]:
        """Metrics of the episode that just ended (e.g. ``{"replay/backups": 12.0}``)."""
        ...


@runtime_checkable
class Planner(Protocol):
    """An agent that can plan (replay, inference) outside of acting, within a budget."""

    def plan(self, budget: int | None = None) -> dict[str, float]:
        """Run one planning/replay phase; return its cost (``"plan/backups"``, ``"plan/seconds"``)."""
        ...
