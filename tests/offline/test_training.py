import csv
import subprocess
import sys

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from neurorl.offline.cql import CQLConfig
from neurorl.offline.dataset import OfflineDataset
from neurorl.offline.pendulum import make_pendulum_dataset
from neurorl.offline.policy import SavedPolicy
from neurorl.offline.td3_bc import TD3BCConfig
from neurorl.offline.training import TrainConfig, Trainer


@pytest.fixture(autouse=True)
def _deterministic():
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    yield
    torch.use_deterministic_algorithms(False)


@pytest.fixture(scope="module")
def pendulum():
    return make_pendulum_dataset("medium", n_episodes=10, horizon=30, seed=0)


def small_config(algo):
    if algo == "td3bc":
        return TD3BCConfig(hidden=(16, 16), batch_size=32)
    return CQLConfig(hidden=(16, 16), batch_size=32, n_action_samples=3)


def train_config(steps, **kw):
    base = {
        "steps": steps,
        "eval_every": 0,
        "checkpoint_every": 10,
        "log_every": 5,
        "progress": False,
        "n_eval_episodes": 0,
    }
    base.update(kw)
    return TrainConfig(**base)


@pytest.mark.parametrize("algo", ["td3bc", "cql"])
def test_saved_policy_round_trip_gives_identical_actions(algo, pendulum, tmp_path):
    trainer = Trainer(algo, pendulum, tmp_path, small_config(algo), train_config(10), seed=0)
    path = trainer.train()
    policy = SavedPolicy(path)
    obs = np.stack([ep.observations[3] for ep in pendulum.episodes])
    with torch.no_grad():
        normed = torch.as_tensor(trainer.normalizer.normalize_observation(obs))
        expected = trainer.normalizer.denormalize_action(trainer.agent.act(normed).numpy())
    np.testing.assert_array_equal(policy(obs), expected)
    assert policy.metadata["algo"] == algo and policy.metadata["steps"] == 10


def test_saved_policy_loads_without_training_code(pendulum, tmp_path):
    path = Trainer("cql", pendulum, tmp_path, small_config("cql"), train_config(5), seed=0).train()
    code = (
        "import sys, numpy as np; from neurorl.offline.policy import SavedPolicy; "
        f"p = SavedPolicy({str(path)!r}); a = p(np.zeros((2, 3))); "
        "assert a.shape == (2, 1); "
        "assert not any(m in sys.modules for m in "
        "('neurorl.offline.cql', 'neurorl.offline.td3_bc', 'neurorl.offline.training'))"
    )
    env = {"PYTHONPATH": "src", "PATH": "/usr/bin:/bin"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


@pytest.mark.parametrize("algo", ["td3bc", "cql"])
def test_trainer_resume_is_exact(algo, pendulum, tmp_path):
    full = Trainer(algo, pendulum, tmp_path / "full", small_config(algo), train_config(20), seed=3)
    full.train()
    part = Trainer(algo, pendulum, tmp_path / "part", small_config(algo), train_config(10), seed=3)
    part.train()
    resumed = Trainer(
        algo, pendulum, tmp_path / "part", small_config(algo), train_config(20), seed=3
    )
    resumed.train(resume=True)
    assert resumed.step == 20
    for a, b in zip(full.agent.actor.parameters(), resumed.agent.actor.parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    rows = lambda d: list(csv.DictReader((d / "train.csv").open()))  # noqa: E731
    assert rows(tmp_path / "full") == rows(tmp_path / "part")
    assert [int(r["step"]) for r in rows(tmp_path / "full")] == [5, 10, 15, 20]


def test_evaluation_logs_ope_and_rollouts(pendulum, tmp_path):
    cfg = train_config(6, eval_every=3, n_eval_episodes=1)
    trainer = Trainer("td3bc", pendulum, tmp_path, small_config("td3bc"), cfg, seed=0)
    trainer.train()
    rows = list(csv.DictReader((tmp_path / "eval.csv").open()))
    assert [r["step"] for r in rows] == ["3", "6"]
    ret = float(rows[0]["eval/return"])
    # Pendulum-v1 rewards lie in [-16.27, 0]: 30 steps
    assert -16.3 * 30 <= ret <= 0
    assert 1.0 <= float(rows[0]["eval/ess"]) <= trainer.test_set.n_episodes


def test_normalizer_uses_training_split_only(pendulum, tmp_path):
    trainer = Trainer("td3bc", pendulum, tmp_path, small_config("td3bc"), train_config(1), seed=0)
    states = np.concatenate([ep.observations for ep in trainer.train_set.episodes])
    np.testing.assert_allclose(trainer.normalizer.state_shift, states.mean(0), rtol=1e-5, atol=1e-6)
    all_states = np.concatenate([ep.observations for ep in pendulum.episodes])
    assert not np.allclose(trainer.normalizer.state_shift, all_states.mean(0))


def test_reward_scale_multiplies_training_rewards_only(pendulum, tmp_path):
    plain = Trainer("cql", pendulum, tmp_path / "a", small_config("cql"), train_config(1), seed=0)
    scaled = Trainer(
        "cql", pendulum, tmp_path / "b", small_config("cql"), train_config(1, reward_scale=0.1), 0
    )
    rewards = np.concatenate([ep.rewards for ep in plain.train_set.episodes])
    np.testing.assert_allclose(plain.sampler.all().rewards.numpy(), rewards, rtol=1e-6)
    np.testing.assert_allclose(scaled.sampler.all().rewards.numpy(), 0.1 * rewards, rtol=1e-6)
    # everything else about the transitions is unchanged
    torch.testing.assert_close(scaled.sampler.all().actions, plain.sampler.all().actions)
    # evaluation data keep raw rewards
    np.testing.assert_array_equal(
        np.concatenate([ep.rewards for ep in scaled.test_set.episodes]),
        np.concatenate([ep.rewards for ep in plain.test_set.episodes]),
    )
    with pytest.raises(ValueError, match="reward_scale"):
        TrainConfig(reward_scale=0.0)


def test_cli_make_train_evaluate(tmp_path):
    from neurorl.cli.offline import app

    runner = CliRunner()
    data = tmp_path / "p.npz"
    res = runner.invoke(
        app, ["make-pendulum", "--out", str(data), "--episodes", "6", "--horizon", "10"]
    )
    assert res.exit_code == 0, res.output
    assert OfflineDataset.load(data).n_transitions == 60
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        [
            "train",
            "--algo",
            "td3bc",
            "--dataset",
            str(data),
            "--steps",
            "4",
            "--out",
            str(out),
            "--eval-every",
            "0",
            "--hidden",
            "8",
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(
        app,
        [
            "evaluate",
            "--policy",
            str(out / "policy.pt"),
            "--dataset",
            str(data),
            "--fqe-steps",
            "5",
            "--fqe-refits",
            "1",
            "--json",
            "--no-progress",
        ],
    )
    assert res.exit_code == 0, res.output
    assert '"wis"' in res.output and '"fqe"' in res.output
    res = runner.invoke(app, ["train", "--algo", "sac", "--dataset", str(data)])
    assert res.exit_code == 2 and "td3bc or cql" in res.output


def test_tensorboard_scalars_match_the_csv_log(pendulum, tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    config = train_config(6, log_every=3, tensorboard=True)
    Trainer("td3bc", pendulum, tmp_path, small_config("td3bc"), config, seed=0).train()
    rows = list(csv.DictReader((tmp_path / "train.csv").open()))
    events = EventAccumulator(str(tmp_path / "tensorboard"))
    events.Reload()
    scalars = events.Scalars("train/critic_loss")
    assert [s.step for s in scalars] == [int(r["step"]) for r in rows] == [3, 6]
    for scalar, row in zip(scalars, rows, strict=True):
        assert scalar.value == pytest.approx(float(row["train/critic_loss"]), rel=1e-6)


def test_tensorboard_without_the_package_fails_before_training(pendulum, tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_tensorboard(name, *args, **kwargs):
        if name == "tensorboard" or name.startswith("tensorboard."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_tensorboard)
    with pytest.raises(ImportError, match="needs the tensorboard package"):
        Trainer(
            "td3bc", pendulum, tmp_path, small_config("td3bc"), train_config(2, tensorboard=True)
        )
    assert not (tmp_path / "train.csv").exists()


@pytest.mark.parametrize("native", [False, True])
def test_bf16_without_native_support_warns(pendulum, tmp_path, monkeypatch, native):
    import warnings

    from neurorl.offline import training

    monkeypatch.setattr(training, "cpu_has_native_bf16", lambda: native)
    config = small_config("td3bc")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        Trainer("td3bc", pendulum, tmp_path, config, train_config(2, bf16=True))
    emulated = [w for w in caught if "no native bfloat16" in str(w.message)]
    assert len(emulated) == (0 if native else 1)
