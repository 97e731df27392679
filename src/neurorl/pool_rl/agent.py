"""Building a TD3+BC or CQL-SAC agent of :mod:`neurorl.offline` and using it as a raw policy.

The agent works in normalised units (states scaled by the training split's statistics, actions
in [-1, 1]); :class:`TrainedAgent` wraps it so the rollout and the simulator see raw states and
raw actions (cue angle in degrees, force).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neurorl.offline import Normalizer


def build_algorithm(
    algo: str,
    obs_dim: int,
    hidden: tuple[int, ...],
    batch_size: int,
    seed: int,
    learning_rate: float = 0.0,
    tau: float = 0.0,
    cql_action_samples: int = 10,
    td3bc_alpha: float = 2.5,
) -> Any:
    """A fresh ``TD3BC`` or ``CQL`` (2-D actions); ``learning_rate``/``tau`` 0 keep the defaults."""
    if algo == "td3bc":
        from neurorl.offline.td3_bc import TD3BC, TD3BCConfig

        td3 = TD3BCConfig(hidden=hidden, batch_size=batch_size, alpha=td3bc_alpha)
        if learning_rate > 0:
            td3 = replace(td3, actor_lr=learning_rate, critic_lr=learning_rate)
        if tau > 0:
            td3 = replace(td3, tau=tau)
        return TD3BC.build(obs_dim, 2, td3, seed)
    if algo == "cql":
        from neurorl.offline.cql import CQL, CQLConfig

        cql = CQLConfig(hidden=hidden, batch_size=batch_size, n_action_samples=cql_action_samples)
        if learning_rate > 0:
            cql = replace(cql, actor_lr=learning_rate, critic_lr=learning_rate)
        if tau > 0:
            cql = replace(cql, tau=tau)
        return CQL.build(obs_dim, 2, cql, seed)
    raise ValueError(f"unknown algorithm {algo!r}; valid: td3bc, cql")


@dataclass(frozen=True, slots=True)
class TrainedAgent:
    """An offline algorithm plus the normaliser it was trained with."""

    algorithm: Any
    """``TD3BC`` or ``CQL`` (anything with ``act(obs_tensor) -> actions_tensor``)."""
    normalizer: Normalizer
    """The training split's scaling."""

    def normalized_act(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """Deterministic actions in [-1, 1] for raw states ``(B, d_s)``."""
        import torch

        obs = torch.from_numpy(self.normalizer.normalize_observation(states))
        with torch.no_grad():
            out = self.algorithm.act(obs)
        return np.asarray(out.numpy(), float)

    def __call__(self, states: NDArray[np.float64]) -> NDArray[np.float64]:
        """Raw actions (cue angle deg, force) for raw states ``(B, d_s)``."""
        return np.asarray(self.normalizer.denormalize_action(self.normalized_act(states)), float)
