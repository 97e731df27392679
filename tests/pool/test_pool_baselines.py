"""The baselines of pool-offline-rl and the statistics of its outcome criterion (issue 18)."""

import math

import numpy as np
import pandas as pd
import pytest
import torch

from neurorl.analysis.pool_offline_rl import (
    beats,
    best_bc,
    mean_interval,
    paired_difference,
    policy_statistics,
)
from neurorl.offline import Normalizer
from neurorl.pool.table import Layout
from neurorl.pool_rl.baselines import (
    CopyStatePolicy,
    GeometricAimer,
    LinearBehaviourCloning,
    MLPBehaviourCloning,
    UniformRandomPolicy,
    constant_policy,
    fit_best_constant,
)

torch.set_num_threads(1)

NAMES = tuple(
    f"{v}_{a}"
    for v in ("cueballpos", "cueballvel", "targetballpos", "cornerpos", "cueposfront",
              "cueposback", "cuedir")
    for a in ("x", "z")
)  # fmt: skip


def normalizer(low=(100.0, -1.0), high=(110.0, 1.0), d=3):
    return Normalizer((0.0,) * d, (1.0,) * d, low, high, "none", "dataset")


# ---------------------------------------------------------------------- policies
def test_constant_policy_plays_the_same_action_in_every_state():
    out = constant_policy(104.5, 0.2)(np.zeros((3, 5)))
    np.testing.assert_array_equal(out, [[104.5, 0.2]] * 3)


def test_best_constant_picks_the_best_training_score_nearest_the_successful_mean():
    theta = np.linspace(100.0, 110.0, 101)  # 5-95 % quantiles: 100.5 and 109.5
    success = (theta > 104.0) & (theta < 105.0)  # successful mean: 104.5
    seen = []

    def score(policy):  # pots iff the constant angle is within 1 deg of 106
        angle = float(policy(np.zeros((1, 2)))[0, 0])
        seen.append(angle)
        return 1.0 if abs(angle - 106.0) <= 1.0 else 0.0

    chosen, force, rate = fit_best_constant(score, theta, success, 0.3, n_grid=11)
    # grid 100.5, 101.4, ..., 109.5 (step 0.9) plus 104.5; those scoring 1: 105.0 (= 100.5 + 5
    # steps), 105.9, 106.8; the one nearest 104.5 is 105.0
    assert len(seen) == 12
    assert chosen == pytest.approx(105.0)
    assert (force, rate) == (0.3, 1.0)
    with pytest.raises(ValueError, match="at least one success"):
        fit_best_constant(score, theta, np.zeros(101, bool), 0.3)


def test_uniform_random_stays_in_its_bounds_and_follows_its_seed():
    draw = UniformRandomPolicy((100.0, -1.0), (110.0, 1.0), np.random.default_rng(4))
    out = draw(np.zeros((5000, 3)))
    assert out[:, 0].min() >= 100.0 and out[:, 0].max() <= 110.0
    assert abs(out[:, 0].mean() - 105.0) < 0.15  # SD of the mean: 10 / sqrt(12 * 5000) = 0.04
    again = UniformRandomPolicy((100.0, -1.0), (110.0, 1.0), np.random.default_rng(4))
    np.testing.assert_array_equal(again(np.zeros((5000, 3))), out)


def test_linear_bc_recovers_a_linear_behaviour():
    rng = np.random.default_rng(0)
    states = rng.normal(size=(400, 3))
    actions = np.c_[105.0 + 0.5 * states[:, 0] - 0.2 * states[:, 2], 0.1 * states[:, 1]]
    bc = LinearBehaviourCloning.fit(states, actions, normalizer(), ridge=1e-9)
    np.testing.assert_allclose(bc(states[:10]), actions[:10], atol=1e-5)
    with pytest.raises(ValueError, match="paired rows"):
        LinearBehaviourCloning.fit(states, actions[:3], normalizer())


def test_mlp_bc_fits_a_smooth_behaviour_and_is_seeded():
    rng = np.random.default_rng(1)
    states = rng.normal(size=(512, 3))
    actions = np.c_[105.0 + 2.0 * np.tanh(states[:, 0]), 0.5 * np.tanh(states[:, 1])]
    fit = MLPBehaviourCloning(states, actions, normalizer(), (32, 32), 600, seed=3)
    same = MLPBehaviourCloning(states, actions, normalizer(), (32, 32), 600, seed=3)
    np.testing.assert_array_equal(fit(states[:5]), same(states[:5]))
    assert fit.losses[-1] < 0.05 * fit.losses[0]
    assert np.abs(fit(states) - actions)[:, 0].mean() < 0.25  # degrees; the spread is 2


def test_copy_state_returns_the_cue_angle_of_the_state():
    state = np.zeros((2, len(NAMES)))
    state[0, [12, 13]] = (0.0, 1.0)  # cuedir along +z: 90 degrees
    state[1, [12, 13]] = (-1.0, math.sqrt(3.0))  # 120 degrees
    out = CopyStatePolicy((12, 13), 0.25)(state)
    np.testing.assert_allclose(out, [[90.0, 0.25], [120.0, 0.25]])


def test_geometric_aimer_aims_at_the_ghost_ball_of_the_state():
    layout = Layout()
    state = np.zeros((1, len(NAMES)))
    state[0, 0:2] = layout.cue_ball
    state[0, 4:6] = layout.target_ball
    state[0, 6:8] = layout.pocket_position
    out = GeometricAimer(NAMES, layout, 0.1)(state)
    assert out[0, 0] == pytest.approx(layout.ghost_ball_angle())
    # by hand: the ghost ball sits 2R before the target ball on the pocket line
    target, pocket = np.array(layout.target_ball), np.array(layout.pocket_position)
    ghost = target - 2 * layout.physics.radius * (pocket - target) / np.linalg.norm(pocket - target)
    d = ghost - np.array(layout.cue_ball)
    assert out[0, 0] == pytest.approx(math.degrees(math.atan2(d[1], d[0])))


# ---------------------------------------------------------------------- statistics
def test_mean_interval_by_hand():
    mean, lo, hi = mean_interval([0.0, 1.0, 1.0, 0.0])
    half = 3.182446305284263 * math.sqrt(1.0 / 3.0) / 2.0  # t(0.975, 3) * sd / sqrt(4)
    assert (mean, lo, hi) == pytest.approx((0.5, 0.5 - half, 0.5 + half))
    assert math.isnan(mean_interval([0.3])[1])


def rows(policy, kind, outcomes):
    return pd.concat([
        pd.DataFrame({"split": "shot", "policy": policy, "kind": kind, "seed": k,
                      "shot": np.arange(len(o)), "simulator_success": np.asarray(o, bool),
                      "angle_error_deg": 1.0, "metric_success": True})
        for k, o in enumerate(outcomes)
    ])  # fmt: skip


def test_paired_difference_pairs_shots_and_seeds():
    agent = rows("a", "agent", [[1, 1, 1, 0], [1, 1, 0, 0]])
    base = rows("b", "baseline", [[1, 0, 0, 0]])
    out = paired_difference(agent, base)
    # per shot: (1, 1, .5, 0) - (1, 0, 0, 0) = (0, 1, .5, 0): mean 0.375
    assert out["diff"] == pytest.approx(0.375)
    # per seed: 0.75 - 0.25 and 0.5 - 0.25 -> mean 0.375, sd 0.1768, t(0.975, 1) = 12.706
    half = 12.706204736174707 * (0.25 / math.sqrt(2)) / math.sqrt(2)
    assert (out["seed_lo"], out["seed_hi"]) == pytest.approx((0.375 - half, 0.375 + half))
    assert beats(out) is False
    with pytest.raises(ValueError, match="different shots"):
        paired_difference(agent, rows("b", "baseline", [[1, 0, 0]]))


def test_policy_statistics_and_the_better_bc():
    shots = pd.concat([
        rows("bc_linear", "baseline", [[1, 0, 0, 0]]),
        rows("bc_mlp", "baseline", [[1, 1, 0, 0], [1, 1, 1, 0]]),
    ])  # fmt: skip
    stats = policy_statistics(shots)
    mlp = stats[stats["policy"] == "bc_mlp"].iloc[0]
    assert mlp["pot_rate"] == pytest.approx(0.625) and mlp["n_seeds"] == 2
    assert 0.0 <= mlp["pot_lo"] <= mlp["pot_rate"] <= mlp["pot_hi"] <= 1.0
    assert best_bc(stats, "shot") == "bc_mlp"
    assert best_bc(stats, "participant") is None
