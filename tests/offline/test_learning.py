"""Learning on the "medium" Pendulum dataset (slow): both algorithms beat the behaviour policy."""

import csv

import pytest
import torch

from neurorl.offline.cql import CQLConfig
from neurorl.offline.pendulum import make_pendulum_dataset
from neurorl.offline.td3_bc import TD3BCConfig
from neurorl.offline.training import TrainConfig, Trainer

CONFIGS = {
    # both at their library defaults (spec §1.4, §2.5) apart from 2x64 networks (CPU-sized)
    "td3bc": TD3BCConfig(hidden=(64, 64)),
    "cql": CQLConfig(hidden=(64, 64)),
}
STEPS = {
    "td3bc": 10_000,
    # CQL (w = 5) needs more updates: every weight fails at 10k (returns -570 to -1520) while the
    # critics' values are still propagating; w = 5 gives -131 to -144 from 20k on for seeds 0
    # and 1 (measured, docs/offline.md "CQL on Pendulum: weight and steps")
    "cql": 30_000,
}


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["td3bc", "cql"])
def test_beats_behaviour_policy_on_medium_pendulum(algo, tmp_path):
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    data = make_pendulum_dataset("medium", n_episodes=100, horizon=200, seed=0)
    behaviour_return = data.describe()["mean_return"]
    steps = STEPS[algo]
    config = TrainConfig(
        steps=steps,
        eval_every=steps,
        checkpoint_every=steps,
        log_every=1000,
        n_eval_episodes=20,
        progress=False,
    )
    Trainer(algo, data, tmp_path, CONFIGS[algo], config, seed=0).train()
    row = list(csv.DictReader((tmp_path / "eval.csv").open()))[-1]
    learned = float(row["eval/return"])
    print(f"{algo}: learned {learned:.1f} vs behaviour {behaviour_return:.1f}")
    assert learned > behaviour_return
