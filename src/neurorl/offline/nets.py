r"""Networks for offline deep RL: fused critic ensembles, deterministic and tanh-Gaussian actors.

All parameters are initialised from an explicit :class:`torch.Generator` with the
:class:`torch.nn.Linear` default law, :math:`U(-1/\sqrt{\text{fan\_in}}, 1/\sqrt{\text{fan\_in}})`
for weights and biases (the report's listings use ``nn.Linear`` defaults, App. A.1-A.5).

The twin critics of TD3 and SAC are one :class:`CriticEnsemble`: the ``K`` critics' weights are
stacked as ``(K, in, out)`` tensors and evaluated with batched matrix products, so the two critics
cost one kernel per layer instead of two. The first layer is split into a state part and an
action part, :math:`W_1 [s; a] = W_s s + W_a a`, so that when ``M`` actions are scored at the same
state (CQL's 30 sampled actions plus the data action) the state part is computed once per state.
This is the same function as two separate ``Linear`` stacks on ``cat([s, a])``; only the
arithmetic is shared.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import Tensor, nn
from torch.nn import functional as F

LOG_STD_MIN = -20.0
"""Lower clamp of the SAC actor's log standard deviation (BY571, report App. A.4)."""
LOG_STD_MAX = 2.0
"""Upper clamp of the SAC actor's log standard deviation."""


def _uniform_(tensor: Tensor, fan_in: int, generator: torch.Generator) -> Tensor:
    bound = 1.0 / math.sqrt(fan_in)
    with torch.no_grad():
        return tensor.uniform_(-bound, bound, generator=generator)


def make_linear(n_in: int, n_out: int, generator: torch.Generator) -> nn.Linear:
    """A ``Linear`` layer initialised from ``generator`` (never the global RNG)."""
    layer = nn.Linear(n_in, n_out, device="meta").to_empty(device="cpu")
    _uniform_(layer.weight, n_in, generator)
    _uniform_(layer.bias, n_in, generator)
    return layer


def make_mlp(
    n_in: int, hidden: Sequence[int], n_out: int, generator: torch.Generator
) -> nn.Sequential:
    """ReLU MLP ``n_in -> hidden... -> n_out`` with a linear output."""
    layers: list[nn.Module] = []
    sizes = [n_in, *hidden]
    for a, b in itertools.pairwise(sizes):
        layers += [make_linear(a, b, generator), nn.ReLU()]
    layers.append(make_linear(sizes[-1], n_out, generator))
    return nn.Sequential(*layers)


class CriticEnsemble(nn.Module):
    r"""``K`` independent critics :math:`Q_k(s, a)`, evaluated together (module docstring).

    Args:
        obs_dim: state dimension :math:`d_s`.
        action_dim: action dimension :math:`d_a`.
        hidden: hidden widths (default two layers of 256, spec §1.4).
        n_critics: ``K`` (2 for TD3/SAC twin critics).
        generator: source of the initial weights.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden: Sequence[int],
        n_critics: int,
        generator: torch.Generator,
    ) -> None:
        super().__init__()
        if not hidden:
            raise ValueError("a critic needs at least one hidden layer")
        k, fan_in = n_critics, obs_dim + action_dim
        self.n_critics = n_critics
        self.w_state = nn.Parameter(
            _uniform_(torch.empty(k, obs_dim, hidden[0]), fan_in, generator)
        )
        self.w_action = nn.Parameter(
            _uniform_(torch.empty(k, action_dim, hidden[0]), fan_in, generator)
        )
        self.b_in = nn.Parameter(_uniform_(torch.empty(k, 1, hidden[0]), fan_in, generator))
        weights, biases = [], []
        for a, b in zip(hidden, [*hidden[1:], 1], strict=True):
            weights.append(nn.Parameter(_uniform_(torch.empty(k, a, b), a, generator)))
            biases.append(nn.Parameter(_uniform_(torch.empty(k, 1, b), a, generator)))
        self.weights = nn.ParameterList(weights)
        self.biases = nn.ParameterList(biases)

    def forward(self, obs: Tensor, actions: Tensor, members: slice | None = None) -> Tensor:
        """Q-values of ``M`` actions per state.

        Args:
            obs: ``(B, d_s)`` states.
            actions: ``(B, d_a)`` (one action per state) or ``(B, M, d_a)``.
            members: evaluate only these critics (e.g. ``slice(0, 1)`` for TD3's Q1).

        Returns:
            ``(K, B)`` for 2-D ``actions``, else ``(K, B, M)``.
        """
        sel = members if members is not None else slice(None)
        single = actions.dim() == 2
        acts = actions.unsqueeze(1) if single else actions
        batch, n_actions, _ = acts.shape
        state_part = torch.baddbmm(
            self.b_in[sel],
            obs.unsqueeze(0).expand(self.w_state[sel].shape[0], -1, -1),
            self.w_state[sel],
        )  # (K, B, H): once per state, shared by its M actions
        action_part = torch.matmul(acts.reshape(batch * n_actions, -1), self.w_action[sel])
        k = action_part.shape[0]
        hidden = torch.add(action_part.view(k, batch, n_actions, -1), state_part.unsqueeze(2))
        # in-place ReLU on fresh (non-view) tensors: for CQL these (K, B*M, H) blocks are the
        # largest tensors of the update, and each extra allocation of that size costs page faults
        h = hidden.relu_().view(k, batch * n_actions, -1)
        n_layers = len(self.weights)
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = torch.baddbmm(b[sel], h, w[sel])
            if i < n_layers - 1:
                h = h.relu_()
        q = h.view(k, batch, n_actions)
        return q[..., 0] if single else q


class DeterministicActor(nn.Module):
    r"""TD3 actor :math:`\pi(s) = \tanh(f(s))` with actions in [-1, 1] (Fujimoto & Gu 2021)."""

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: Sequence[int], generator: torch.Generator
    ) -> None:
        super().__init__()
        self.body = make_mlp(obs_dim, hidden, action_dim, generator)

    def forward(self, obs: Tensor) -> Tensor:
        """``(B, d_s) -> (B, d_a)`` actions in [-1, 1]."""
        return torch.tanh(self.body(obs))


class PolicySample(NamedTuple):
    """Actions drawn from a tanh-Gaussian policy and their log-densities."""

    actions: Tensor  # (B, N, d_a) in (-1, 1)
    log_prob: Tensor  # (B, N)  log pi(a|s), including the tanh Jacobian


class TanhGaussianActor(nn.Module):
    r"""SAC actor: :math:`u \sim \mathcal N(\mu(s), \sigma(s)^2)`, :math:`a = \tanh(u)`.

    The density includes the tanh change of variables,
    :math:`\log\pi(a|s) = \sum_i \log\mathcal N(u_i) - \log(1 - \tanh^2 u_i)`, with the exact
    identity :math:`\log(1-\tanh^2 u) = 2(\log 2 - u - \mathrm{softplus}(-2u))` in place of the
    report's ``log(1 - a^2 + 1e-6)`` (App. A.4; same value, no epsilon bias near |a| = 1).
    One squash only: :math:`\mu` is not passed through tanh before sampling (the report's listing
    squashes twice, spec §3). :math:`\log\sigma` is clamped to [-20, 2].
    """

    def __init__(
        self, obs_dim: int, action_dim: int, hidden: Sequence[int], generator: torch.Generator
    ) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.body = make_mlp(obs_dim, hidden, 2 * action_dim, generator)

    def distribution(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """``(mean, log_std)`` of the pre-squash Gaussian, each ``(B, d_a)``."""
        mean, log_std = self.body(obs).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def forward(self, obs: Tensor) -> Tensor:
        r"""Deterministic action :math:`\tanh(\mu(s))`, ``(B, d_a)``."""
        return torch.tanh(self.distribution(obs)[0])

    def sample(self, obs: Tensor, n_samples: int, generator: torch.Generator) -> PolicySample:
        """Reparameterised draws ``(B, N, d_a)`` with their log-densities ``(B, N)``."""
        mean, log_std = self.distribution(obs)
        noise = torch.randn(
            (obs.shape[0], n_samples, self.action_dim), generator=generator, dtype=mean.dtype
        )
        return squash(mean.unsqueeze(1), log_std.unsqueeze(1), noise)

    def log_prob(self, obs: Tensor, actions: Tensor) -> Tensor:
        r""":math:`\log\pi(a|s)` of given actions ``(B, d_a)`` in (-1, 1); returns ``(B,)``."""
        mean, log_std = self.distribution(obs)
        clipped = actions.clamp(-1.0 + 1e-6, 1.0 - 1e-6)
        pre = torch.atanh(clipped)
        return gaussian_log_prob(pre, mean, log_std).sum(-1) - log_tanh_jacobian(pre).sum(-1)


def gaussian_log_prob(x: Tensor, mean: Tensor, log_std: Tensor) -> Tensor:
    r"""Element-wise :math:`\log\mathcal N(x; \mu, \sigma^2)`."""
    return -0.5 * ((x - mean) / log_std.exp()) ** 2 - log_std - 0.5 * math.log(2 * math.pi)


def log_tanh_jacobian(pre: Tensor) -> Tensor:
    r""":math:`\log(1 - \tanh^2 u) = 2(\log 2 - u - \mathrm{softplus}(-2u))`, element-wise."""
    return 2.0 * (math.log(2.0) - pre - F.softplus(-2.0 * pre))


def squash(mean: Tensor, log_std: Tensor, noise: Tensor) -> PolicySample:
    r"""Tanh-squash :math:`u = \mu + \sigma\xi` and return actions with log-densities."""
    pre = mean + log_std.exp() * noise
    log_prob = (-0.5 * noise**2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
    return PolicySample(torch.tanh(pre), log_prob - log_tanh_jacobian(pre).sum(-1))


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    r"""Polyak averaging :math:`\theta' \leftarrow \tau\theta + (1-\tau)\theta'` (the only copy)."""
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.lerp_(s, tau)


def backward(loss: Tensor, inputs: Sequence[Tensor] | None = None) -> None:
    """``loss.backward()``, accumulating only into ``inputs`` when given (typed wrapper)."""
    torch.autograd.backward(loss, inputs=None if inputs is None else list(inputs))
