import pytest

from neurorl.pool.participants import RecorderConfig, StudyConfig, generate_study


@pytest.fixture(scope="session")
def small_study():
    config = StudyConfig(n_participants=2, n_blocks=2, trials_per_block=5, perturbed_blocks=(2, 2))
    return generate_study(config, RecorderConfig(), seed=5)
