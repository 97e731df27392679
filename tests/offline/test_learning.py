"""Learning on the "medium" Pendulum dataset (slow): both algorithms beat the behaviour policy."""

import csv

import pytest
import torch

from neurorl.offline.cql import CQLConfig
from neurorl.offline.pendulum import make_pendulum_dataset
from neurorl.offline.td3_bc import TD3BCConfig
from neurorl.offline.training import TrainConfig, Trainer

# (algo, algorithm config, updates, reward scale); both algorithms at their library defaults
# (spec §1.4, §2.5) apart from 2x64 networks (CPU-sized)
CASES = {
    "td3bc": ("td3bc", TD3BCConfig(hidden=(64, 64)), 10_000, 1.0),
    # CQL (w = 5) at the raw reward scale needs more updates: w = 0.2, 1 and 5 fail at 10k
    # (returns -570 to -1520) while the values still propagate; w = 5 gives -131 to -144 from
    # 20k on for seeds 0 and 1 (docs/offline.md, "CQL on Pendulum: weight, reward scale and steps")
    "cql": ("cql", CQLConfig(hidden=(64, 64)), 30_000, 1.0),
    # rewards x 0.1 act like w = 50, T = 10 at the raw scale: near the behaviour mean from 5k on
    "cql-reward-scale": ("cql", CQLConfig(hidden=(64, 64)), 10_000, 0.1),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_beats_behaviour_policy_on_medium_pendulum(case, tmp_path):
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    algo, algo_config, steps, reward_scale = CASES[case]
    data = make_pendulum_dataset("medium", n_episodes=100, horizon=200, seed=0)
    behaviour_return = data.describe()["mean_return"]
    config = TrainConfig(
        steps=steps,
        eval_every=steps,
        checkpoint_every=steps,
        log_every=1000,
        n_eval_episodes=20,
        progress=False,
        reward_scale=reward_scale,
    )
    Trainer(algo, data, tmp_path, algo_config, config, seed=0).train()
    row = list(csv.DictReader((tmp_path / "eval.csv").open()))[-1]
    learned = float(row["eval/return"])
    print(f"{case}: learned {learned:.1f} vs behaviour {behaviour_return:.1f}")
    assert learned > behaviour_return
