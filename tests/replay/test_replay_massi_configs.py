"""Every configuration of docs/replay.md's Massi table builds and runs (paper and reference).

The E3 experts exist once, in :mod:`neurorl.agents.experts`. The ``activation-*`` and
``residual-*`` configurations below are the generic agents with the E3 stop criteria (Eqs. 7-11)
and Table 3's parameters: they check that the replay layer's criteria and planners run with
those settings, not that they reproduce the experts.
"""

import numpy as np
import pytest

from neurorl.agents import (
    ModelBasedAgent,
    ModelBasedConfig,
    QReplayAgent,
    QReplayConfig,
)
from neurorl.envs import open_maze_3x3
from neurorl.replay import StopConfig, Trigger
from neurorl.runner.loop import run_episode

ARRIVAL = Trigger("on_arrival", (4,))  # stands for E1's state 23 on this small maze
E1_MF = {"alpha": 0.2, "gamma": 0.99, "beta": 3.0, "buffer_size": 54}
E2_MF = {"alpha": 0.8, "gamma": 0.9, "beta": 15.0, "buffer_size": 90}
E1_TABLE = StopConfig("sum_delta", 0.001, measure="table")
E2_ABS = StopConfig("sum_delta", 0.001, max_passes=1000, on_max_passes="warn")
E2_SIGNED = StopConfig("sum_delta", 0.001, measure="signed", max_passes=1000, on_max_passes="raise")
E3_STOP_MF = {
    "alpha": 0.6,
    "gamma": 0.9,
    "beta": 50.0,
    "initial_value": 1.0,
    "buffer_size": 100,
    "trigger": Trigger("every_step"),
    "stop": StopConfig("activation", 0.1, replay_constant=100),
}
E3_STOP_MB = {
    "planner": "value_iteration",
    "online_backup": False,
    "gamma": 0.95,
    "beta": 50.0,
    "initial_value": 1.0,
    "model_window": 30,
    "reward_model": "goal",
    "absorbing_goals": True,
    "trigger": Trigger("every_step"),
    "stop": StopConfig("bellman_residual", 0.01),
}

MF_CONFIGS = {
    "e1-mf-none": QReplayConfig(replay="none", **E1_MF),
    "e1-mf-backward": QReplayConfig(replay="backward", stop=E1_TABLE, **E1_MF),
    "e1-mf-backward-ref": QReplayConfig(replay="backward", stop=E1_TABLE, trigger=ARRIVAL, **E1_MF),
    "e1-mf-shuffled": QReplayConfig(replay="shuffled", stop=E1_TABLE, **E1_MF),
    "e2-mf-backward": QReplayConfig(replay="backward", stop=E2_ABS, **E2_MF),
    "e2-mf-backward-ref": QReplayConfig(replay="backward", stop=E2_SIGNED, **E2_MF),
    "e2-mf-fixed-20": QReplayConfig(
        replay="backward", stop=StopConfig("none", max_passes=20), **E2_MF
    ),
    "e2-mf-shuffled-ref": QReplayConfig(
        replay="shuffled", stop=E2_SIGNED, shuffle_buffer="reference", **E2_MF
    ),
    "activation-decay-shuffled": QReplayConfig(
        replay="shuffled", reshuffle_each_pass=True, budget=100, **E3_STOP_MF
    ),
    "activation-decay-uniform": QReplayConfig(replay="uniform", **E3_STOP_MF),
}
MB_CONFIGS = {
    "e1-ps": ModelBasedConfig(
        gamma=0.99, beta=3.0, queue_capacity=54, cycle_length=54, stop=E1_TABLE
    ),
    "e1-ps-ref": ModelBasedConfig(
        gamma=0.99,
        beta=3.0,
        queue_capacity=None,
        cycle_length=54,
        replay_slice="tail",
        reinsert=False,
        predecessor_threshold="1/n_states",
        priority_rule="sample_weighted",
        model_prior="uniform",
        model_estimate="running",
        reward_model="last_per_pair",
        stop=E1_TABLE,
        trigger=ARRIVAL,
    ),
    "e2-ps": ModelBasedConfig(gamma=0.9, beta=15.0, queue_capacity=90),
    "e2-ps-ref": ModelBasedConfig(
        gamma=0.9,
        beta=15.0,
        queue_capacity=90,
        cycle_length=90,
        stop=E2_SIGNED,
        predecessor_threshold="1/n_states",
        gate_predecessors=False,
        online_predecessors=False,
        shuffle_predecessors=True,
        reward_model="last_per_pair",
    ),
    "e2-ps-arrival": ModelBasedConfig(
        gamma=0.9, beta=15.0, queue_capacity=90, priority_rule="arrival"
    ),
    "residual-value-iteration": ModelBasedConfig(budget=200, **E3_STOP_MB),
    "residual-value-iteration-ref-window": ModelBasedConfig(
        model_window_mode="reference", **E3_STOP_MB
    ),
}


@pytest.mark.parametrize("name", sorted(MF_CONFIGS) + sorted(MB_CONFIGS))
def test_documented_configuration_runs_and_reports_its_cost(name):
    env = open_maze_3x3()
    config = MF_CONFIGS.get(name) or MB_CONFIGS[name]
    agent_type = QReplayAgent if name in MF_CONFIGS else ModelBasedAgent
    agent = agent_type(
        env.n_states, env.n_actions, config, np.random.default_rng(0), env.allowed_actions
    )
    backups = 0.0
    for episode in range(6):
        stats = run_episode(env, agent, 300, seed=episode)
        backups += agent.metrics()["replay/backups"]
        assert agent.total_backups >= backups
    assert stats.terminated
    if "none" not in name:
        assert backups > 0
    if config.budget is not None:
        assert all(cost.backups <= config.budget for cost in agent.phase_costs)


def test_unbounded_queue_needs_a_cycle_length():
    with pytest.raises(ValueError, match="needs cycle_length"):
        ModelBasedConfig(queue_capacity=None)
