import gymnasium as gym
import numpy as np

from neurorl.offline.pendulum import (
    GaussianPolicy,
    behavior_policy,
    make_pendulum_dataset,
    swing_up_controller,
)


def test_dataset_shape_flags_and_determinism():
    a = make_pendulum_dataset("medium", n_episodes=3, horizon=12, seed=5)
    b = make_pendulum_dataset("medium", n_episodes=3, horizon=12, seed=5)
    c = make_pendulum_dataset("medium", n_episodes=3, horizon=12, seed=6)
    assert a.n_transitions == 36 and a.env_id == "Pendulum-v1"
    assert a.metadata["max_episode_steps"] == 12
    for ep in a.episodes:
        assert not ep.terminations.any()
        assert ep.truncations[-1] and not ep.truncations[:-1].any()
    np.testing.assert_array_equal(a.episodes[2].actions, b.episodes[2].actions)
    assert not np.array_equal(a.episodes[0].actions, c.episodes[0].actions)


def test_logged_log_probs_are_the_exact_behaviour_density():
    for quality in ("medium", "random"):
        data = make_pendulum_dataset(quality, n_episodes=2, horizon=10, seed=0)
        policy = behavior_policy(quality)
        for ep in data.episodes:
            expected = policy.log_prob(ep.observations[:-1], ep.actions)
            np.testing.assert_allclose(ep.behavior_log_prob, expected, rtol=0, atol=1e-12)


def test_gaussian_policy_density_integrates_to_one():
    policy = GaussianPolicy(sigma=0.7, shift=0.2)
    obs = np.array([[1.0, 0.0, 0.0]])
    grid = np.linspace(-6, 6, 4001)[:, None]
    density = np.exp(policy.log_prob(np.repeat(obs, len(grid), 0), grid))
    assert abs(np.trapezoid(density, grid[:, 0]) - 1.0) < 1e-6
    samples = policy.sample(obs, 20000, np.random.default_rng(0))[0, :, 0]
    assert abs(samples.mean() - 0.2) < 0.02 and abs(samples.std() - 0.7) < 0.02


def test_controller_balances_near_upright():
    env = gym.make("Pendulum-v1")
    env.reset(seed=0)
    env.unwrapped.state = np.array([0.3, 0.0])
    obs = env.unwrapped._get_obs()
    for _ in range(100):
        obs, *_ = env.step(swing_up_controller(obs)[None].astype(np.float32))
    theta = np.arctan2(obs[1], obs[0])
    assert abs(theta) < 0.05 and abs(obs[2]) < 0.1
