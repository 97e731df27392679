"""The agent-environment loop (dopamine's ``Runner._run_one_episode``).

The loop owns the interaction and knows nothing of how the agent learns (model-free,
model-based, a meta-controller): it calls the :class:`~neurorl.agents.Agent` lifecycle and
returns what happened.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from neurorl.core.protocols import Agent


@dataclass(frozen=True)
class EpisodeStats:
    """What one episode produced."""

    episode_return: float
    length: int
    terminated: bool
    states: tuple[int, ...]
    metrics: dict[str, float] = field(default_factory=dict)


def run_episode(
    env: gym.Env[np.int64, np.int64],
    agent: Agent,
    max_steps: int,
    seed: int | None = None,
    start_state: int | None = None,
) -> EpisodeStats:
    """Run one episode of at most ``max_steps`` steps.

    Args:
        env: a discrete environment (e.g. :class:`~neurorl.envs.TabularMDP`).
        agent: the agent.
        max_steps: truncation limit.
        seed: passed to ``env.reset`` (only the first episode of a run should seed).
        start_state: force the start state (``TabularMDP`` option).
    """
    options = {"state": start_state} if start_state is not None else None
    obs, info = env.reset(seed=seed, options=options)
    action = agent.begin_episode(int(obs), info)
    states = [int(obs)]
    total, terminated, reward = 0.0, False, 0.0
    for t in range(max_steps):
        obs, step_reward, terminated, truncated, info = env.step(np.int64(action))
        reward = float(step_reward)
        total += reward
        states.append(int(obs))
        if terminated or truncated or t == max_steps - 1:
            agent.end_episode(float(reward), int(obs), terminated)
            break
        action = agent.step(float(reward), int(obs), info)
    return EpisodeStats(total, len(states) - 1, bool(terminated), tuple(states), agent.metrics())
