"""Gradients of the fused networks and full losses against an independent plain-layer model.

The reference is written from the equations alone: each critic is a stack of plain
``torch.nn.Linear`` layers on ``cat([s, a])`` (no split first layer, no fused kernels, no
hand-written backward pass), the actor a plain ``nn.Sequential``, and the TD3+BC and CQL
losses are re-derived here from the papers' formulas and differentiated by autograd, in
float64. The library's weights are copied into the reference; its gradients (hand-written for
TD3+BC, through the fused critic's backward for CQL) are compared with the reference's.

Tolerances (relative Frobenius error per gradient tensor, ``|g - g_ref| / |g_ref|``):

* float64 library vs float64 reference: 1e-10. The two compute the same sums in different
  orders; the rounding error of a length-n sum is bounded by about n u with u = 1.1e-16, and
  n <= 64 x 31 = 1984 rows here, so ~2e-13 in the worst case; 1e-10 leaves room for the
  conditioning of a few chained layers.
* float32 library vs float64 reference: 1e-4. u = 6e-8; the largest sums (weight gradients
  over 1984 rows) give about sqrt(n) u = 3e-6 typically and n u = 1.2e-4 in the worst case;
  the issue's independent check measured <= 2.3e-6. A wrong term (a missing mask, a transposed
  block, a factor 2) gives errors of order 1.
* The critics' gradients in the full losses are proportional to the Bellman errors
  ``Q - y``, a difference of two nearly equal numbers that both sides round differently, so
  their relative error is the above times ``kappa = |y| / |Q - y|`` (computed in each test;
  about 1e3 for these random batches at initialisation).
"""

import copy
import math

import numpy as np
import pytest
import torch
from torch import nn

from neurorl.offline.cql import CQL, CQLConfig
from neurorl.offline.nets import CriticEnsemble, DeterministicActor, TanhGaussianActor
from neurorl.offline.sampler import Batch
from neurorl.offline.td3_bc import TD3BC, TD3BCConfig

TOL = {torch.float64: 1e-10, torch.float32: 1e-4}
D_S, D_A, HIDDEN, BATCH = 3, 2, (16, 12), 64


@pytest.fixture(autouse=True)
def _threads():
    torch.set_num_threads(1)


def rel_err(got, want):
    got, want = got.detach().double(), want.detach().double()
    return float((got - want).norm() / want.norm().clamp_min(1e-300))


def plain_critics(critic: CriticEnsemble) -> list[nn.Sequential]:
    """One float64 ``Linear`` stack on ``cat([s, a])`` per critic, weights copied."""
    out = []
    for k in range(critic.n_critics):
        first = torch.cat([critic.w_state[k], critic.w_action[k]], 0)  # (d_s + d_a, H)
        layers: list[nn.Module] = [nn.Linear(first.shape[0], first.shape[1]).double()]
        with torch.no_grad():
            layers[0].weight.copy_(first.t())
            layers[0].bias.copy_(critic.b_in[k, 0])
        for weight, bias in zip(critic.weights, critic.biases, strict=True):
            linear = nn.Linear(weight.shape[1], weight.shape[2]).double()
            with torch.no_grad():
                linear.weight.copy_(weight[k].t())
                linear.bias.copy_(bias[k, 0])
            layers += [nn.ReLU(), linear]
        out.append(nn.Sequential(*layers))
    return out


def plain_q(nets, obs, actions):
    """``(K, B, M)`` from the plain stacks; ``actions`` is ``(B, M, d_a)``."""
    x = torch.cat([obs.unsqueeze(1).expand(-1, actions.shape[1], -1), actions], -1)
    return torch.stack([net(x)[..., 0] for net in nets])


def critic_grads_as_fused(nets, critic):
    """The plain stacks' gradients in ``CriticEnsemble.member_parameters`` layout."""
    firsts = [net[0].weight.grad.t() for net in nets]
    grads = [
        torch.stack([g[:D_S] for g in firsts]),
        torch.stack([g[D_S:] for g in firsts]),
        torch.stack([net[0].bias.grad for net in nets]).unsqueeze(1),
    ]
    n_layers = len(critic.weights)
    for j in range(n_layers):
        linears = [net[2 * (j + 1)] for net in nets]
        grads.append(torch.stack([m.weight.grad.t() for m in linears]))
        grads.append(torch.stack([m.bias.grad for m in linears]).unsqueeze(1))
    return grads


def plain_actor(body: nn.Sequential) -> nn.Sequential:
    """A float64 copy built from fresh ``nn.Linear`` layers."""
    layers: list[nn.Module] = []
    for module in body:
        if isinstance(module, nn.Linear):
            linear = nn.Linear(module.in_features, module.out_features).double()
            with torch.no_grad():
                linear.weight.copy_(module.weight)
                linear.bias.copy_(module.bias)
            layers.append(linear)
        else:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def make_batch(dtype, seed=0):
    gen = torch.Generator().manual_seed(seed)
    return Batch(
        observations=torch.randn(BATCH, D_S, generator=gen).to(dtype),
        actions=(torch.rand(BATCH, D_A, generator=gen) * 2 - 1).to(dtype),
        rewards=torch.randn(BATCH, generator=gen).to(dtype),
        next_observations=torch.randn(BATCH, D_S, generator=gen).to(dtype),
        terminals=(torch.rand(BATCH, generator=gen) < 0.1).to(dtype),
    )


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("n_actions", [1, 31])
def test_critic_gradients_equal_plain_linear_layers(dtype, n_actions):
    gen = torch.Generator().manual_seed(1)
    critic = CriticEnsemble(D_S, D_A, HIDDEN, 2, gen).to(dtype)
    obs = torch.randn(BATCH, D_S, generator=gen, dtype=torch.float64)
    acts = torch.rand(BATCH, n_actions, D_A, generator=gen, dtype=torch.float64) * 2 - 1
    weights = torch.randn(2, BATCH, n_actions, generator=gen, dtype=torch.float64)
    obs_f = obs.to(dtype, copy=True).requires_grad_(True)
    acts_f = (acts[:, 0] if n_actions == 1 else acts).to(dtype, copy=True).requires_grad_(True)
    q = critic(obs_f, acts_f)
    q = q.unsqueeze(-1) if n_actions == 1 else q
    (q * weights.to(dtype)).sum().backward()

    nets = plain_critics(critic)
    obs_r, acts_r = obs.clone().requires_grad_(True), acts.clone().requires_grad_(True)
    assert obs_r.is_leaf and acts_r.is_leaf
    q_ref = plain_q(nets, obs_r, acts_r)
    (q_ref * weights).sum().backward()
    assert rel_err(q, q_ref) < TOL[dtype]
    assert rel_err(obs_f.grad, obs_r.grad) < TOL[dtype]
    assert rel_err(acts_f.grad.reshape(acts.shape), acts_r.grad) < TOL[dtype]
    want = critic_grads_as_fused(nets, critic)
    for got, ref in zip(critic.member_parameters(), want, strict=True):
        assert got.grad.shape == ref.shape
        assert rel_err(got.grad, ref) < TOL[dtype]


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_actor_hand_backward_equals_plain_linear_layers(dtype):
    gen = torch.Generator().manual_seed(2)
    actor = DeterministicActor(D_S, D_A, HIDDEN, gen).to(dtype)
    obs = torch.randn(BATCH, D_S, generator=gen, dtype=torch.float64)
    upstream = torch.randn(BATCH, D_A, generator=gen, dtype=torch.float64)
    actions, cached = actor.forward_pass(obs.to(dtype))
    grads = actor.backward_pass(cached, upstream.to(dtype))
    ref = plain_actor(actor.body)
    out = torch.tanh(ref(obs))
    (out * upstream).sum().backward()
    assert rel_err(actions, out) < TOL[dtype]
    for got, param in zip(grads, ref.parameters(), strict=True):
        assert rel_err(got, param.grad) < TOL[dtype]


def zero_lr(params):
    """SGD with lr 0: ``step`` leaves the parameters and the installed ``.grad`` in place."""
    return torch.optim.SGD(params, lr=0.0)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("by_hand", [True, False])
def test_td3bc_full_loss_gradients_equal_an_independent_model(dtype, by_hand):
    config = TD3BCConfig(hidden=HIDDEN, policy_freq=1)  # critic and actor step in one update
    init = torch.Generator().manual_seed(3)
    actor = DeterministicActor(D_S, D_A, HIDDEN, init).to(dtype)
    critic = CriticEnsemble(D_S, D_A, HIDDEN, 2, init).to(dtype)
    agent = TD3BC(
        actor,
        critic,
        zero_lr(actor.parameters()),
        zero_lr(critic.parameters()),
        config,
        torch.Generator().manual_seed(4),
    )
    agent.hand_gradients = by_hand
    noise_gen = torch.Generator()
    noise_gen.set_state(agent.generator.get_state())
    batch = make_batch(dtype)
    agent.update(batch)

    b = Batch(*(t.double() for t in batch))
    nets, pi_net = plain_critics(critic), plain_actor(actor.body)
    with torch.no_grad():  # the targets start as copies of the online networks
        # the library draws and scales the smoothing noise in the default dtype (float32) even
        # for float64 networks; doing the same here keeps that rounding (~1e-8) out of the check
        noise = torch.randn(batch.actions.shape, generator=noise_gen)
        noise = (noise * config.policy_noise).clamp(-config.noise_clip, config.noise_clip).double()
        next_action = (torch.tanh(pi_net(b.next_observations)) + noise).clamp(-1.0, 1.0)
        q_next = plain_q(nets, b.next_observations, next_action.unsqueeze(1))[..., 0].min(0)
        y = b.rewards + config.gamma * (1 - b.terminals) * q_next.values
    q_data = plain_q(nets, b.observations, b.actions.unsqueeze(1))[..., 0]
    ((q_data - y) ** 2).mean(1).sum().backward()
    kappa = max(1.0, float(y.norm() / (q_data - y).detach().norm()))
    for got, ref in zip(
        critic.member_parameters(), critic_grads_as_fused(nets, critic), strict=True
    ):
        assert rel_err(got.grad, ref) < TOL[dtype] * kappa
    # actor: -lambda mean Q1(s, pi(s)) + mean (pi(s) - a)^2, lambda = alpha / mean|Q1| detached
    frozen = [copy.deepcopy(n).requires_grad_(False) for n in nets[:1]]
    pi = torch.tanh(pi_net(b.observations))
    q1 = plain_q(frozen, b.observations, pi.unsqueeze(1))[0, :, 0]
    lam = config.alpha / q1.abs().mean().detach()
    (-lam * q1.mean() + ((pi - b.actions) ** 2).mean()).backward()
    for got, ref in zip(actor.parameters(), pi_net.parameters(), strict=True):
        assert rel_err(got.grad, ref.grad) < TOL[dtype]


def plain_policy_sample(pi_net, obs, noise):
    """Tanh-Gaussian draws and log-densities, from the SAC formulas (no library helpers)."""
    mean, log_std = pi_net(obs).chunk(2, -1)
    log_std = log_std.clamp(-20.0, 2.0)
    pre = mean.unsqueeze(1) + log_std.exp().unsqueeze(1) * noise
    log_gauss = -0.5 * noise**2 - log_std.unsqueeze(1) - 0.5 * math.log(2 * math.pi)
    log_prob = log_gauss.sum(-1) - torch.log(1 - torch.tanh(pre) ** 2).sum(-1)
    return torch.tanh(pre), log_prob


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_cql_full_loss_gradients_with_31_actions_per_state(dtype):
    n = 10  # 1 data action + 3 x 10 sampled actions = 31 actions scored per state
    config = CQLConfig(hidden=HIDDEN, n_action_samples=n, cql_weight=5.0)
    init = torch.Generator().manual_seed(5)
    actor = TanhGaussianActor(D_S, D_A, HIDDEN, init).to(dtype)
    critic = CriticEnsemble(D_S, D_A, HIDDEN, 2, init).to(dtype)
    log_temp = nn.Parameter(torch.tensor(math.log(0.7), dtype=dtype))
    log_lag = nn.Parameter(torch.tensor(0.0, dtype=dtype))
    agent = CQL(
        actor,
        critic,
        zero_lr(actor.parameters()),
        zero_lr(critic.parameters()),
        log_temp,
        zero_lr([log_temp]),
        log_lag,
        zero_lr([log_lag]),
        config,
        torch.Generator().manual_seed(6),
    )
    gen = torch.Generator()
    gen.set_state(agent.generator.get_state())
    batch = make_batch(dtype, seed=1)
    agent.update(batch)

    # the same random numbers, in the order the update draws them
    noise_s = torch.randn((BATCH, n + 1, D_A), generator=gen, dtype=dtype).double()
    noise_next = torch.randn((BATCH, n, D_A), generator=gen, dtype=dtype).double()
    uniform = (torch.rand((BATCH, n, D_A), generator=gen) * 2 - 1).double()
    b = Batch(*(t.double() for t in batch))
    nets, pi_net = plain_critics(critic), plain_actor(actor.body)
    alpha = math.exp(float(log_temp.detach()))
    with torch.no_grad():
        a_next, lp_next = plain_policy_sample(pi_net, b.next_observations, noise_next)
        a_s, lp_s = plain_policy_sample(pi_net, b.observations, noise_s[:, 1:])
        q_next = plain_q(nets, b.next_observations, a_next[:, :1])[..., 0].min(0).values
        y = b.rewards + config.gamma * (1 - b.terminals) * q_next
    q_data = plain_q(nets, b.observations, b.actions.unsqueeze(1))[..., 0]
    sampled = torch.cat([uniform, a_s, a_next], 1)  # (B, 30, d_a)
    log_q = torch.cat([torch.full((BATCH, n), -D_A * math.log(2.0)), lp_s, lp_next], 1)
    q_sampled = plain_q(nets, b.observations, sampled)
    # importance-sampled log of the mean of exp(Q - log q) over the 3N samples
    log_integral = torch.logsumexp(q_sampled - log_q, -1) - math.log(3 * n)
    gap = log_integral.mean(1) - q_data.mean(1)
    (((q_data - y) ** 2).mean(1) + config.cql_weight * gap).sum().backward()
    kappa = max(1.0, float(y.norm() / (q_data - y).detach().norm()))
    for got, ref in zip(
        critic.member_parameters(), critic_grads_as_fused(nets, critic), strict=True
    ):
        assert rel_err(got.grad, ref) < TOL[dtype] * kappa
    # actor: mean(alpha log pi(a~|s) - min_k Q_k(s, a~)), critics frozen
    frozen = [copy.deepcopy(net).requires_grad_(False) for net in nets]
    a_pi, lp_pi = plain_policy_sample(pi_net, b.observations, noise_s[:, :1])
    q_pi = plain_q(frozen, b.observations, a_pi)[..., 0].min(0).values
    (alpha * lp_pi[:, 0] - q_pi).mean().backward()
    for got, ref in zip(actor.parameters(), pi_net.parameters(), strict=True):
        assert rel_err(got.grad, ref.grad) < TOL[dtype]
    # temperature: d/d log alpha of -mean(alpha (log pi + H)) = -alpha mean(log pi + H)
    want = -alpha * float((lp_pi[:, 0] + (-D_A)).mean())
    assert abs(float(log_temp.grad) - want) <= TOL[dtype] * abs(want)
    assert np.isfinite(want)
