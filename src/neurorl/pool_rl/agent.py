"""Building a TD3+BC or CQL-SAC agent of :mod:`neurorl.offline` and using it as a raw policy.

The agent works in normalised units (states scaled by the training split's statistics, actions
in [-1, 1]); :class:`TrainedAgent` wraps it so the rollout and the simulator see raw states and
raw actions (cue angle in degrees, force).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neurorl.offline import Normalizer


def pool_algorithm(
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
    """A fresh ``TD3BC`` or ``CQL`` for 2-D shot actions, from the pool experiment's settings.

    ``learning_rate`` and ``tau`` of 0 keep the algorithm's defaults. The agent is made by
    :func:`neurorl.offline.algorithms.build_algorithm`, the one factory of the offline algorithms.
    """
    from neurorl.offline.algorithms import algorithm_config, build_algorithm

    fields: dict[str, Any] = {"hidden": hidden, "batch_size": batch_size}
    if algo == "td3bc":
        fields["alpha"] = td3bc_alpha
    elif algo == "cql":
        fields["n_action_samples"] = cql_action_samples
    if learning_rate > 0:
        fields.update(actor_lr=learning_rate, critic_lr=learning_rate)
    if tau > 0:
        fields["tau"] = tau
    return build_algorithm(algo, obs_dim, 2, algorithm_config(algo, **fields), seed)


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
