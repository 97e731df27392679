r"""State and action scaling of an offline dataset, fitted on the training split (numpy only).

:class:`Normalizer` is fitted on the training split only and saved with the model (checkpoints
and saved policies). States: ``"standard"`` is the z-score :math:`(s - \mu)/(\sigma + \epsilon)`
of sfujim/TD3_BC (eps 1e-3), ``"minmax"`` the billiards report's column-wise min-max to [0, 1]
(§3.2), ``"none"`` the identity. Actions are always mapped affinely to [-1, 1], so a tanh policy
can reach them (the report's [0, 1] action scaling is incompatible with tanh; spec §3).
:func:`normalized_transitions` gives a dataset's transitions in these units.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from neurorl.offline.dataset import OfflineDataset
from neurorl.offline.episodes import FloatArray, Transitions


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
