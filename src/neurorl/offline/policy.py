r"""Saved policies that load without the training code.

A policy file (``policy.pt``) is a plain ``torch.save`` dictionary of tensors, lists and strings
(loadable with ``torch.load(path, weights_only=True)``)::

    format       "neurorl.offline.policy/1"
    kind         "deterministic" (TD3+BC: a = tanh(f(s))) or "tanh_gaussian" (CQL-SAC: mean, log std)
    layers       [[weight (out, in), bias (out,)], ...]  ReLU between layers, none after the last
    normalizer   state shift/scale and action low/high (see neurorl.offline.normalization.Normalizer)
    metadata     algorithm, training steps, dataset summary

The forward pass is: ``x = (s - shift) / scale``; the MLP; for ``tanh_gaussian`` keep the first
``d_a`` outputs (the mean); ``a_n = tanh(.)``; ``a = (a_n + 1)/2 (high - low) + low``. This module
needs only torch and numpy; it does not import the TD3+BC or CQL code.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from neurorl.offline.normalization import Normalizer

FORMAT = "neurorl.offline.policy/1"


def export_policy(
    path: str | Path,
    actor: nn.Module,
    kind: str,
    normalizer: Normalizer,
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write an actor (its ``body`` MLP) and the normaliser as a policy file."""
    linears = [m for m in actor.modules() if isinstance(m, nn.Linear)]
    payload = {
        "format": FORMAT,
        "kind": kind,
        "layers": [[m.weight.detach().clone(), m.bias.detach().clone()] for m in linears],
        "normalizer": normalizer.to_dict(),
        "metadata": dict(metadata or {}),
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)
    return path


class SavedPolicy:
    """A policy loaded from :func:`export_policy`; acts on raw (un-normalised) observations.

    Args:
        path: the policy file.
        sigma: standard deviation (in [-1, 1] action units) of the Gaussian surrogate used by
            :meth:`log_prob` and :meth:`sample` for a deterministic (TD3+BC) policy, whose
            importance ratios are otherwise undefined (spec §6). Ignored for tanh-Gaussian ones.
    """

    def __init__(self, path: str | Path, sigma: float = 0.1) -> None:
        payload = torch.load(path, weights_only=True)
        if payload.get("format") != FORMAT:
            raise ValueError(
                f"{path}: not a neurorl policy file (format {payload.get('format')!r})"
            )
        self.kind: str = payload["kind"]
        self.normalizer = Normalizer.from_dict(payload["normalizer"])
        self.metadata: dict[str, Any] = payload["metadata"]
        self.sigma = sigma
        layers: list[nn.Module] = []
        for i, (weight, bias) in enumerate(payload["layers"]):
            linear = nn.Linear(weight.shape[1], weight.shape[0])
            with torch.no_grad():
                linear.weight.copy_(weight)
                linear.bias.copy_(bias)
            layers += [linear] if i == len(payload["layers"]) - 1 else [linear, nn.ReLU()]
        self.net = nn.Sequential(*layers).requires_grad_(False)
        self.action_dim = len(self.normalizer.action_low)

    def _pre_tanh(self, obs: NDArray[Any]) -> tuple[torch.Tensor, torch.Tensor | None]:
        x = torch.as_tensor(self.normalizer.normalize_observation(obs)).reshape(
            -1, len(self.normalizer.state_shift)
        )
        out = self.net(x)
        if self.kind == "tanh_gaussian":
            mean, log_std = out[:, : self.action_dim], out[:, self.action_dim :]
            return mean, log_std.clamp(-20.0, 2.0)
        return out, None

    def __call__(self, obs: NDArray[Any]) -> NDArray[np.float32]:
        """Deterministic actions ``(N, d_a)`` in dataset units for observations ``(N, d_s)``."""
        mean, _ = self._pre_tanh(obs)
        return self.normalizer.denormalize_action(torch.tanh(mean).numpy())

    def log_prob(self, obs: NDArray[Any], actions: NDArray[Any]) -> NDArray[np.float64]:
        r"""Log-density ``(N,)`` of dataset-unit actions, including the scaling Jacobian.

        ``tanh_gaussian``: the exact tanh-Gaussian density (actions on or outside the bounds
        are clamped 1e-6 inside them after scaling, with a warning that counts them). ``deterministic``: :math:`\mathcal N(\pi(s), \sigma^2)` in scaled
        units, the stochastic surrogate (this evaluates the surrogate, not the deterministic
        policy).
        """
        mean, log_std = self._pre_tanh(obs)
        a_n = torch.as_tensor(self.normalizer.normalize_action(actions), dtype=torch.float64)
        a_n = a_n.reshape(-1, self.action_dim)
        jac = self.normalizer.action_log_jacobian
        if log_std is None:
            z = (a_n - torch.tanh(mean).double()) / self.sigma
            lp = (-0.5 * z**2 - math.log(self.sigma) - 0.5 * math.log(2 * math.pi)).sum(-1)
            return np.asarray(lp.numpy() + jac)
        outside = int((a_n.abs() >= 1 - 1e-6).any(-1).sum())
        if outside:  # the density there is 0 (or undefined): say so instead of clamping silently
            warnings.warn(
                f"{outside} of {a_n.shape[0]} actions lie on or outside the tanh-Gaussian "
                "policy's action bounds; their log-density is that of the action clamped to "
                "1e-6 inside the bounds (the exact density there is 0)",
                UserWarning,
                stacklevel=2,
            )
        clipped = a_n.clamp(-1 + 1e-6, 1 - 1e-6)
        pre = torch.atanh(clipped)
        std = log_std.double().exp()
        z = (pre - mean.double()) / std
        log_gauss = (-0.5 * z**2 - log_std.double() - 0.5 * math.log(2 * math.pi)).sum(-1)
        log_jac_tanh = torch.log1p(-(clipped**2)).sum(-1)
        return np.asarray((log_gauss - log_jac_tanh).numpy() + jac)

    def label(self, stochastic: bool) -> str:
        """Which policy an estimate is for.

        ``stochastic=True``: the density used by IS-type estimators and :meth:`sample`;
        ``False``: the deterministic actions of :meth:`__call__` that rollouts use.
        """
        if self.kind == "deterministic":
            if stochastic:
                return (
                    f"Gaussian surrogate N(pi(s), {self.sigma:g}^2) of the deterministic policy "
                    "(sigma in [-1, 1] action units)"
                )
            return "deterministic policy pi(s)"
        if stochastic:
            return "tanh-Gaussian policy (stochastic)"
        return "deterministic tanh(mean) of the tanh-Gaussian policy"

    def sample_deterministic(
        self, obs: NDArray[Any], n_samples: int, rng: np.random.Generator
    ) -> NDArray[np.float32]:
        """:meth:`__call__`'s actions repeated, ``(N, n_samples, d_a)``.

        For FQE of the deployed (deterministic) policy; ``rng`` is unused.
        """
        actions = self(obs)
        return np.repeat(actions[:, None, :], n_samples, axis=1)

    def sample(
        self, obs: NDArray[Any], n_samples: int, rng: np.random.Generator
    ) -> NDArray[np.float32]:
        """Actions ``(N, n_samples, d_a)`` in dataset units from the (surrogate) density."""
        mean, log_std = self._pre_tanh(obs)
        noise = rng.normal(size=(mean.shape[0], n_samples, self.action_dim))
        mu = mean.double().numpy()[:, None, :]
        if log_std is None:
            a_n = np.tanh(mu) + self.sigma * noise
        else:
            a_n = np.tanh(mu + np.exp(log_std.double().numpy())[:, None, :] * noise)
        return self.normalizer.denormalize_action(a_n)
