import numpy as np
import pandas as pd
import pytest

from neurorl.offline.dataset import OfflineDataset
from neurorl.offline.episodes import DatasetValidationError, Episode
from neurorl.offline.normalization import Normalizer, normalized_transitions


def make_episode(n_steps, rng, terminal=False, timeout=True, d_s=3, d_a=2, with_lp=False):
    term = np.zeros(n_steps, bool)
    trunc = np.zeros(n_steps, bool)
    term[-1] = terminal
    trunc[-1] = timeout and not terminal
    return Episode(
        observations=rng.normal(size=(n_steps + 1, d_s)),
        actions=rng.uniform(-1, 1, size=(n_steps, d_a)),
        rewards=rng.normal(size=n_steps),
        terminations=term,
        truncations=trunc,
        behavior_log_prob=rng.normal(size=n_steps) if with_lp else None,
        metadata={"subject": int(rng.integers(100))},
    )


def make_dataset(seed=0, n_episodes=6, with_lp=False):
    rng = np.random.default_rng(seed)
    eps = [
        make_episode(int(rng.integers(1, 8)), rng, terminal=i % 2 == 0, with_lp=with_lp)
        for i in range(n_episodes)
    ]
    return OfflineDataset(
        eps,
        observation_names=("x", "y", "z"),
        action_names=("theta", "force"),
        env_id=None,
        metadata={"source": "test"},
    )


def test_no_transition_dropped_including_one_step_timeouts():
    rng = np.random.default_rng(1)
    eps = [make_episode(1, rng, terminal=False, timeout=True) for _ in range(5)]
    eps += [make_episode(100, rng, terminal=False, timeout=True) for _ in range(3)]
    data = OfflineDataset(eps)
    tr = data.transitions()
    assert data.n_transitions == 5 + 300
    assert tr.observations.shape == (305, 3)
    # a timeout is not a terminal: bootstrapping continues
    assert tr.terminals.sum() == 0
    # next observation of the last step is the stored final observation
    np.testing.assert_array_equal(tr.next_observations[4], eps[4].observations[1])


@pytest.mark.parametrize("suffix", [".parquet", ".npz"])
def test_round_trip(tmp_path, suffix):
    data = make_dataset(with_lp=True)
    path = data.save(tmp_path / f"d{suffix}")
    back = OfflineDataset.load(path)
    assert back.n_episodes == data.n_episodes
    assert back.observation_names == data.observation_names
    assert back.action_names == data.action_names
    assert back.metadata == {"source": "test"}
    for a, b in zip(data.episodes, back.episodes, strict=True):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.actions, b.actions)
        np.testing.assert_array_equal(a.rewards, b.rewards)
        np.testing.assert_array_equal(a.terminations, b.terminations)
        np.testing.assert_array_equal(a.truncations, b.truncations)
        np.testing.assert_array_equal(a.behavior_log_prob, b.behavior_log_prob)
        assert a.metadata == b.metadata


def test_parquet_schema_columns(tmp_path):
    data = make_dataset()
    frame = data.to_frame()
    assert list(frame.columns[:5]) == ["episode", "step", "obs.x", "obs.y", "obs.z"]
    assert {"next_obs.x", "action.theta", "action.force", "reward", "terminal", "timeout"} <= set(
        frame.columns
    )
    assert len(frame) == data.n_transitions


def test_from_frame_rejects_inconsistent_next_obs():
    frame = make_dataset().to_frame()
    frame.loc[1, "next_obs.x"] += 1.0  # episode 0, step 1 (the first episode has >= 1 step)
    ep0_len = int((frame["episode"] == 0).sum())
    if ep0_len < 3:
        pytest.skip("episode too short for this check")
    with pytest.raises(DatasetValidationError, match=r"episode 0.*next_obs.*step 1"):
        OfflineDataset.from_frame(frame)


def test_split_by_episode_is_disjoint_and_complete():
    data = make_dataset(n_episodes=10)
    train, test = data.split(0.2, np.random.default_rng(0))
    assert train.n_episodes == 8 and test.n_episodes == 2
    ids = {id(e) for e in train.episodes} | {id(e) for e in test.episodes}
    assert ids == {id(e) for e in data.episodes}
    assert train.n_transitions + test.n_transitions == data.n_transitions


def _episode(**overrides):
    base = {
        "observations": np.zeros((4, 2)),
        "actions": np.zeros((3, 1)),
        "rewards": np.zeros(3),
        "terminations": np.array([False, False, True]),
        "truncations": np.zeros(3, bool),
    }
    base.update(overrides)
    return Episode(**base)


@pytest.mark.parametrize(
    ("overrides", "pattern"),
    [
        ({"observations": np.zeros((3, 2))}, "episode 1: field 'observations' has length 3"),
        (
            {"rewards": np.array([0.0, np.nan, 0.0])},
            "episode 1: field 'rewards' has NaN/inf at step 1",
        ),
        (
            {"observations": np.array([[0, 0], [0, np.inf], [0, 0], [0, 0]])},
            "episode 1: field 'observations' has NaN/inf at step 1",
        ),
        (
            {
                "actions": np.zeros((0, 1)),
                "rewards": np.zeros(0),
                "terminations": np.zeros(0),
                "truncations": np.zeros(0),
                "observations": np.zeros((1, 2)),
            },
            "episode 1: empty episode",
        ),
        (
            {"actions": np.array([[0.0], [3.0], [0.0]])},
            "episode 1: field 'actions' step 1 dimension 0",
        ),
        (
            {"terminations": np.array([True, False, False])},
            "episode 1: field 'terminations' is True at step 0",
        ),
    ],
)
def test_validation_errors_name_episode_and_field(overrides, pattern):
    with pytest.raises(DatasetValidationError, match=pattern):
        OfflineDataset([_episode(), _episode(**overrides)], action_low=[-2.0], action_high=[2.0])


def test_normalizer_fitted_on_train_only():
    data = make_dataset(n_episodes=10)
    train, _test = data.split(0.3, np.random.default_rng(3))
    norm = Normalizer.fit(train, "standard")
    states = np.concatenate([ep.observations for ep in train.episodes])
    z = norm.normalize_observation(states)
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-5)
    # std / (std + 1e-3), the eps of sfujim/TD3_BC
    expected = states.std(0) / (states.std(0) + 1e-3)
    np.testing.assert_allclose(z.std(0), expected, rtol=1e-4)
    tr = normalized_transitions(train, norm)
    assert tr.actions.min() == pytest.approx(-1.0) and tr.actions.max() == pytest.approx(1.0)
    back = norm.denormalize_action(tr.actions)
    np.testing.assert_allclose(back, train.transitions().actions, atol=1e-5)
    assert Normalizer.from_dict(norm.to_dict()) == norm


def test_minmax_normalizer_maps_train_states_to_unit_interval():
    train = make_dataset()
    norm = Normalizer.fit(train, "minmax")
    z = norm.normalize_observation(np.concatenate([ep.observations for ep in train.episodes]))
    assert z.min() == pytest.approx(0.0, abs=1e-6)
    assert 0.999 < z.max() <= 1.0


def test_action_bounds_define_action_scaling():
    rng = np.random.default_rng(0)
    ep = make_episode(5, rng, d_a=1)
    data = OfflineDataset([ep], action_low=[-2.0], action_high=[2.0])
    norm = Normalizer.fit(data)
    np.testing.assert_allclose(
        norm.normalize_action(np.array([[-2.0], [0.0], [2.0]])).ravel(), [-1, 0, 1]
    )
    assert norm.action_log_jacobian == pytest.approx(np.log(0.5))


def test_load_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        OfflineDataset.load(tmp_path / "none.parquet")
    (tmp_path / "x.csv").write_text("a")
    with pytest.raises(ValueError, match="unknown dataset format"):
        OfflineDataset.load(tmp_path / "x.csv")
    with pytest.raises(DatasetValidationError, match="missing columns"):
        OfflineDataset.from_frame(pd.DataFrame({"episode": [0]}))


def test_minari_round_trip_if_available(tmp_path, monkeypatch):
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    from neurorl.offline.dataset import from_minari

    rng = np.random.default_rng(0)
    buffers = []
    import gymnasium as gym

    for i in range(3):
        n = 4 + i
        buffers.append(
            minari.data_collector.EpisodeBuffer(
                id=i,
                observations=rng.normal(size=(n + 1, 3)).astype(np.float32),
                actions=rng.uniform(-1, 1, size=(n, 2)).astype(np.float32),
                rewards=rng.normal(size=n),
                terminations=np.r_[np.zeros(n - 1, bool), True],
                truncations=np.zeros(n, bool),
            )
        )
    minari.create_dataset_from_buffers(
        "test/local-v0",
        buffer=buffers,
        observation_space=gym.spaces.Box(-np.inf, np.inf, (3,), np.float32),
        action_space=gym.spaces.Box(-1, 1, (2,), np.float32),
        algorithm_name="test",
    )
    data = from_minari("test/local-v0")
    assert data.n_episodes == 3 and data.n_transitions == 4 + 5 + 6
