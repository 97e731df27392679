"""Episode-centred offline datasets: validation, splitting, normalisation and file formats.

An :class:`OfflineDataset` is a tuple of :class:`Episode` objects plus dataset metadata. It is
numpy-only (no torch), so data builders (the pool task) can depend on it without the ``deep``
extra. Every logged transition is kept: an episode of ``T`` steps stores ``T + 1`` observations,
so the last transition of a *truncated* (timed-out) episode keeps its next observation and is
not dropped (d3rlpy 2.8.1 loses it, and a one-step timed-out episode vanishes there entirely).

Episode arrays (one episode of ``T >= 1`` steps, ``d_s`` state and ``d_a`` action dimensions)::

    observations       (T + 1, d_s) float32   s_0 ... s_T (s_T is the final observation)
    actions            (T, d_a)     float32   a_0 ... a_{T-1}
    rewards            (T,)         float32   r_0 ... r_{T-1} (reward of the transition t -> t+1)
    terminations       (T,)         bool      True only at the last step, when s_T is terminal
    truncations        (T,)         bool      True only at the last step, when cut by a time limit
    behavior_log_prob  (T,)         float64   optional log pi_b(a_t | s_t), when known exactly

The transition ``(s_t, a_t, r_t, s_{t+1}, d_t)`` uses ``d_t = terminations[t]``: a truncation is
not a terminal, so the Bellman target still bootstraps from ``s_{t+1}``.

Parquet schema (:meth:`OfflineDataset.write_parquet` / :meth:`OfflineDataset.read_parquet`), one
row per transition, rows ordered by ``(episode, step)``:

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
import json
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import pandas as pd
from numpy.typing import NDArray

FloatArray = NDArray[np.float32]
BoolArray = NDArray[np.bool_]
METADATA_KEY = b"neurorl.offline"
FORMAT_VERSION = 1


class DatasetValidationError(ValueError):
    """A dataset is malformed; the message names the episode and the field."""


class Transitions(NamedTuple):
    """All transitions of a dataset as flat arrays (``N`` transitions)."""

    observations: FloatArray  # (N, d_s)  s_t
    actions: FloatArray  # (N, d_a)  a_t
    rewards: FloatArray  # (N,)      r_t
    next_observations: FloatArray  # (N, d_s)  s_{t+1}
    terminals: FloatArray  # (N,)      1.0 where s_{t+1} is terminal, else 0.0
    episode_index: NDArray[np.int64]  # (N,)  which episode each transition comes from
    step_index: NDArray[np.int64]  # (N,)  t within its episode


@dataclass(frozen=True, slots=True, eq=False)
class Episode:
    """One logged episode (shapes in the module docstring); validated on construction."""

    observations: FloatArray
    """States ``s_0 .. s_T``, shape ``(T + 1, d_s)``."""
    actions: FloatArray
    """Actions ``a_0 .. a_{T-1}``, shape ``(T, d_a)``."""
    rewards: FloatArray
    """Rewards ``r_0 .. r_{T-1}``, shape ``(T,)``."""
    terminations: BoolArray
    """``True`` at the last step when ``s_T`` is terminal, shape ``(T,)``."""
    truncations: BoolArray
    """``True`` at the last step when a time limit cut the episode, shape ``(T,)``."""
    behavior_log_prob: NDArray[np.float64] | None = None
    """``log pi_b(a_t|s_t)`` when the behaviour policy is known, shape ``(T,)``; else ``None``."""
    metadata: Mapping[str, Any] = field(default_factory=dict)
    """Free per-episode metadata (subject, block, seed...), JSON-serialisable."""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "observations", _as_2d_float(self.observations))
        set_(self, "actions", _as_2d_float(self.actions))
        set_(self, "rewards", np.asarray(self.rewards, dtype=np.float32).reshape(-1))
        set_(self, "terminations", np.asarray(self.terminations, dtype=bool).reshape(-1))
        set_(self, "truncations", np.asarray(self.truncations, dtype=bool).reshape(-1))
        if self.behavior_log_prob is not None:
            lp = np.asarray(self.behavior_log_prob, dtype=np.float64).reshape(-1)
            set_(self, "behavior_log_prob", lp)
        set_(self, "metadata", dict(self.metadata))

    @property
    def length(self) -> int:
        """Number of transitions ``T``."""
        return int(self.actions.shape[0])

    @property
    def terminated(self) -> bool:
        """Whether the final observation is terminal."""
        return bool(self.terminations[-1]) if self.length else False

    def discounted_return(self, gamma: float) -> float:
        r"""The return :math:`G = \sum_t \gamma^t r_t`."""
        return float(np.sum(self.rewards.astype(np.float64) * gamma ** np.arange(self.length)))

    def validate(self, index: int, action_low: Any = None, action_high: Any = None) -> None:
        """Raise :class:`DatasetValidationError` naming episode ``index`` and the field."""
        where = f"episode {index}"
        n_steps = self.length
        if n_steps == 0:
            raise DatasetValidationError(f"{where}: empty episode (field 'actions' has 0 steps)")
        expected = {
            "observations": n_steps + 1,
            "rewards": n_steps,
            "terminations": n_steps,
            "truncations": n_steps,
        }
        if self.behavior_log_prob is not None:
            expected["behavior_log_prob"] = n_steps
        for name, length in expected.items():
            got = getattr(self, name).shape[0]
            if got != length:
                raise DatasetValidationError(
                    f"{where}: field {name!r} has length {got}, expected {length} "
                    f"({n_steps} actions)"
                )
        for name in ("observations", "actions", "rewards", "behavior_log_prob"):
            values = getattr(self, name)
            if values is not None and not np.all(np.isfinite(values)):
                bad = int(np.argwhere(~np.isfinite(values))[0][0])
                raise DatasetValidationError(f"{where}: field {name!r} has NaN/inf at step {bad}")
        for name in ("terminations", "truncations"):
            if np.any(getattr(self, name)[:-1]):
                step = int(np.argmax(getattr(self, name)))
                raise DatasetValidationError(
                    f"{where}: field {name!r} is True at step {step} before the last step "
                    f"{n_steps - 1}; split the episode there"
                )
        if self.terminations[-1] and self.truncations[-1]:
            raise DatasetValidationError(
                f"{where}: the last step is flagged both terminal and timeout; choose one"
            )
        self._validate_bounds(where, action_low, action_high)

    def _validate_bounds(self, where: str, low: Any, high: Any) -> None:
        for bound, name, bad in ((low, "low", np.less), (high, "high", np.greater)):
            if bound is None:
                continue
            outside = bad(self.actions, np.asarray(bound, dtype=np.float32))
            if np.any(outside):
                step, dim = (int(i) for i in np.argwhere(outside)[0])
                raise DatasetValidationError(
                    f"{where}: field 'actions' step {step} dimension {dim} = "
                    f"{self.actions[step, dim]:.6g} is outside the action bound "
                    f"action_{name}={np.asarray(bound).reshape(-1)[dim % np.size(bound)]:.6g}"
                )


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
        """All transitions as flat arrays (see :class:`Transitions`)."""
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

    # ------------------------------------------------------------------ metadata
    def _metadata_json(self) -> str:
        return json.dumps(
            {
                "version": FORMAT_VERSION,
                "observation_names": list(self.observation_names),
                "action_names": list(self.action_names),
                "action_low": None if self.action_low is None else self.action_low.tolist(),
                "action_high": None if self.action_high is None else self.action_high.tolist(),
                "env_id": self.env_id,
                "metadata": self.metadata,
                "episode_metadata": [dict(ep.metadata) for ep in self.episodes],
            }
        )

    # ------------------------------------------------------------------ parquet
    def to_frame(self) -> pd.DataFrame:
        """One row per transition, in the Parquet schema of the module docstring."""
        tr = self.transitions()
        columns: dict[str, Any] = {"episode": tr.episode_index, "step": tr.step_index}
        for j, name in enumerate(self.observation_names):
            columns[f"obs.{name}"] = tr.observations[:, j]
        for j, name in enumerate(self.observation_names):
            columns[f"next_obs.{name}"] = tr.next_observations[:, j]
        for j, name in enumerate(self.action_names):
            columns[f"action.{name}"] = tr.actions[:, j]
        columns["reward"] = tr.rewards
        columns["terminal"] = np.concatenate([ep.terminations for ep in self.episodes])
        columns["timeout"] = np.concatenate([ep.truncations for ep in self.episodes])
        if self.has_behavior_log_prob:
            columns["behavior_log_prob"] = np.concatenate(
                [ep.behavior_log_prob for ep in self.episodes if ep.behavior_log_prob is not None]
            )
        return pd.DataFrame(columns)

    def write_parquet(self, path: str | Path) -> Path:
        """Write the dataset as Parquet (schema in the module docstring); returns the path."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(self.to_frame(), preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[METADATA_KEY] = self._metadata_json().encode()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table.replace_schema_metadata(meta), path)
        return path

    @classmethod
    def read_parquet(cls, path: str | Path) -> OfflineDataset:
        """Read a dataset written by :meth:`write_parquet` (or built by hand in its schema)."""
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(METADATA_KEY)
        meta: dict[str, Any] = json.loads(raw) if raw else {}
        return cls.from_frame(table.to_pandas(), meta, source=str(path))

    @classmethod
    def from_frame(
        cls, frame: pd.DataFrame, meta: Mapping[str, Any] | None = None, source: str = "frame"
    ) -> OfflineDataset:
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
            raise DatasetValidationError(
                f"{source}: missing columns {missing or ['obs.* / action.*']}"
            )
        frame = frame.sort_values(["episode", "step"], kind="stable")
        episode_meta = meta.get("episode_metadata") or []
        episodes = [
            _episode_from_rows(rows, names, act_cols, f"{source}: episode {ep_id}", episode_meta, k)
            for k, (ep_id, rows) in enumerate(frame.groupby("episode", sort=True))
        ]
        return cls(
            episodes,
            observation_names=names,
            action_names=[c[7:] for c in act_cols],
            action_low=meta.get("action_low"),
            action_high=meta.get("action_high"),
            env_id=meta.get("env_id"),
            metadata=meta.get("metadata"),
        )

    # ------------------------------------------------------------------ npz
    def write_npz(self, path: str | Path) -> Path:
        """Write the concatenated episode arrays plus ``episode_lengths`` and metadata JSON."""
        eps = self.episodes
        arrays: dict[str, Any] = {
            "observations": np.concatenate([ep.observations for ep in eps]),
            "actions": np.concatenate([ep.actions for ep in eps]),
            "rewards": np.concatenate([ep.rewards for ep in eps]),
            "terminations": np.concatenate([ep.terminations for ep in eps]),
            "truncations": np.concatenate([ep.truncations for ep in eps]),
            "episode_lengths": np.array([ep.length for ep in eps], dtype=np.int64),
            "metadata": np.array(self._metadata_json()),
        }
        if self.has_behavior_log_prob:
            arrays["behavior_log_prob"] = np.concatenate(
                [ep.behavior_log_prob for ep in eps if ep.behavior_log_prob is not None]
            )
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path

    @classmethod
    def read_npz(cls, path: str | Path) -> OfflineDataset:
        """Read a dataset written by :meth:`write_npz`."""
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
        return cls(
            episodes,
            observation_names=meta["observation_names"],
            action_names=meta["action_names"],
            action_low=meta.get("action_low"),
            action_high=meta.get("action_high"),
            env_id=meta.get("env_id"),
            metadata=meta.get("metadata"),
        )

    @classmethod
    def load(cls, path: str | Path) -> OfflineDataset:
        """Read ``.parquet`` or ``.npz`` by extension, or ``minari:<dataset id>``."""
        text = str(path)
        if text.startswith("minari:"):
            return from_minari(text.removeprefix("minari:"))
        suffix = Path(text).suffix.lower()
        if not Path(text).exists():
            raise FileNotFoundError(f"dataset file {text} does not exist")
        if suffix == ".parquet":
            return cls.read_parquet(text)
        if suffix == ".npz":
            return cls.read_npz(text)
        raise ValueError(f"{text}: unknown dataset format {suffix!r}; use .parquet or .npz")

    def save(self, path: str | Path) -> Path:
        """Write ``.parquet`` or ``.npz`` by extension."""
        suffix = Path(path).suffix.lower()
        if suffix == ".parquet":
            return self.write_parquet(path)
        if suffix == ".npz":
            return self.write_npz(path)
        raise ValueError(f"{path}: unknown dataset format {suffix!r}; use .parquet or .npz")


# ---------------------------------------------------------------------- normalisation
@dataclass(frozen=True, slots=True)
class Normalizer:
    r"""State and action scaling fitted on the training split only, saved with the model.

    States: ``"standard"`` gives :math:`(s - \mu)/(\sigma + \epsilon)` (sfujim/TD3_BC, eps 1e-3);
    ``"minmax"`` gives :math:`(s - lo)/(hi - lo + \epsilon)` in [0, 1], the billiards report's
    column-wise min-max (§3.2); ``"none"`` is the identity. Actions are always mapped affinely to
    [-1, 1], :math:`a_n = 2(a - lo)/(hi - lo) - 1`, so a tanh policy can reach them (the report's
    [0, 1] action scaling is incompatible with tanh; spec §3); ``lo, hi`` are the dataset's action
    bounds when given, else the training-split min/max. Outputs are mapped back with
    :meth:`denormalize_action`.
    """

    state_shift: tuple[float, ...]
    """Subtracted from each state feature."""
    state_scale: tuple[float, ...]
    """Divides each shifted state feature."""
    action_low: tuple[float, ...]
    """Action value mapped to -1."""
    action_high: tuple[float, ...]
    """Action value mapped to +1."""
    state_kind: str = "standard"
    """How the state statistics were fitted: standard, minmax or none."""

    @classmethod
    def fit(
        cls,
        train: OfflineDataset,
        state_kind: Literal["standard", "minmax", "none"] = "standard",
        eps: float = 1e-3,
    ) -> Normalizer:
        """Fit on the training split's states ``s_0 .. s_T`` and actions."""
        states = np.concatenate([ep.observations for ep in train.episodes]).astype(np.float64)
        actions = np.concatenate([ep.actions for ep in train.episodes]).astype(np.float64)
        if state_kind == "standard":
            shift, scale = states.mean(0), states.std(0) + eps
        elif state_kind == "minmax":
            shift, scale = states.min(0), states.max(0) - states.min(0) + eps
        elif state_kind == "none":
            shift, scale = np.zeros(states.shape[1]), np.ones(states.shape[1])
        else:
            raise ValueError(f"state_kind must be standard, minmax or none, got {state_kind!r}")
        low = train.action_low if train.action_low is not None else actions.min(0)
        high = train.action_high if train.action_high is not None else actions.max(0)
        # a constant action dimension would divide by zero: widen it symmetrically
        same = np.asarray(high) - np.asarray(low) <= 1e-8
        low, high = np.where(same, low - 1.0, low), np.where(same, high + 1.0, high)
        return cls(
            tuple(map(float, shift)),
            tuple(map(float, scale)),
            tuple(map(float, low)),
            tuple(map(float, high)),
            state_kind,
        )

    def normalize_observation(self, obs: NDArray[Any]) -> FloatArray:
        """Scale states (any leading shape, last axis ``d_s``)."""
        out: FloatArray = (
            (np.asarray(obs, np.float64) - self.state_shift) / np.asarray(self.state_scale)
        ).astype(np.float32)
        return out

    def normalize_action(self, action: NDArray[Any]) -> FloatArray:
        """Map actions to [-1, 1] (values outside the fitted range map outside)."""
        low, high = np.asarray(self.action_low), np.asarray(self.action_high)
        out: FloatArray = (
            2.0 * (np.asarray(action, np.float64) - low) / (high - low) - 1.0
        ).astype(np.float32)
        return out

    def denormalize_action(self, action: NDArray[Any]) -> FloatArray:
        """Map [-1, 1] actions back to the dataset's units."""
        low, high = np.asarray(self.action_low), np.asarray(self.action_high)
        out: FloatArray = (
            (np.asarray(action, np.float64) + 1.0) * 0.5 * (high - low) + low
        ).astype(np.float32)
        return out

    @property
    def action_log_jacobian(self) -> float:
        r"""The log-Jacobian log |da_n/da| = :math:`\sum_i \log(2/(hi_i - lo_i))`, for densities across scalings."""
        width = np.asarray(self.action_high) - np.asarray(self.action_low)
        return float(np.sum(np.log(2.0 / width)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form (stored in checkpoints and saved policies)."""
        return {
            "state_shift": list(self.state_shift),
            "state_scale": list(self.state_scale),
            "action_low": list(self.action_low),
            "action_high": list(self.action_high),
            "state_kind": self.state_kind,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Normalizer:
        """Inverse of :meth:`to_dict`."""
        return cls(
            tuple(data["state_shift"]),
            tuple(data["state_scale"]),
            tuple(data["action_low"]),
            tuple(data["action_high"]),
            str(data.get("state_kind", "standard")),
        )


def normalized_transitions(data: OfflineDataset, norm: Normalizer) -> Transitions:
    """The dataset's transitions with states and actions scaled by ``norm``."""
    tr = data.transitions()
    return tr._replace(
        observations=norm.normalize_observation(tr.observations),
        next_observations=norm.normalize_observation(tr.next_observations),
        actions=norm.normalize_action(tr.actions),
    )


# ---------------------------------------------------------------------- minari
def from_minari(dataset_id: str, root: str | Path | None = None) -> OfflineDataset:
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
    return OfflineDataset(
        episodes,
        action_low=getattr(space, "low", None),
        action_high=getattr(space, "high", None),
        env_id=None if spec is None else spec.id,
        metadata={"source": f"minari:{dataset_id}"},
    )


# ---------------------------------------------------------------------- helpers
def _as_2d_float(values: Any) -> FloatArray:
    array = np.asarray(values, dtype=np.float32)
    return array.reshape(-1, 1) if array.ndim == 1 else array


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
