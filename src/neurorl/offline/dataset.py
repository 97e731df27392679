"""The episode dataset :class:`OfflineDataset`: validated, split by episode, flattened (no torch).

An :class:`OfflineDataset` is a tuple of :class:`~neurorl.offline.episodes.Episode` objects plus
dataset metadata. It is numpy-only (no torch), so data builders (the pool task) can depend on it
without the ``deep`` extra. Every logged transition is kept (see :mod:`neurorl.offline.episodes`
for the episode arrays and the transition convention). Its files (Parquet, NPZ, local Minari
datasets) are read and written by :mod:`neurorl.offline.dataset_io`; the state and action
scaling is :mod:`neurorl.offline.normalization`.

Example:
    >>> import numpy as np
    >>> ep = Episode(
    ...     observations=np.zeros((3, 2)), actions=np.zeros((2, 1)), rewards=np.array([0.0, 1.0]),
    ...     terminations=np.array([False, True]), truncations=np.array([False, False]))
    >>> data = OfflineDataset([ep], observation_names=("x", "v"), action_names=("force",))
    >>> data.n_transitions, data.observation_dim, data.action_dim
    (2, 2, 1)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from neurorl.offline import dataset_io
from neurorl.offline.episodes import DatasetValidationError, Episode, FloatArray, Transitions


class OfflineDataset:
    """An immutable, validated collection of episodes.

    Args:
        episodes: the episodes (each at least one step long).
        observation_names: one name per state feature (default ``"0", "1", ...``).
        action_names: one name per action dimension.
        action_low: optional lower action bounds, shape ``(d_a,)``; actions below raise.
        action_high: optional upper action bounds.
        env_id: a Gymnasium id when the data come from a simulator (enables rollouts).
        metadata: free dataset metadata (source, licence, generator settings).

    Raises:
        DatasetValidationError: on NaN/inf, mismatched lengths, out-of-bound actions, empty
            episodes or inconsistent feature dimensions, naming the episode and the field.
    """

    def __init__(
        self,
        episodes: Iterable[Episode],
        *,
        observation_names: Sequence[str] | None = None,
        action_names: Sequence[str] | None = None,
        action_low: Sequence[float] | NDArray[Any] | None = None,
        action_high: Sequence[float] | NDArray[Any] | None = None,
        env_id: str | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> None:
        self.episodes: tuple[Episode, ...] = tuple(episodes)
        if not self.episodes:
            raise DatasetValidationError("dataset has no episodes")
        first = self.episodes[0]
        d_s, d_a = first.observations.shape[1], first.actions.shape[1]
        self.observation_names = _names(observation_names, d_s, "observation_names")
        self.action_names = _names(action_names, d_a, "action_names")
        self.action_low = _bound(action_low, d_a, "action_low")
        self.action_high = _bound(action_high, d_a, "action_high")
        self.env_id = env_id
        self.metadata: dict[str, Any] = dict(metadata or {})
        has_lp = first.behavior_log_prob is not None
        for i, ep in enumerate(self.episodes):
            if ep.observations.shape[1] != d_s or ep.actions.shape[1] != d_a:
                raise DatasetValidationError(
                    f"episode {i}: observations/actions have {ep.observations.shape[1]}/"
                    f"{ep.actions.shape[1]} columns, episode 0 has {d_s}/{d_a}"
                )
            if (ep.behavior_log_prob is not None) != has_lp:
                raise DatasetValidationError(
                    f"episode {i}: field 'behavior_log_prob' must be given for all episodes or none"
                )
            ep.validate(i, self.action_low, self.action_high)

    # ------------------------------------------------------------------ properties
    @property
    def n_episodes(self) -> int:
        """Number of episodes."""
        return len(self.episodes)

    @property
    def n_transitions(self) -> int:
        """Number of transitions (sum of the episode lengths; none is dropped)."""
        return sum(ep.length for ep in self.episodes)

    @property
    def observation_dim(self) -> int:
        """State dimension ``d_s``."""
        return len(self.observation_names)

    @property
    def action_dim(self) -> int:
        """Action dimension ``d_a``."""
        return len(self.action_names)

    @property
    def has_behavior_log_prob(self) -> bool:
        """Whether the exact behaviour log-probabilities are stored."""
        return self.episodes[0].behavior_log_prob is not None

    def __len__(self) -> int:
        return self.n_episodes

    def __iter__(self) -> Iterator[Episode]:
        return iter(self.episodes)

    def __getitem__(self, index: int) -> Episode:
        return self.episodes[index]

    def describe(self) -> dict[str, Any]:
        """Summary numbers (for logs and the CLI)."""
        lengths = np.array([ep.length for ep in self.episodes])
        returns = np.array([float(ep.rewards.sum()) for ep in self.episodes])
        return {
            "n_episodes": self.n_episodes,
            "n_transitions": self.n_transitions,
            "observation_dim": self.observation_dim,
            "action_dim": self.action_dim,
            "mean_length": float(lengths.mean()),
            "mean_return": float(returns.mean()),
            "env_id": self.env_id,
        }

    # ------------------------------------------------------------------ transforms
    def _like(self, episodes: Iterable[Episode]) -> OfflineDataset:
        return OfflineDataset(
            episodes,
            observation_names=self.observation_names,
            action_names=self.action_names,
            action_low=self.action_low,
            action_high=self.action_high,
            env_id=self.env_id,
            metadata=self.metadata,
        )

    def subset(self, indices: Sequence[int] | NDArray[np.integer[Any]]) -> OfflineDataset:
        """The dataset made of the episodes at ``indices`` (in that order)."""
        return self._like(self.episodes[int(i)] for i in indices)

    def without_behavior_log_prob(self) -> OfflineDataset:
        """The same episodes with ``behavior_log_prob`` removed (to test density estimation)."""
        return self._like(dataclasses.replace(ep, behavior_log_prob=None) for ep in self.episodes)

    def split_indices(
        self, test_fraction: float, rng: np.random.Generator
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Sorted episode indices of (train, test) for :meth:`split`."""
        if not 0.0 < test_fraction < 1.0:
            raise ValueError(f"test_fraction must be in (0, 1), got {test_fraction}")
        if self.n_episodes < 2:
            raise ValueError("cannot split a dataset of fewer than 2 episodes")
        order = rng.permutation(self.n_episodes)
        n_test = min(max(1, round(test_fraction * self.n_episodes)), self.n_episodes - 1)
        return np.sort(order[n_test:]), np.sort(order[:n_test])

    def split(
        self, test_fraction: float, rng: np.random.Generator
    ) -> tuple[OfflineDataset, OfflineDataset]:
        """Split by episode into (train, test); the report uses an 80/20 split.

        Whole episodes go to one side, so no trajectory leaks across the split. At least one
        episode goes to each side.
        """
        train, test = self.split_indices(test_fraction, rng)
        return self.subset(train), self.subset(test)

    def transitions(self) -> Transitions:
        """All transitions as flat arrays (see :class:`~neurorl.offline.episodes.Transitions`)."""
        eps = self.episodes
        return Transitions(
            observations=np.concatenate([ep.observations[:-1] for ep in eps]),
            actions=np.concatenate([ep.actions for ep in eps]),
            rewards=np.concatenate([ep.rewards for ep in eps]),
            next_observations=np.concatenate([ep.observations[1:] for ep in eps]),
            terminals=np.concatenate([ep.terminations for ep in eps]).astype(np.float32),
            episode_index=np.concatenate(
                [np.full(ep.length, i, dtype=np.int64) for i, ep in enumerate(eps)]
            ),
            step_index=np.concatenate([np.arange(ep.length, dtype=np.int64) for ep in eps]),
        )

    # ------------------------------------------------------------------ files
    def to_frame(self) -> pd.DataFrame:
        """One row per transition, in the Parquet schema of :mod:`neurorl.offline.dataset_io`."""
        return dataset_io.to_frame(self)

    def write_parquet(self, path: str | Path) -> Path:
        """Write as Parquet (schema in :mod:`~neurorl.offline.dataset_io`); returns the path."""
        return dataset_io.write_parquet(self, path)

    @classmethod
    def read_parquet(cls, path: str | Path) -> OfflineDataset:
        """Read a dataset written by :meth:`write_parquet` (or built by hand in its schema)."""
        return dataset_io.read_parquet(cls, path)

    @classmethod
    def from_frame(
        cls, frame: pd.DataFrame, meta: Mapping[str, Any] | None = None, source: str = "frame"
    ) -> OfflineDataset:
        """Build from a per-transition frame in the Parquet schema.

        Feature names come from the ``obs.*`` and ``action.*`` columns (in column order).
        ``meta`` is the optional metadata dict (``env_id``, ``action_low``...).
        """
        return dataset_io.from_frame(cls, frame, meta, source)

    def write_npz(self, path: str | Path) -> Path:
        """Write the concatenated episode arrays plus ``episode_lengths`` and metadata JSON."""
        return dataset_io.write_npz(self, path)

    @classmethod
    def read_npz(cls, path: str | Path) -> OfflineDataset:
        """Read a dataset written by :meth:`write_npz`."""
        return dataset_io.read_npz(cls, path)

    @classmethod
    def load(cls, path: str | Path) -> OfflineDataset:
        """Read ``.parquet`` or ``.npz`` by extension, or ``minari:<dataset id>``."""
        return dataset_io.load(cls, path)

    def save(self, path: str | Path) -> Path:
        """Write ``.parquet`` or ``.npz`` by extension."""
        return dataset_io.save(self, path)


def from_minari(dataset_id: str, root: str | Path | None = None) -> OfflineDataset:
    """Read a Minari dataset from local disk only (never downloads).

    Needs the optional ``minari`` package. ``root`` overrides ``$MINARI_DATASETS_PATH``. The
    environment id is taken from the dataset's env spec when it has one.
    """
    return dataset_io.read_minari(OfflineDataset, dataset_id, root)


# ---------------------------------------------------------------------- helpers
def _names(names: Sequence[str] | None, dim: int, what: str) -> tuple[str, ...]:
    if names is None:
        return tuple(str(i) for i in range(dim))
    if len(names) != dim:
        raise DatasetValidationError(f"{what} has {len(names)} names for {dim} columns")
    return tuple(str(n) for n in names)


def _bound(values: Any, dim: int, what: str) -> FloatArray | None:
    if values is None:
        return None
    array = np.broadcast_to(np.asarray(values, dtype=np.float32).reshape(-1), (dim,)).copy()
    return array
