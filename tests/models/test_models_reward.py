"""Reward models and the world model's Eq. 4 backup."""

import numpy as np
import pytest

from neurorl.models import (
    GoalReward,
    LastReward,
    LastTransitionReward,
    MeanTransitionReward,
    TransitionModel,
    WorldModel,
    make_reward_model,
)
from neurorl.rules.planning import q_value_backup


def feed(model, transitions, observations):
    for s, a, r, s2 in observations:
        transitions.observe(s, a, s2)
        model.observe(s, a, r, s2, transitions)


def test_last_reward_per_pair_ignores_the_outcome():
    transitions, model = TransitionModel(3, 1), LastReward(3, 1)
    feed(model, transitions, [(0, 0, 1.0, 1), (0, 0, 0.0, 2)])
    assert model.rows[0][0] == 0.0
    assert model.reward(0, 0, 1) == 0.0


def test_last_transition_reward_is_weighted_by_t():
    transitions, model = TransitionModel(3, 1), LastTransitionReward(3, 1)
    feed(model, transitions, [(0, 0, 1.0, 1), (0, 0, 0.0, 2), (0, 0, 3.0, 1)])
    # T(0,0,.) = [0, 2/3, 1/3]; R(0,0,1) = 3 (last), R(0,0,2) = 0.
    assert model.rows[0][0] == pytest.approx(2.0)
    assert model.reward(0, 0, 1) == 3.0
    np.testing.assert_allclose(model.expected, [[2.0], [0.0], [0.0]])


def test_mean_transition_reward_is_a_running_mean():
    transitions, model = TransitionModel(2, 1), MeanTransitionReward(2, 1)
    feed(model, transitions, [(0, 0, 1.0, 1), (0, 0, 0.0, 1), (0, 0, 0.5, 1)])
    assert model.reward(0, 0, 1) == pytest.approx(0.5)
    assert model.rows[0][0] == pytest.approx(0.5)


def test_goal_reward_links_and_overwrites_the_goal_value():
    transitions, model = TransitionModel(4, 2), GoalReward(4, 2)
    feed(model, transitions, [(0, 0, 0.0, 3), (1, 0, 0.0, 2), (1, 0, 1.0, 3)])
    # 3 became a goal on the rewarded entry from (1, 0): only that pair is a link.
    assert model.goals == {3: 1.0}
    assert list(model.links[3]) == [(1, 0)]
    assert model.rows[1][0] == pytest.approx(0.5)  # T(1,0,3) = 1/2 times r_g = 1
    assert model.rows[0][0] == 0.0  # entered 3 before it was known as a goal
    feed(model, transitions, [(1, 1, 0.0, 3)])  # the goal moved: entering 3 now gives 0
    assert model.goals == {3: 0.0}
    assert model.rows[1][0] == 0.0 and model.rows[1][1] == 0.0


def test_make_reward_model_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown reward model"):
        make_reward_model("average", 2, 2)  # type: ignore[arg-type]


def test_world_model_backup_equals_eq4():
    rng = np.random.default_rng(0)
    model = WorldModel(4, 2)
    for _ in range(200):
        s, a = int(rng.integers(4)), int(rng.integers(2))
        s2 = int(rng.integers(4))
        model.observe(s, a, float(s2 == 3), s2)
    v = rng.normal(size=4).tolist()
    for s in range(4):
        for a in range(2):
            expected = q_value_backup(
                model.transitions.probabilities[s, a], model.rewards.expected[s, a], 0.9, v
            )
            assert model.backup(v, s, a, 0.9) == pytest.approx(float(expected), abs=1e-12)


def test_world_model_known_pairs_skip_absorbing_states_and_record_terminals():
    model = WorldModel(3, 1)
    model.observe(0, 0, 0.0, 1)
    model.observe(1, 0, 1.0, 2, terminal=True)
    assert model.terminal.tolist() == [False, False, True]
    model.set_absorbing(1)
    assert model.known_pairs() == [(0, 0)]
    assert model.predecessors(2) == []
    with pytest.raises(ValueError, match="state 5 outside"):
        model.set_absorbing(5)


def test_predecessor_items_filter_by_threshold_and_absorbing_states():
    model = WorldModel(4, 1)
    for s, s2 in [(0, 3), (1, 3), (1, 2), (2, 3)]:
        model.observe(s, 0, 0.0, s2)
    assert model.predecessor_items(3) == [((0, 0), 1.0), ((1, 0), 0.5), ((2, 0), 1.0)]
    assert model.predecessor_items(3, threshold=0.5) == [((0, 0), 1.0), ((2, 0), 1.0)]
    model.set_absorbing(2)
    assert model.predecessor_items(3) == [((0, 0), 1.0), ((1, 0), 0.5)]
