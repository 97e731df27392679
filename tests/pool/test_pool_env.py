import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from neurorl.pool.env import PoolShotEnv
from neurorl.pool.table import Layout


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # physical units by design
def test_passes_the_gymnasium_checker():
    check_env(PoolShotEnv(position_jitter=0.01), skip_render_check=True)


def test_ghost_ball_aim_pots_and_rotation_needs_compensation():
    env = PoolShotEnv()
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs, [0.04, -0.32, -0.21, 0.54, -0.31, 0.65], atol=1e-6)
    aim = info["ghost_ball_angle"]
    _, reward, terminated, truncated, step_info = env.step(np.array([aim, 1.5], dtype=np.float32))
    assert reward == 1.0 and terminated and not truncated and step_info["pocketed"]
    rotated = PoolShotEnv(rotation_deg=5.0)
    rotated.reset(seed=0)
    assert rotated.step(np.array([aim, 1.5], dtype=np.float32))[1] == 0.0
    assert rotated.step(np.array([aim - 5.0, 1.5], dtype=np.float32))[1] == 1.0


def test_graded_reward_grows_towards_the_pocket():
    env = PoolShotEnv(reward="graded")
    _, info = env.reset(seed=0)
    aim = info["ghost_ball_angle"]
    rewards = [env.step(np.array([aim + d, 1.5], dtype=np.float32))[1] for d in (4.0, 3.0, 2.0)]
    assert rewards[0] < rewards[1] < rewards[2] < 0.0
    assert env.step(np.array([aim + 19.0, 1.5], dtype=np.float32))[1] == -1.0  # target missed


def test_jitter_is_seeded_and_bad_arguments_raise():
    env = PoolShotEnv(position_jitter=0.02)
    a, _ = env.reset(seed=3)
    b, _ = env.reset(seed=3)
    c, _ = env.reset(seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.abs(a[:2] - np.array(Layout().cue_ball)).max() <= 0.02 + 1e-6
    with pytest.raises(ValueError, match="reward"):
        PoolShotEnv(reward="dense")  # type: ignore[arg-type]
