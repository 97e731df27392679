r"""State and action scaling of an offline dataset, fitted on the training split (numpy only).

:class:`Normalizer` is fitted on the training split only and saved with the model (checkpoints
and saved policies). States: ``"standard"`` is the z-score :math:`(s - \mu)/(\sigma + \epsilon)`
of sfujim/TD3_BC (eps 1e-3), ``"minmax"`` the billiards report's column-wise min-max to [0, 1]
(§3.2), ``"none"`` the identity. Actions are always mapped affinely to [-1, 1], so a tanh policy
can reach them (the report's [0, 1] action scaling is incompatible with tanh; spec §3).
:func:`normalized_transitions` gives a dataset's transitions in these units.

Action bounds, in order of precedence: the dataset's declared ``action_low``/``action_high``;
else the environment's action space (``Normalizer.fit(..., env_bounds=...)``, which the
trainer reads from Gymnasium when the dataset names an env); else, with an
:class:`ActionBoundsWarning`, the training split's min/max. The data's range is a poor scale:
Pendulum's logged torques are unclipped Gaussian draws spanning -5.85..+5.18 against the
environment's ±2, so with the data range 64 % of the tanh output range is saturated torque, a
zero output means -0.33 Nm and TD3's 0.2 target noise is 1.1 Nm; on human recordings a single
outlier would set the scale. Logged actions outside declared bounds are clipped to [-1, 1] in
:func:`normalized_transitions` (what the policy is trained towards and the critic scores:
Pendulum applies the clipped torque, so the clipped value is also what the dynamics saw), and
their number and largest excess are reported by :func:`action_clip_report` and warned about.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.offline.dataset import OfflineDataset
from neurorl.offline.episodes import FloatArray, Transitions

BoundsSource = Literal["dataset", "env", "data range"]


class ActionBoundsWarning(UserWarning):
    """Action scaling fell back to the data's range, or logged actions lie outside the bounds."""


@dataclass(frozen=True, slots=True)
class Normalizer:
    r"""State and action scaling fitted on the training split only, saved with the model.

    States: ``"standard"`` gives :math:`(s - \mu)/(\sigma + \epsilon)` (sfujim/TD3_BC, eps 1e-3);
    ``"minmax"`` gives :math:`(s - lo)/(hi - lo + \epsilon)` in [0, 1], the billiards report's
    column-wise min-max (§3.2); ``"none"`` is the identity. Actions are always mapped affinely to
    [-1, 1], :math:`a_n = 2(a - lo)/(hi - lo) - 1`, so a tanh policy can reach them (the report's
    [0, 1] action scaling is incompatible with tanh; spec §3); ``lo, hi`` are the dataset's
    declared action bounds, else the environment's, else (warned) the training-split min/max
    (module docstring). Outputs are mapped back with :meth:`denormalize_action`.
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
    action_source: str = "dataset"
    """Where the action bounds come from: dataset (declared), env, or data range."""

    @classmethod
    def fit(
        cls,
        train: OfflineDataset,
        state_kind: Literal["standard", "minmax", "none"] = "standard",
        eps: float = 1e-3,
        env_bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    ) -> Normalizer:
        """Fit on the training split's states ``s_0 .. s_T`` and actions.

        Args:
            train: the training split.
            state_kind: state scaling (class docstring).
            eps: added to the state scale.
            env_bounds: ``(low, high)`` of the environment's action space, used when the
                dataset declares no bounds. With neither, the data's min/max are used and an
                :class:`ActionBoundsWarning` says so.
        """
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
        low, high, source = _action_bounds(train, actions, env_bounds)
        # a constant action dimension would divide by zero: widen it symmetrically
        same = np.asarray(high) - np.asarray(low) <= 1e-8
        low, high = np.where(same, low - 1.0, low), np.where(same, high + 1.0, high)
        return cls(
            tuple(map(float, shift)),
            tuple(map(float, scale)),
            tuple(map(float, low)),
            tuple(map(float, high)),
            state_kind,
            source,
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
            "action_source": self.action_source,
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
            str(data.get("action_source", "dataset")),
        )


def _action_bounds(
    train: OfflineDataset,
    actions: NDArray[np.float64],
    env_bounds: tuple[Sequence[float], Sequence[float]] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], BoundsSource]:
    """``(low, high, source)`` by the precedence of the module docstring."""
    d_a = actions.shape[1]
    if train.action_low is not None and train.action_high is not None:
        return np.asarray(train.action_low, float), np.asarray(train.action_high, float), "dataset"
    if env_bounds is not None:
        low = np.broadcast_to(np.asarray(env_bounds[0], float).reshape(-1), (d_a,)).copy()
        high = np.broadcast_to(np.asarray(env_bounds[1], float).reshape(-1), (d_a,)).copy()
        if not np.all(np.isfinite(low) & np.isfinite(high)) or np.any(high <= low):
            raise ValueError(
                f"env_bounds: action bounds must be finite with low < high, got {low}, {high}"
            )
        return low, high, "env"
    low, high = actions.min(0), actions.max(0)
    warnings.warn(
        f"no action bounds declared (dataset action_low/action_high or an env action space): "
        f"actions are scaled from the training data's range low={_fmt(low)} high={_fmt(high)}; "
        "an outlier sets this scale, declare the bounds if they are known",
        ActionBoundsWarning,
        stacklevel=3,
    )
    return low, high, "data range"


def _fmt(values: NDArray[Any]) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in np.asarray(values).reshape(-1)) + "]"


@dataclass(frozen=True, slots=True)
class ActionClipReport:
    """How many logged actions lie outside the normaliser's bounds, and by how much."""

    n_outside: int
    """Actions (rows) with at least one dimension outside [low, high]."""
    n_actions: int
    """Actions (rows) checked."""
    max_below: tuple[float, ...]
    """Per dimension, the largest ``low - a`` over the actions below ``low`` (0 if none)."""
    max_above: tuple[float, ...]
    """Per dimension, the largest ``a - high`` over the actions above ``high`` (0 if none)."""

    @property
    def fraction(self) -> float:
        """``n_outside / n_actions``."""
        return self.n_outside / self.n_actions if self.n_actions else 0.0

    def message(self, norm: Normalizer) -> str:
        """One sentence for the warning and the logs."""
        return (
            f"{self.n_outside} of {self.n_actions} logged actions ({100 * self.fraction:.1f} %) "
            f"lie outside the action bounds low={_fmt(np.asarray(norm.action_low))} "
            f"high={_fmt(np.asarray(norm.action_high))} ({norm.action_source}); they are "
            f"clipped for the policy and critic targets (largest excess below low "
            f"{_fmt(np.asarray(self.max_below))}, above high {_fmt(np.asarray(self.max_above))})"
        )


def action_clip_report(actions: NDArray[Any], norm: Normalizer) -> ActionClipReport:
    """Count the ``(N, d_a)`` dataset-unit ``actions`` outside ``norm``'s bounds."""
    a = np.asarray(actions, np.float64).reshape(len(actions), -1)
    low, high = np.asarray(norm.action_low), np.asarray(norm.action_high)
    below, above = np.maximum(low - a, 0.0), np.maximum(a - high, 0.0)
    outside = np.any((below > 0) | (above > 0), axis=1)
    return ActionClipReport(
        int(outside.sum()),
        len(a),
        tuple(map(float, below.max(0, initial=0.0))),
        tuple(map(float, above.max(0, initial=0.0))),
    )


def normalized_transitions(data: OfflineDataset, norm: Normalizer) -> Transitions:
    """The dataset's transitions with states and actions scaled by ``norm``.

    When the bounds are declared (dataset or env, not the data-range fallback), actions outside
    them are clipped to [-1, 1] after scaling, with an :class:`ActionBoundsWarning` that says
    how many and by how much (:func:`action_clip_report`). Under the data-range fallback
    actions of another split may map outside [-1, 1] and are kept as they are.
    """
    tr = data.transitions()
    actions = norm.normalize_action(tr.actions)
    if norm.action_source != "data range":
        report = action_clip_report(tr.actions, norm)
        if report.n_outside:
            warnings.warn(report.message(norm), ActionBoundsWarning, stacklevel=2)
            actions = np.clip(actions, -1.0, 1.0)
    return tr._replace(
        observations=norm.normalize_observation(tr.observations),
        next_observations=norm.normalize_observation(tr.next_observations),
        actions=actions,
    )
