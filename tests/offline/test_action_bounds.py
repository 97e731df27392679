"""Action scaling from declared bounds (dataset, then env), clipping with a counted warning."""

import numpy as np
import pytest

from neurorl.offline import (
    ActionBoundsWarning,
    Episode,
    Normalizer,
    OfflineDataset,
    action_clip_report,
    normalized_transitions,
)


def dataset(actions, **kwargs):
    """One episode whose actions are ``actions`` (T, 1)."""
    actions = np.asarray(actions, float).reshape(-1, 1)
    n = len(actions)
    ep = Episode(
        observations=np.arange(n + 1, dtype=float)[:, None],
        actions=actions,
        rewards=np.zeros(n),
        terminations=np.zeros(n, bool),
        truncations=np.r_[np.zeros(n - 1, bool), True],
    )
    return OfflineDataset([ep], **kwargs)


def test_env_bounds_set_the_scale_and_outliers_are_clipped_with_a_count():
    data = dataset([-5.0, -2.0, 0.0, 1.0, 3.5])
    norm = Normalizer.fit(data, env_bounds=([-2.0], [2.0]))
    assert (norm.action_low, norm.action_high, norm.action_source) == ((-2.0,), (2.0,), "env")
    # zero torque maps to zero (with the data range -5..3.5 it would map to 2*5/8.5 - 1 = 0.176)
    assert norm.normalize_action(np.array([[0.0]]))[0, 0] == 0.0
    report = action_clip_report(data.transitions().actions, norm)
    assert (report.n_outside, report.n_actions) == (2, 5)
    assert report.max_below == (3.0,) and report.max_above == (1.5,)
    with pytest.warns(ActionBoundsWarning, match=r"2 of 5 logged actions \(40.0 %\)") as caught:
        tr = normalized_transitions(data, norm)
    assert "below low [3]" in str(caught[0].message) and "above high [1.5]" in str(
        caught[0].message
    )
    np.testing.assert_allclose(tr.actions[:, 0], [-1.0, -1.0, 0.0, 0.5, 1.0])


def test_dataset_bounds_take_precedence_over_the_env_and_need_no_clipping():
    data = dataset([-1.0, 0.5], action_low=[-1.0], action_high=[1.0])
    norm = Normalizer.fit(data, env_bounds=([-2.0], [2.0]))
    assert (norm.action_low, norm.action_high, norm.action_source) == ((-1.0,), (1.0,), "dataset")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing outside: no warning at all
        tr = normalized_transitions(data, norm)
    np.testing.assert_allclose(tr.actions[:, 0], [-1.0, 0.5])


def test_data_range_is_a_warned_fallback():
    data = dataset([-3.0, 1.0])
    with pytest.warns(
        ActionBoundsWarning, match=r"no action bounds declared.*low=\[-3\] high=\[1\]"
    ):
        norm = Normalizer.fit(data)
    assert norm.action_source == "data range"
    np.testing.assert_allclose(norm.normalize_action(np.array([[-3.0], [1.0]]))[:, 0], [-1, 1])
    assert Normalizer.from_dict(norm.to_dict()) == norm
    # a normaliser saved before action_source existed reads as declared bounds
    old = {k: v for k, v in norm.to_dict().items() if k != "action_source"}
    assert Normalizer.from_dict(old).action_source == "dataset"


def test_bad_env_bounds_are_refused():
    with pytest.raises(ValueError, match="env_bounds"):
        Normalizer.fit(dataset([0.0]), env_bounds=([1.0], [1.0]))


def test_trainer_uses_the_pendulum_env_bounds(tmp_path):
    import json

    from neurorl.offline.pendulum import make_pendulum_dataset
    from neurorl.offline.td3_bc import TD3BCConfig
    from neurorl.offline.training import TrainConfig, Trainer, env_action_bounds

    assert env_action_bounds("Pendulum-v1") == ([-2.0], [2.0])
    assert env_action_bounds("not-a-registered-env-v0") is None
    data = make_pendulum_dataset("medium", n_episodes=6, horizon=30, seed=0)
    cfg = TrainConfig(steps=1, eval_every=0, progress=False, n_eval_episodes=0)
    with pytest.warns(ActionBoundsWarning, match="logged actions"):
        trainer = Trainer("td3bc", data, tmp_path, TD3BCConfig(hidden=(8,)), cfg, seed=0)
    assert trainer.normalizer.action_low == (-2.0,) and trainer.normalizer.action_high == (2.0,)
    train_actions = np.concatenate([ep.actions for ep in trainer.train_set.episodes])[:, 0]
    expected = int((np.abs(train_actions) > 2.0).sum())
    assert expected > 0 and trainer.action_clipping.n_outside == expected
    assert float(trainer.sampler.all().actions.abs().max()) <= 1.0
    trainer.train()
    saved = json.loads((tmp_path / "config.json").read_text())
    assert saved["action_clipping"]["n_outside"] == expected
    assert saved["normalizer"]["action_source"] == "env"
