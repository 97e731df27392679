"""The lecture experiments: exact values and the conditioning findings."""

import dataclasses

import numpy as np
import pytest

from neurorl.experiments import get_experiment
from neurorl.experiments.conditioning import ConditioningConfig, run_trial
from neurorl.runner.units import Unit


def test_conditioning_rpe_moves_from_us_to_cs_and_dips_on_omission():
    cfg = ConditioningConfig(alpha=0.3, gamma=0.9, n_trials=400)
    exp = get_experiment("conditioning")
    table = exp.run_unit(cfg, Unit.of(run=0), np.random.SeedSequence(0))["rpe"]

    def at(trial, t):
        return float(table[(table.trial == trial) & (table.time == t)]["delta"].iloc[0])

    d = cfg.t_us - cfg.t_cs
    assert at(1, cfg.t_us) == pytest.approx(cfg.reward)
    assert all(at(1, t) == 0.0 for t in range(cfg.n_steps) if t != cfg.t_us)
    assert at(cfg.n_trials, cfg.t_cs) == pytest.approx(cfg.gamma**d * cfg.reward, abs=1e-6)
    assert at(cfg.n_trials, cfg.t_us) == pytest.approx(0.0, abs=1e-6)
    assert at(cfg.n_trials + 1, cfg.t_us) == pytest.approx(-cfg.reward, abs=1e-6)


def test_conditioning_learned_values_are_discounted_reward():
    cfg = ConditioningConfig(alpha=0.5, gamma=0.8)
    w = np.zeros(cfg.t_us - cfg.t_cs)
    for _ in range(300):
        w, _, value = run_trial(w, cfg, rewarded=True, learn=True)
    expected = [cfg.gamma ** (cfg.t_us - 1 - t) for t in range(cfg.t_cs, cfg.t_us)]
    np.testing.assert_allclose(value[cfg.t_cs : cfg.t_us], expected, atol=1e-9)
    assert np.all(value[: cfg.t_cs] == 0)


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="t_cs < t_us"):
        ConditioningConfig(t_cs=10, t_us=5)
    cfg = get_experiment("gridworld").default_config()
    with pytest.raises(ValueError, match="unknown algorithm"):
        dataclasses.replace(cfg, algorithms=("dqn",))
