import math

import numpy as np
import pytest
import torch

from neurorl.offline.cql import CQL, CQLConfig, cql_logsumexp
from neurorl.offline.episodes import Transitions
from neurorl.offline.nets import (
    CriticEnsemble,
    DeterministicActor,
    TanhGaussianActor,
    soft_update,
)
from neurorl.offline.sampler import Batch, TransitionSampler
from neurorl.offline.td3_bc import TD3BC, TD3BCConfig


@pytest.fixture(autouse=True)
def _deterministic():
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    yield
    torch.use_deterministic_algorithms(False)


def random_transitions(n=512, d_s=3, d_a=2, seed=0):
    rng = np.random.default_rng(seed)
    return Transitions(
        observations=rng.normal(size=(n, d_s)).astype(np.float32),
        actions=rng.uniform(-1, 1, size=(n, d_a)).astype(np.float32),
        rewards=rng.normal(size=n).astype(np.float32),
        next_observations=rng.normal(size=(n, d_s)).astype(np.float32),
        terminals=(rng.uniform(size=n) < 0.1).astype(np.float32),
        episode_index=np.zeros(n, np.int64),
        step_index=np.arange(n),
    )


class ConstantCritic(torch.nn.Module):
    """Q(s, a) = c for every input, with the CriticEnsemble call signature."""

    def __init__(self, value, n_critics=2):
        super().__init__()
        self.value = value
        self.n_critics = n_critics
        self.dummy = torch.nn.Parameter(torch.zeros(()))

    def forward(self, obs, actions, members=None, frozen=False):
        k = 1 if members is not None else self.n_critics
        shape = (k, *actions.shape[:-1])
        return torch.full(shape, self.value) + 0.0 * actions.sum(-1) + self.dummy


def test_critic_ensemble_equals_separate_linear_stacks():
    gen = torch.Generator().manual_seed(0)
    critic = CriticEnsemble(3, 2, (8, 8), 2, gen)
    obs = torch.randn(5, 3, generator=gen)
    acts = torch.randn(5, 4, 2, generator=gen)
    q = critic(obs, acts)
    assert q.shape == (2, 5, 4)
    for k in range(2):
        w1 = torch.cat([critic.w_state[k], critic.w_action[k]])  # (d_s + d_a, H)
        x = torch.cat([obs.unsqueeze(1).expand(-1, 4, -1), acts], -1)
        h = torch.relu(x @ w1 + critic.b_in[k])
        h = torch.relu(h @ critic.weights[0][k] + critic.biases[0][k])
        ref = (h @ critic.weights[1][k] + critic.biases[1][k])[..., 0]
        torch.testing.assert_close(q[k], ref)
    torch.testing.assert_close(critic(obs, acts[:, 0]), q[..., 0])


def test_td3bc_lambda_on_constant_critic():
    agent = TD3BC.build(3, 2, TD3BCConfig(alpha=2.5), seed=0)
    agent.critic = ConstantCritic(-4.0)
    batch = TransitionSampler(random_transitions(), seed=0).sample(64)
    loss = agent.compute_actor_loss(batch)
    assert float(loss.lambda_) == pytest.approx(2.5 / 4.0)
    pi = agent.actor(batch.observations)
    bc = float(((pi - batch.actions) ** 2).mean().detach())
    assert float(loss.loss.detach()) == pytest.approx(-(2.5 / 4.0) * -4.0 + bc, rel=1e-6)


def test_td3bc_alpha_zero_is_behaviour_cloning_of_linear_policy():
    rng = np.random.default_rng(0)
    n, d_s, d_a = 2048, 3, 2
    weights = np.array([[0.5, -0.3], [0.2, 0.4], [-0.4, 0.1]], np.float32)
    obs = rng.normal(size=(n, d_s)).astype(np.float32)
    tr = random_transitions(n, d_s, d_a)._replace(observations=obs, actions=obs @ weights * 0.5)
    sampler = TransitionSampler(tr, seed=1)
    config = TD3BCConfig(alpha=0.0, hidden=(32, 32), actor_lr=3e-3, policy_freq=1)
    agent = TD3BC.build(d_s, d_a, config, seed=0)
    for _ in range(600):
        agent.update(sampler.sample(128))
    test_obs = torch.as_tensor(rng.normal(size=(256, d_s)).astype(np.float32))
    pred = agent.act(test_obs).numpy()
    expected = test_obs.numpy() @ weights * 0.5
    assert np.mean((pred - expected) ** 2) < 2e-3
    # the critic never influenced the actor: lambda is 0 throughout
    assert agent.update(sampler.sample(256))["train/lambda"] == 0.0


def test_soft_update_moves_targets_by_tau():
    gen = torch.Generator().manual_seed(0)
    source = CriticEnsemble(3, 2, (4,), 2, gen)
    target = CriticEnsemble(3, 2, (4,), 2, gen)
    before = [p.detach().clone() for p in target.parameters()]
    soft_update(target, source, 0.1)
    for t, b, s in zip(target.parameters(), before, source.parameters(), strict=True):
        torch.testing.assert_close(t, 0.9 * b + 0.1 * s)


def test_td3bc_targets_move_only_on_actor_steps():
    agent = TD3BC.build(3, 2, TD3BCConfig(hidden=(8,), tau=0.25), seed=0)
    sampler = TransitionSampler(random_transitions(), seed=0)
    before = [p.clone() for p in agent.critic_target.parameters()]
    agent.update(sampler.sample(32))  # critic-only step
    for t, b in zip(agent.critic_target.parameters(), before, strict=True):
        torch.testing.assert_close(t, b)
    agent.update(sampler.sample(32))  # actor step: critic update, then targets
    online = [p.detach().clone() for p in agent.critic.parameters()]
    for t, b, s in zip(agent.critic_target.parameters(), before, online, strict=True):
        torch.testing.assert_close(t, 0.75 * b + 0.25 * s)


def float64_td3bc(config):
    gen = torch.Generator().manual_seed(0)
    actor = DeterministicActor(4, 2, config.hidden, gen).double()
    critic = CriticEnsemble(4, 2, config.hidden, config.n_critics, gen).double()
    return TD3BC(
        actor,
        critic,
        torch.optim.Adam(actor.parameters(), lr=1e-2),
        torch.optim.Adam(critic.parameters(), lr=1e-2),
        config,
        torch.Generator().manual_seed(5),
    )


@pytest.mark.parametrize("hidden", [(8,), (8, 8), (7, 6, 5)])
def test_td3bc_hand_written_gradients_equal_autograd(hidden):
    # update() writes the critic's gradients by hand; six updates (three actor steps) must
    # leave every network and every logged number as the autograd losses do, to rounding
    config = TD3BCConfig(hidden=hidden)
    by_hand, reference = float64_td3bc(config), float64_td3bc(config)
    reference.hand_gradients = False
    gen = torch.Generator().manual_seed(3)
    for _ in range(6):
        batch = Batch(
            torch.randn(16, 4, dtype=torch.float64, generator=gen),
            torch.rand(16, 2, dtype=torch.float64, generator=gen) * 2 - 1,
            torch.randn(16, dtype=torch.float64, generator=gen),
            torch.randn(16, 4, dtype=torch.float64, generator=gen),
            (torch.rand(16, generator=gen) < 0.2).double(),
        )
        got, want = by_hand.update(batch), reference.update(batch)
        assert got.keys() == want.keys()
        for key, value in want.items():
            assert got[key] == pytest.approx(value, rel=1e-10, abs=1e-12), key
    for name in ("actor", "critic", "actor_target", "critic_target"):
        pairs = zip(
            getattr(by_hand, name).parameters(), getattr(reference, name).parameters(), strict=True
        )
        for got_param, want_param in pairs:
            torch.testing.assert_close(got_param, want_param, rtol=1e-10, atol=1e-12)
    assert not torch.equal(by_hand.critic.w_state, float64_td3bc(config).critic.w_state)


@pytest.mark.parametrize("temperature", [1.0, 0.5, 2.0])
def test_cql_logsumexp_on_constant_q(temperature):
    q = torch.full((2, 7, 30), 1.7)
    value = cql_logsumexp(q, None, temperature)
    torch.testing.assert_close(value, torch.full((2, 7), 1.7 + temperature * math.log(30)))


def test_cql_logsumexp_gradient_mass_and_reward_scale_identity():
    # the gap's push-down has total weight 1 per state whatever the scale of Q (docs/offline.md,
    # "CQL on Pendulum"), and scaling Q by c equals scaling T and the log-densities by 1/c
    gen = torch.Generator().manual_seed(0)
    q = (50.0 * torch.randn(4, 30, generator=gen)).requires_grad_(True)
    log_density = torch.randn(4, 30, generator=gen)
    cql_logsumexp(q, log_density, 1.0).sum().backward()
    torch.testing.assert_close(q.grad.sum(-1), torch.ones(4))
    assert bool((q.grad >= 0).all())
    c = 0.1
    scaled = cql_logsumexp(c * q.detach(), log_density, 1.0)
    raw_units = c * cql_logsumexp(q.detach(), log_density / c, 1.0 / c)
    torch.testing.assert_close(scaled, raw_units)


def test_cql_gap_on_constant_critic_with_importance_correction():
    d_a, n = 2, 10
    config = CQLConfig(hidden=(8,), n_action_samples=n, cql_temperature=1.0)
    agent = CQL.build(3, d_a, config, seed=0)
    agent.critic = ConstantCritic(3.0)
    agent.critic_target = ConstantCritic(3.0)
    batch = TransitionSampler(random_transitions(d_a=d_a), seed=0).sample(16)
    draws = agent.draw_policy(batch)
    loss = agent.compute_critic_loss(batch, draws)
    # log-sum-exp of (Q - log q) over the 3N samples, minus mean Q(s, a_data) = 3
    log_q = torch.cat(
        [
            torch.full((16, n), -d_a * math.log(2.0)),
            draws.at_state.log_prob,
            draws.at_next_state.log_prob,
        ],
        1,
    )
    # the IS estimate of log int exp Q da is a sample *mean*: minus log(3N)
    expected = torch.logsumexp(3.0 - log_q, dim=1).mean() - math.log(3 * n) - 3.0
    torch.testing.assert_close(loss.gap, expected.repeat(2))
    no_is = CQL.build(3, d_a, CQLConfig(hidden=(8,), importance_sampling=False), seed=0)
    no_is.critic = ConstantCritic(3.0)
    no_is.critic_target = ConstantCritic(3.0)
    gap = no_is.compute_critic_loss(batch).gap
    torch.testing.assert_close(gap, torch.full((2,), math.log(30.0)))


@pytest.mark.parametrize("d_a", [1, 3])
def test_cql_gap_of_a_constant_critic_is_the_log_volume_of_the_action_box(d_a):
    """Q = c everywhere: log int_{[-1,1]^d} exp(c) da - c = d log 2, exactly, when every
    sample's density is the uniform one (here the policy draws are replaced by uniform ones)."""
    from neurorl.offline.cql import PolicyDraws
    from neurorl.offline.nets import PolicySample

    n, size = 10, 8
    agent = CQL.build(3, d_a, CQLConfig(hidden=(8,), n_action_samples=n), seed=0)
    agent.critic = ConstantCritic(-7.0)
    agent.critic_target = ConstantCritic(-7.0)
    batch = TransitionSampler(random_transitions(d_a=d_a), seed=0).sample(size)
    gen = torch.Generator().manual_seed(3)

    def uniform_draw(m):
        actions = torch.rand((size, m, d_a), generator=gen) * 2 - 1
        return PolicySample(actions, torch.full((size, m), -d_a * math.log(2.0)))

    draws = PolicyDraws(uniform_draw(1), uniform_draw(n), uniform_draw(n))
    gap = agent.compute_critic_loss(batch, draws).gap
    # without the -log(3N) of the sample mean this would read d log 2 + log 30
    torch.testing.assert_close(gap, torch.full((2,), d_a * math.log(2.0)))


def test_tanh_gaussian_log_prob_matches_sample_density():
    gen = torch.Generator().manual_seed(0)
    actor = TanhGaussianActor(3, 2, (16,), gen)
    obs = torch.randn(6, 3, generator=gen)
    sample = actor.sample(obs, 4, gen)
    direct = torch.stack([actor.log_prob(obs, sample.actions[:, j]) for j in range(4)], 1)
    torch.testing.assert_close(direct, sample.log_prob, rtol=1e-4, atol=1e-4)


def test_cql_lagrange_is_an_explicit_step():
    config = CQLConfig(hidden=(8,), lagrange=True, lagrange_lr=0.1, lagrange_threshold=1e6)
    agent = CQL.build(3, 2, config, seed=0)
    sampler = TransitionSampler(random_transitions(), seed=0)
    before = float(agent.log_lagrange.detach())
    out = agent.update(sampler.sample(32))
    # gap far below the threshold: dual ascent shrinks alpha'
    assert float(agent.log_lagrange.detach()) < before
    assert out["train/alpha_prime"] < 1.0
    # the loss computation alone does not change alpha'
    value = float(agent.log_lagrange.detach())
    agent.compute_critic_loss(sampler.sample(32))
    assert float(agent.log_lagrange.detach()) == value


@pytest.mark.parametrize(("threshold", "direction"), [(1e3, -1), (-1e3, +1)])
def test_cql_lagrange_multiplier_moves_both_ways(threshold, direction):
    """alpha' falls while w gap < tau_gap and rises while w gap > tau_gap, step after step.

    On these data the gap is O(1) (|w gap| < 100 is checked), so a threshold of +-1000 fixes
    the sign of w gap - tau_gap and hence of every dual-ascent step."""
    config = CQLConfig(
        hidden=(8,), lagrange=True, lagrange_lr=0.05, lagrange_threshold=threshold, cql_weight=5.0
    )
    agent = CQL.build(3, 2, config, seed=0)
    sampler = TransitionSampler(random_transitions(), seed=0)
    trajectory = [1.0]
    for _ in range(5):
        out = agent.update(sampler.sample(32))
        assert abs(config.cql_weight * out["train/cql_gap"]) < 100
        trajectory.append(out["train/alpha_prime"])
    steps = np.diff(trajectory)
    assert np.all(np.sign(steps) == direction), trajectory


@pytest.mark.parametrize("algo", ["td3bc", "cql"])
def test_update_returns_floats_and_is_deterministic(algo):
    def run(seed):
        agent = (TD3BC.build if algo == "td3bc" else CQL.build)(
            3, 2, TD3BCConfig(hidden=(16,)) if algo == "td3bc" else CQLConfig(hidden=(16,)), seed
        )
        sampler = TransitionSampler(random_transitions(), seed=seed)
        return [agent.update(sampler.sample(32)) for _ in range(4)]

    a, b, c = run(0), run(0), run(1)
    assert all(isinstance(v, float) for v in a[-1].values())
    assert a == b
    assert a != c


@pytest.mark.parametrize("algo", ["td3bc", "cql"])
def test_checkpoint_resume_gives_identical_updates(algo, tmp_path):
    build = TD3BC.build if algo == "td3bc" else CQL.build
    config = (
        TD3BCConfig(hidden=(16,)) if algo == "td3bc" else CQLConfig(hidden=(16,), lagrange=True)
    )
    agent = build(3, 2, config, 0)
    sampler = TransitionSampler(random_transitions(), seed=0)
    for _ in range(5):
        agent.update(sampler.sample(32))
    torch.save({"agent": agent.state_dict(), "sampler": sampler.state_dict()}, tmp_path / "c.pt")
    reference = [agent.update(sampler.sample(32)) for _ in range(5)]
    state = torch.load(tmp_path / "c.pt", weights_only=False)
    resumed = build(3, 2, config, 123)  # different init, overwritten by the checkpoint
    resumed_sampler = TransitionSampler(random_transitions(), seed=99)
    resumed.load_state_dict(state["agent"])
    resumed_sampler.load_state_dict(state["sampler"])
    again = [resumed.update(resumed_sampler.sample(32)) for _ in range(5)]
    assert again == reference
    for p, q in zip(agent.actor.parameters(), resumed.actor.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=0, atol=0)


def test_batch_columns_round_trip():
    tr = random_transitions(10)
    batch = TransitionSampler(tr, 0).all()
    assert isinstance(batch, Batch)
    np.testing.assert_array_equal(batch.next_observations.numpy(), tr.next_observations)
    np.testing.assert_array_equal(batch.terminals.numpy(), tr.terminals)
    np.testing.assert_array_equal(batch.rewards.numpy(), tr.rewards)


def test_config_validation():
    with pytest.raises(ValueError, match="tau"):
        TD3BCConfig(tau=0.0)
    with pytest.raises(ValueError, match="n_action_samples"):
        CQLConfig(n_action_samples=0)
    with pytest.raises(ValueError, match="grad_clip"):
        CQLConfig(grad_clip=-1.0)


def test_the_one_factory_checks_names_and_fields():
    from neurorl.offline.algorithms import algorithm_config, build_algorithm, config_from_dict
    from neurorl.offline.cql import CQL
    from neurorl.offline.td3_bc import TD3BC, TD3BCConfig

    with pytest.raises(
        ValueError, match=r"unknown offline algorithm 'sac'; valid: \['cql', 'td3bc'\]"
    ):
        algorithm_config("sac")
    with pytest.raises(ValueError, match=r"TD3BCConfig: unknown field\(s\) \['alpah'\]"):
        algorithm_config("td3bc", alpah=1.0)
    config = algorithm_config("td3bc", hidden=(8, 8), alpha=1.5)
    assert config == TD3BCConfig(hidden=(8, 8), alpha=1.5)
    assert config_from_dict("td3bc", {"hidden": [8, 8], "alpha": 1.5}) == config
    assert isinstance(build_algorithm("td3bc", 3, 1, config, seed=0), TD3BC)
    assert isinstance(build_algorithm("cql", 3, 1, None, seed=0), CQL)
    with pytest.raises(TypeError, match="cql needs a CQLConfig, got TD3BCConfig"):
        build_algorithm("cql", 3, 1, config, seed=0)
