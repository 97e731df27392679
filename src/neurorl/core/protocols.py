"""The protocols every layer of neurorl builds on: agents, planners, replay strategies, stops.

Agents follow dopamine's lifecycle: the runner calls ``begin_episode`` with the first
observation, then ``step`` with each reward and observation, then ``end_episode``. Agents learn
inside these calls, return the next action, and report their own metrics as a
``dict[str, float]`` with namespaced keys (``"replay/backups"``); the runner decides where the
metrics go. An agent never imports the runner, the CLI or plotting.

Replay is composition: a storage (an episodic memory, a priority buffer or a world model), a
:class:`ReplayStrategy` that decides what to back up next, a :class:`StopCriterion` and a budget
(a maximum number of backups); every phase returns a :class:`~neurorl.core.types.ReplayCost`.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from neurorl.core.types import ReplayCost, Transition, ValueTable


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


class StopCriterion(Protocol):
    """Decides when a replay phase has converged (see :mod:`neurorl.replay.stopping`).

    The strategy calls :meth:`begin` once, :meth:`after_backup` after every applied backup and
    :meth:`after_pass` at the end of each pass; a ``True`` return stops the phase.
    """

    def begin(self, values: ValueTable) -> bool:
        """Reset for a new phase; ``True`` if the phase should not run at all."""
        ...

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Account for one backup that changed Q(state, action) from ``old`` to ``new``."""
        ...

    def after_pass(self) -> bool:
        """Account for the end of a pass."""
        ...


class ReplayStrategy(Protocol):
    """One replay or planning method: what to store, and what to back up in which order."""

    def add(self, transition: Transition, values: ValueTable, delta_q: float) -> None:
        """Store one real transition; ``delta_q`` is the online change of Q(s, a) it caused."""
        ...

    def replay(
        self,
        values: ValueTable,
        rng: np.random.Generator,
        stop: StopCriterion,
        budget: int | None = None,
    ) -> ReplayCost:
        """Run one replay phase on ``values`` until ``stop`` says so, at most ``budget`` backups."""
        ...
