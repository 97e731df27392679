"""Mini-batches for the deep offline algorithms: a typed :class:`Batch` and a fast sampler.

The sampler keeps all transitions in one contiguous ``(N, 2 d_s + d_a + 2)`` float tensor, so a
batch is one ``index_select`` (uniform indices from a :class:`torch.Generator`) plus column views;
this is where d3rlpy's per-batch Python sampling (about 3.3 ms per batch of 256, spec §9) is saved.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch
from torch import Tensor

from neurorl.offline.episodes import Transitions


class Batch(NamedTuple):
    """A mini-batch of ``B`` transitions (normalised states, actions in [-1, 1])."""

    observations: Tensor  # (B, d_s)  s_t
    actions: Tensor  # (B, d_a)  a_t
    rewards: Tensor  # (B,)      r_t
    next_observations: Tensor  # (B, d_s)  s_{t+1}
    terminals: Tensor  # (B,)      1.0 where s_{t+1} is terminal


class TransitionSampler:
    """Uniform sampling with replacement from a fixed set of transitions.

    Args:
        transitions: the (normalised) transitions.
        seed: seed of the sampler's own :class:`torch.Generator`.
        dtype: storage dtype (float32 by default).
    """

    def __init__(self, transitions: Transitions, seed: int, dtype: torch.dtype = torch.float32):
        obs = np.asarray(transitions.observations, np.float32)
        act = np.asarray(transitions.actions, np.float32)
        self.obs_dim, self.action_dim = obs.shape[1], act.shape[1]
        table = np.concatenate(
            [
                obs,
                act,
                np.asarray(transitions.rewards, np.float32)[:, None],
                np.asarray(transitions.next_observations, np.float32),
                np.asarray(transitions.terminals, np.float32)[:, None],
            ],
            axis=1,
        )
        self.table = torch.from_numpy(np.ascontiguousarray(table)).to(dtype)
        self.generator = torch.Generator().manual_seed(seed)

    def __len__(self) -> int:
        return int(self.table.shape[0])

    def batch_from_rows(self, rows: Tensor) -> Batch:
        """Split a ``(B, columns)`` block into a :class:`Batch` of views."""
        d_s, d_a = self.obs_dim, self.action_dim
        return Batch(
            observations=rows[:, :d_s],
            actions=rows[:, d_s : d_s + d_a],
            rewards=rows[:, d_s + d_a],
            next_observations=rows[:, d_s + d_a + 1 : 2 * d_s + d_a + 1],
            terminals=rows[:, -1],
        )

    def sample(self, batch_size: int) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement."""
        index = torch.randint(len(self), (batch_size,), generator=self.generator)
        return self.batch_from_rows(self.table.index_select(0, index))

    def all(self) -> Batch:
        """Every transition, in dataset order."""
        return self.batch_from_rows(self.table)

    def state_dict(self) -> dict[str, Any]:
        """The generator state (for exact resume)."""
        return {"generator": self.generator.get_state()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.generator.set_state(state["generator"])
