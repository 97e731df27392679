"""The fused critic ensemble: same values and gradients as ordinary autograd, safe buffer reuse."""

import pytest
import torch

from neurorl.offline.nets import CriticEnsemble, DeterministicActor


def gradients(critic, forward, obs, acts, weights, **kwargs):
    for p in critic.parameters():
        p.grad = None
    obs.grad = acts.grad = None
    q = forward(obs, acts, **kwargs)
    (q * weights).sum().backward()
    params = [None if p.grad is None else p.grad.clone() for p in critic.parameters()]
    return [q.detach().clone(), obs.grad, acts.grad, *params]


@pytest.mark.parametrize("hidden", [(8,), (8, 8), (7, 6, 5)])
@pytest.mark.parametrize("members", [None, slice(0, 1), slice(1, 3)])
@pytest.mark.parametrize("frozen", [False, True])
@pytest.mark.parametrize("n_actions", [None, 1, 4])
def test_fused_pass_equals_autograd(hidden, members, frozen, n_actions):
    gen = torch.Generator().manual_seed(1)
    critic = CriticEnsemble(3, 2, hidden, 3, gen).double()
    shape = (5, 2) if n_actions is None else (5, n_actions, 2)
    obs = torch.randn(5, 3, dtype=torch.float64, generator=gen, requires_grad=True)
    acts = torch.randn(shape, dtype=torch.float64, generator=gen, requires_grad=True)
    q_shape = critic(obs, acts, members).shape
    weights = torch.randn(q_shape, dtype=torch.float64, generator=gen)
    kwargs = {"members": members, "frozen": frozen}
    fused = gradients(critic, critic.forward, obs, acts, weights, **kwargs)
    reference = gradients(critic, critic.autograd_forward, obs, acts, weights, **kwargs)
    for got, want in zip(fused, reference, strict=True):
        assert (got is None) == (want is None)
        if got is not None:
            torch.testing.assert_close(got, want, rtol=1e-12, atol=1e-12)
    if frozen:  # no parameter gradient at all, not just zeros
        assert all(g is None for g in fused[3:])


def test_two_live_forward_passes_do_not_share_buffers():
    gen = torch.Generator().manual_seed(0)
    critic = CriticEnsemble(3, 2, (8, 8), 2, gen).double()
    obs = torch.randn(4, 3, dtype=torch.float64, generator=gen)
    acts_a, acts_b = torch.randn(2, 4, 5, 2, dtype=torch.float64, generator=gen)
    q_a, q_b = critic(obs, acts_a), critic(obs, acts_b)  # same shape, both graphs alive
    (q_a.sum() + 2 * q_b.sum()).backward()
    fused = [p.grad.clone() for p in critic.parameters()]
    critic.zero_grad()
    (
        critic.autograd_forward(obs, acts_a).sum() + 2 * critic.autograd_forward(obs, acts_b).sum()
    ).backward()
    for got, want in zip(fused, critic.parameters(), strict=True):
        torch.testing.assert_close(got, want.grad, rtol=1e-12, atol=1e-12)


def test_buffers_are_reused_after_backward():
    gen = torch.Generator().manual_seed(0)
    critic = CriticEnsemble(3, 2, (8,), 2, gen)
    obs, acts = torch.randn(4, 3), torch.randn(4, 5, 2)
    critic(obs, acts).sum().backward()
    pooled = [id(s) for pool in critic.workspace.free.values() for s in pool]
    assert len(pooled) == 1  # the graph is gone, so its buffers are back in the pool
    critic(obs, acts).sum().backward()
    assert [id(s) for pool in critic.workspace.free.values() for s in pool] == pooled


def test_second_backward_through_the_fused_pass_is_refused():
    critic = CriticEnsemble(3, 2, (8,), 2, torch.Generator().manual_seed(0))
    q = critic(torch.randn(4, 3), torch.randn(4, 2)).sum()
    q.backward(retain_graph=True)
    with pytest.raises(RuntimeError, match="retain_graph"):
        q.backward()


def test_bfloat16_autocast_uses_the_autograd_path():
    critic = CriticEnsemble(3, 2, (8,), 2, torch.Generator().manual_seed(0))
    obs, acts = torch.randn(4, 3), torch.randn(4, 2)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        q = critic(obs, acts)
    assert q.dtype == torch.bfloat16
    q.float().sum().backward()
    assert critic.w_state.grad is not None


@pytest.mark.parametrize("hidden", [(8,), (8, 8), (7, 6, 5)])
@pytest.mark.parametrize("members", [None, slice(1, 3)])
@pytest.mark.parametrize("n_actions", [None, 4])
def test_forward_and_backward_pass_by_hand_equal_autograd(hidden, members, n_actions):
    gen = torch.Generator().manual_seed(2)
    critic = CriticEnsemble(3, 2, hidden, 3, gen).double()
    shape = (5, 2) if n_actions is None else (5, n_actions, 2)
    obs = torch.randn(5, 3, dtype=torch.float64, generator=gen, requires_grad=True)
    acts = torch.randn(shape, dtype=torch.float64, generator=gen, requires_grad=True)
    q, cached = critic.forward_pass(obs, acts, members)
    assert not q.requires_grad  # outside autograd
    weights = torch.randn(q.shape, dtype=torch.float64, generator=gen)
    grad_obs, grad_acts, grads = critic.backward_pass(cached, weights, True, (True, True))
    want = gradients(critic, critic.autograd_forward, obs, acts, weights, members=members)
    torch.testing.assert_close(q, want[0], rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(grad_obs, want[1], rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(grad_acts, want[2], rtol=1e-12, atol=1e-12)
    selected = critic.member_parameters(members)
    full = [p.grad for p in critic.member_parameters()]
    for got, param_grad, param in zip(grads, full, selected, strict=True):
        want_grad = param_grad if members is None else param_grad[members]
        assert got.shape == param.shape
        torch.testing.assert_close(got, want_grad, rtol=1e-12, atol=1e-12)
    with pytest.raises(RuntimeError, match="runs once"):
        critic.backward_pass(cached, weights)


def test_backward_pass_skips_what_is_not_asked():
    critic = CriticEnsemble(3, 2, (8, 8), 2, torch.Generator().manual_seed(0))
    q, cached = critic.forward_pass(torch.randn(4, 3), torch.randn(4, 2))
    grad_obs, grad_acts, grads = critic.backward_pass(
        cached, torch.ones_like(q), weight_grads=False, input_grads=(False, True)
    )
    assert grad_obs is None and grad_acts.shape == (4, 2)
    assert all(g is None for g in grads)


@pytest.mark.parametrize("hidden", [(8,), (8, 8), (7, 6, 5)])
def test_actor_forward_and_backward_pass_by_hand_equal_autograd(hidden):
    gen = torch.Generator().manual_seed(0)
    actor = DeterministicActor(4, 3, hidden, gen).double()
    obs = torch.randn(10, 4, dtype=torch.float64, generator=gen)
    weights = torch.randn(10, 3, dtype=torch.float64, generator=gen)
    actions, cached = actor.forward_pass(obs)
    assert not actions.requires_grad
    reference = actor(obs)
    (reference * weights).sum().backward()
    torch.testing.assert_close(actions, reference.detach(), rtol=1e-12, atol=1e-12)
    grads = actor.backward_pass(cached, weights)
    for param, grad in zip(actor.parameters(), grads, strict=True):
        assert grad.shape == param.shape
        torch.testing.assert_close(grad, param.grad, rtol=1e-12, atol=1e-12)
