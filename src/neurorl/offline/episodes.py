"""One logged episode: its arrays, the transition convention and its validation (numpy only).

An :class:`Episode` keeps every logged transition: an episode of ``T`` steps stores ``T + 1``
observations, so the last transition of a *truncated* (timed-out) episode keeps its next
observation and is not dropped (d3rlpy 2.8.1 loses it, and a one-step timed-out episode vanishes
there entirely). Episodes are collected in an :class:`~neurorl.offline.dataset.OfflineDataset`.

Episode arrays (one episode of ``T >= 1`` steps, ``d_s`` state and ``d_a`` action dimensions)::

    observations       (T + 1, d_s) float32   s_0 ... s_T (s_T is the final observation)
    actions            (T, d_a)     float32   a_0 ... a_{T-1}
    rewards            (T,)         float32   r_0 ... r_{T-1} (reward of the transition t -> t+1)
    terminations       (T,)         bool      True only at the last step, when s_T is terminal
    truncations        (T,)         bool      True only at the last step, when cut by a time limit
    behavior_log_prob  (T,)         float64   optional log pi_b(a_t | s_t), when known exactly

The transition ``(s_t, a_t, r_t, s_{t+1}, d_t)`` uses ``d_t = terminations[t]``: a truncation is
not a terminal, so the Bellman target still bootstraps from ``s_{t+1}``. :class:`Transitions`
holds a dataset's transitions as flat arrays; a malformed episode raises
:class:`DatasetValidationError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float32]
BoolArray = NDArray[np.bool_]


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


def _as_2d_float(values: Any) -> FloatArray:
    array = np.asarray(values, dtype=np.float32)
    return array.reshape(-1, 1) if array.ndim == 1 else array
