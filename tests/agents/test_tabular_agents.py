"""Agent tier: learning on diagnostic envs with known optima, determinism, lifecycle."""

import numpy as np
import pytest

from neurorl.agents import Agent, TabularAgent, TabularAgentConfig
from neurorl.envs import corridor, open_maze_3x3, shortest_path_length, two_armed_bandit
from neurorl.runner import run_episode

ALGOS = ["q-learning", "sarsa", "expected-sarsa", "actor-critic"]


def _train(env, config, seed, episodes):
    agent = TabularAgent(env.n_states, env.n_actions, config, np.random.default_rng(seed))
    lengths = [
        run_episode(env, agent, 100, seed=seed if i == 0 else None).length for i in range(episodes)
    ]
    return agent, lengths


@pytest.mark.parametrize("algorithm", ALGOS)
@pytest.mark.parametrize("make_env", [corridor, open_maze_3x3])
def test_greedy_policy_reaches_goal_in_optimal_steps(algorithm, make_env):
    env = make_env()
    cfg = TabularAgentConfig(
        algorithm=algorithm,
        exploration="epsilon-greedy",
        epsilon=0.1,
        alpha=0.2,
        alpha_actor=0.2,
        gamma=0.9,
    )
    agent, _ = _train(env, cfg, seed=1, episodes=400)
    greedy = TabularAgent(
        env.n_states,
        env.n_actions,
        TabularAgentConfig(
            algorithm=algorithm,
            exploration="epsilon-greedy",
            epsilon=0.0,
            alpha=0.0,
            alpha_actor=0.0,
        ),
        np.random.default_rng(0),
    )
    greedy.q = agent.q.copy()
    assert run_episode(env, greedy, 50, seed=0).length == shortest_path_length(env)


@pytest.mark.parametrize("algorithm", ["q-learning", "actor-critic"])
def test_bandit_prefers_better_arm(algorithm):
    env = two_armed_bandit(0.2, 0.8)
    cfg = TabularAgentConfig(algorithm=algorithm, exploration="softmax", beta=3.0, alpha=0.1)
    agent, _ = _train(env, cfg, seed=2, episodes=600)
    assert agent.policy(0)[1] > 0.7


def test_same_seed_bit_identical_different_seed_differs():
    env = open_maze_3x3()
    cfg = TabularAgentConfig(algorithm="sarsa", exploration="softmax", beta=2.0, alpha=0.3)
    a1, l1 = _train(env, cfg, seed=11, episodes=30)
    a2, l2 = _train(env, cfg, seed=11, episodes=30)
    a3, l3 = _train(env, cfg, seed=12, episodes=30)
    assert l1 == l2 and np.array_equal(a1.q, a2.q)
    assert l1 != l3 or not np.array_equal(a1.q, a3.q)


def test_agent_satisfies_protocol_and_metrics():
    env = corridor()
    agent = TabularAgent(
        env.n_states, env.n_actions, TabularAgentConfig(), np.random.default_rng(0)
    )
    assert isinstance(agent, Agent)
    stats = run_episode(env, agent, 100, seed=0)
    assert stats.metrics["train/mean_abs_td"] > 0  # the goal reward gives a nonzero error
    assert stats.states[0] == 0 and stats.terminated


def test_config_validation():
    with pytest.raises(ValueError, match="unknown algorithm"):
        TabularAgentConfig(algorithm="td-lambda")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="alpha must lie"):
        TabularAgentConfig(alpha=1.5)
