"""Dataset files: the Parquet schema, the NPZ layout and local Minari datasets (no torch).

The writers read any episode collection with the attributes of :class:`EpisodeData` (in practice an
:class:`~neurorl.offline.dataset.OfflineDataset`); the readers build their result with the
``build`` callable they are given (``OfflineDataset`` itself, whose ``read_parquet``, ``read_npz``,
``from_frame``, ``load`` and ``from_minari`` call them), so this module needs only
:mod:`neurorl.offline.episodes`.

Parquet schema (:func:`write_parquet` / :func:`read_parquet`), one row per transition, rows
ordered by ``(episode, step)``:

=====================  ========  ==========================================================
column                 type      meaning
=====================  ========  ==========================================================
``episode``            int64     episode index, 0 .. n_episodes - 1
``step``               int64     step within the episode, 0 .. T - 1
``obs.<name>``         float32   one column per state feature, ``s_t``
``next_obs.<name>``    float32   the same features at ``s_{t+1}``
``action.<name>``      float32   one column per action dimension, ``a_t``
``reward``             float32   ``r_t``
``terminal``           bool      ``s_{t+1}`` is terminal (only the last step of an episode)
``timeout``            bool      the episode was cut after this step (only the last step)
``behavior_log_prob``  float64   optional, ``log pi_b(a_t | s_t)``
=====================  ========  ==========================================================

Within an episode, ``next_obs`` of step ``t`` must equal ``obs`` of step ``t + 1`` (checked).
Dataset metadata (feature names, action bounds, environment id, per-episode metadata) is stored as
JSON under the key ``b"neurorl.offline"`` of the Parquet schema metadata. The NPZ format stores
the concatenated episode arrays plus ``episode_lengths`` and the same JSON as ``metadata``.
Minari datasets are read from local disk only (never downloaded), with the optional ``minari``
package.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np
import pandas as pd

from neurorl.offline.episodes import DatasetValidationError, Episode, FloatArray, Transitions

METADATA_KEY = b"neurorl.offline"
FORMAT_VERSION = 1

DatasetT = TypeVar("DatasetT")
"""The dataset type a reader builds (the return type of its ``build`` callable)."""


class EpisodeData(Protocol):
    """What the writers read from a dataset (the attributes of ``OfflineDataset``)."""

    episodes: tuple[Episode, ...]
    observation_names: tuple[str, ...]
    action_names: tuple[str, ...]
    action_low: FloatArray | None
    action_high: FloatArray | None
    env_id: str | None
    metadata: dict[str, Any]

    @property
    def has_behavior_log_prob(self) -> bool:
        """Whether the exact behaviour log-probabilities are stored."""
        ...

    def transitions(self) -> Transitions:
        """All transitions as flat arrays."""
        ...


# ---------------------------------------------------------------------- metadata
def _metadata_json(data: EpisodeData) -> str:
    return json.dumps(
        {
            "version": FORMAT_VERSION,
            "observation_names": list(data.observation_names),
            "action_names": list(data.action_names),
            "action_low": None if data.action_low is None else data.action_low.tolist(),
            "action_high": None if data.action_high is None else data.action_high.tolist(),
            "env_id": data.env_id,
            "metadata": data.metadata,
            "episode_metadata": [dict(ep.metadata) for ep in data.episodes],
        }
    )


# ---------------------------------------------------------------------- parquet
def to_frame(data: EpisodeData) -> pd.DataFrame:
    """One row per transition, in the Parquet schema of the module docstring."""
    tr = data.transitions()
    columns: dict[str, Any] = {"episode": tr.episode_index, "step": tr.step_index}
    for j, name in enumerate(data.observation_names):
        columns[f"obs.{name}"] = tr.observations[:, j]
    for j, name in enumerate(data.observation_names):
        columns[f"next_obs.{name}"] = tr.next_observations[:, j]
    for j, name in enumerate(data.action_names):
        columns[f"action.{name}"] = tr.actions[:, j]
    columns["reward"] = tr.rewards
    columns["terminal"] = np.concatenate([ep.terminations for ep in data.episodes])
    columns["timeout"] = np.concatenate([ep.truncations for ep in data.episodes])
    if data.has_behavior_log_prob:
        columns["behavior_log_prob"] = np.concatenate(
            [ep.behavior_log_prob for ep in data.episodes if ep.behavior_log_prob is not None]
        )
    return pd.DataFrame(columns)


def write_parquet(data: EpisodeData, path: str | Path) -> Path:
    """Write the dataset as Parquet (schema in the module docstring); returns the path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(to_frame(data), preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[METADATA_KEY] = _metadata_json(data).encode()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table.replace_schema_metadata(meta), path)
    return path


def read_parquet(build: Callable[..., DatasetT], path: str | Path) -> DatasetT:
    """Read a dataset written by :func:`write_parquet` (or built by hand in its schema)."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    raw = (table.schema.metadata or {}).get(METADATA_KEY)
    meta: dict[str, Any] = json.loads(raw) if raw else {}
    return from_frame(build, table.to_pandas(), meta, source=str(path))


def from_frame(
    build: Callable[..., DatasetT],
    frame: pd.DataFrame,
    meta: Mapping[str, Any] | None = None,
    source: str = "frame",
) -> DatasetT:
    """Build from a per-transition frame in the Parquet schema.

    Feature names come from the ``obs.*`` and ``action.*`` columns (in column order).
    ``meta`` is the optional metadata dict (``env_id``, ``action_low``...).
    """
    meta = dict(meta or {})
    obs_cols = [c for c in frame.columns if c.startswith("obs.")]
    act_cols = [c for c in frame.columns if c.startswith("action.")]
    names = [c[4:] for c in obs_cols]
    required = ["episode", "step", "reward", "terminal", "timeout"]
    missing = [c for c in required if c not in frame.columns]
    missing += [f"next_obs.{n}" for n in names if f"next_obs.{n}" not in frame.columns]
    if missing or not obs_cols or not act_cols:
        raise DatasetValidationError(f"{source}: missing columns {missing or ['obs.* / action.*']}")
    frame = frame.sort_values(["episode", "step"], kind="stable")
    episode_meta = meta.get("episode_metadata") or []
    episodes = [
        _episode_from_rows(rows, names, act_cols, f"{source}: episode {ep_id}", episode_meta, k)
        for k, (ep_id, rows) in enumerate(frame.groupby("episode", sort=True))
    ]
    return build(
        episodes,
        observation_names=names,
        action_names=[c[7:] for c in act_cols],
        action_low=meta.get("action_low"),
        action_high=meta.get("action_high"),
        env_id=meta.get("env_id"),
        metadata=meta.get("metadata"),
    )


def _episode_from_rows(
    rows: pd.DataFrame,
    names: Sequence[str],
    act_cols: Sequence[str],
    where: str,
    episode_meta: Sequence[Mapping[str, Any]],
    k: int,
) -> Episode:
    steps = rows["step"].to_numpy()
    if not np.array_equal(steps, np.arange(len(rows))):
        raise DatasetValidationError(f"{where}: field 'step' must run 0..{len(rows) - 1}")
    obs = rows[[f"obs.{n}" for n in names]].to_numpy(np.float32)
    nxt = rows[[f"next_obs.{n}" for n in names]].to_numpy(np.float32)
    mismatch = ~np.isclose(nxt[:-1], obs[1:], rtol=1e-5, atol=1e-6, equal_nan=True)
    if np.any(mismatch):
        step = int(np.argwhere(mismatch)[0][0])
        raise DatasetValidationError(
            f"{where}: field 'next_obs' at step {step} differs from 'obs' at step {step + 1}"
        )
    lp = rows["behavior_log_prob"].to_numpy() if "behavior_log_prob" in rows else None
    return Episode(
        observations=np.concatenate([obs, nxt[-1:]]),
        actions=rows[list(act_cols)].to_numpy(np.float32),
        rewards=rows["reward"].to_numpy(np.float32),
        terminations=rows["terminal"].to_numpy(bool),
        truncations=rows["timeout"].to_numpy(bool),
        behavior_log_prob=lp,
        metadata=episode_meta[k] if k < len(episode_meta) else {},
    )


# ---------------------------------------------------------------------- npz
def write_npz(data: EpisodeData, path: str | Path) -> Path:
    """Write the concatenated episode arrays plus ``episode_lengths`` and metadata JSON."""
    eps = data.episodes
    arrays: dict[str, Any] = {
        "observations": np.concatenate([ep.observations for ep in eps]),
        "actions": np.concatenate([ep.actions for ep in eps]),
        "rewards": np.concatenate([ep.rewards for ep in eps]),
        "terminations": np.concatenate([ep.terminations for ep in eps]),
        "truncations": np.concatenate([ep.truncations for ep in eps]),
        "episode_lengths": np.array([ep.length for ep in eps], dtype=np.int64),
        "metadata": np.array(_metadata_json(data)),
    }
    if data.has_behavior_log_prob:
        arrays["behavior_log_prob"] = np.concatenate(
            [ep.behavior_log_prob for ep in eps if ep.behavior_log_prob is not None]
        )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as fh:
        np.savez_compressed(fh, **arrays)
    return path


def read_npz(build: Callable[..., DatasetT], path: str | Path) -> DatasetT:
    """Read a dataset written by :func:`write_npz`."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["metadata"]))
    lengths = arrays["episode_lengths"]
    ep_meta = meta.get("episode_metadata") or [{}] * len(lengths)
    episodes, step0 = [], 0
    for i, n_steps in enumerate(lengths):
        n_steps = int(n_steps)
        obs0 = step0 + i  # each earlier episode stored one extra (final) observation
        lp = arrays.get("behavior_log_prob")
        episodes.append(
            Episode(
                observations=arrays["observations"][obs0 : obs0 + n_steps + 1],
                actions=arrays["actions"][step0 : step0 + n_steps],
                rewards=arrays["rewards"][step0 : step0 + n_steps],
                terminations=arrays["terminations"][step0 : step0 + n_steps],
                truncations=arrays["truncations"][step0 : step0 + n_steps],
                behavior_log_prob=None if lp is None else lp[step0 : step0 + n_steps],
                metadata=ep_meta[i],
            )
        )
        step0 += n_steps
    return build(
        episodes,
        observation_names=meta["observation_names"],
        action_names=meta["action_names"],
        action_low=meta.get("action_low"),
        action_high=meta.get("action_high"),
        env_id=meta.get("env_id"),
        metadata=meta.get("metadata"),
    )


# ---------------------------------------------------------------------- minari
def read_minari(
    build: Callable[..., DatasetT], dataset_id: str, root: str | Path | None = None
) -> DatasetT:
    """Read a Minari dataset from local disk only (never downloads).

    Needs the optional ``minari`` package. ``root`` overrides ``$MINARI_DATASETS_PATH``. The
    environment id is taken from the dataset's env spec when it has one.
    """
    try:
        import minari  # type: ignore[import-not-found, unused-ignore]
    except ImportError as exc:
        raise ImportError("reading Minari datasets needs `pip install minari[hdf5]`") from exc
    import os

    previous = os.environ.get("MINARI_DATASETS_PATH")
    if root is not None:
        os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        source = minari.load_dataset(dataset_id, download=False)
    finally:
        if root is not None and previous is None:
            del os.environ["MINARI_DATASETS_PATH"]
        elif root is not None and previous is not None:
            os.environ["MINARI_DATASETS_PATH"] = previous
    episodes = [
        Episode(
            observations=np.asarray(ep.observations, dtype=np.float32),
            actions=np.asarray(ep.actions, dtype=np.float32),
            rewards=np.asarray(ep.rewards),
            terminations=np.asarray(ep.terminations),
            truncations=np.asarray(ep.truncations),
            metadata={"minari_id": int(ep.id)},
        )
        for ep in source.iterate_episodes()
    ]
    spec = getattr(source, "env_spec", None)
    space = source.action_space
    return build(
        episodes,
        action_low=getattr(space, "low", None),
        action_high=getattr(space, "high", None),
        env_id=None if spec is None else spec.id,
        metadata={"source": f"minari:{dataset_id}"},
    )


# ---------------------------------------------------------------------- by extension
def load(build: Callable[..., DatasetT], path: str | Path) -> DatasetT:
    """Read ``.parquet`` or ``.npz`` by extension, or ``minari:<dataset id>``."""
    text = str(path)
    if text.startswith("minari:"):
        return read_minari(build, text.removeprefix("minari:"))
    suffix = Path(text).suffix.lower()
    if not Path(text).exists():
        raise FileNotFoundError(f"dataset file {text} does not exist")
    if suffix == ".parquet":
        return read_parquet(build, text)
    if suffix == ".npz":
        return read_npz(build, text)
    raise ValueError(f"{text}: unknown dataset format {suffix!r}; use .parquet or .npz")


def save(data: EpisodeData, path: str | Path) -> Path:
    """Write ``.parquet`` or ``.npz`` by extension."""
    suffix = Path(path).suffix.lower()
    if suffix == ".parquet":
        return write_parquet(data, path)
    if suffix == ".npz":
        return write_npz(data, path)
    raise ValueError(f"{path}: unknown dataset format {suffix!r}; use .parquet or .npz")
