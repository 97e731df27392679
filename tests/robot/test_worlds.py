"""The two robot worlds as TabularMDPs, against the spec's numbers (Massi 2022 spec 3.1, 4.1)."""

from __future__ import annotations

import numpy as np
import pytest

from neurorl.envs import TabularMDP
from neurorl.robot import (
    RobotMDP,
    circular_maze,
    circular_maze_map,
    circular_maze_transition,
    deterministic_transition,
    outcome_entropy,
    realistic_world,
    realistic_world_map,
)

REFERENCE_TIES = {
    (3, 0): 30,
    (8, 5): 14,
    (12, 2): 24,
    (13, 2): 12,
    (17, 1): 34,
    (17, 6): 19,
    (26, 1): 35,
    (26, 5): 1,
    (29, 4): 14,
}


def greedy_path(mdp: TabularMDP, start: int, goal: int, gamma: float = 0.9) -> list[int]:
    """Value iteration to machine precision, then follow the most likely successor."""
    q = np.zeros((mdp.n_states, mdp.n_actions))
    reward = mdp.expected_reward
    for _ in range(2000):
        v = np.where(mdp.terminal, 0.0, np.where(mdp.allowed_actions, q, -np.inf).max(axis=1))
        q_new = reward + gamma * mdp.transition @ v
        if np.max(np.abs(q_new - q)) < 1e-14:
            break
        q = q_new
    path, s = [start], start
    while s != goal and len(path) < 50:
        a = int(np.argmax(np.where(mdp.allowed_actions[s], q[s], -np.inf)))
        s = int(np.argmax(mdp.transition[s, a]))
        path.append(s)
    return path


@pytest.mark.parametrize("world", ["deterministic", "stochastic"])
def test_circular_rebuilt_equals_shipped_tables(world: str) -> None:
    rebuilt = circular_maze_transition(world)  # type: ignore[arg-type]
    shipped = circular_maze_transition(world, source="tables")  # type: ignore[arg-type]
    np.testing.assert_array_equal(rebuilt, shipped)


def test_circular_maze_structure() -> None:
    det = circular_maze("deterministic")
    sto = circular_maze("stochastic")
    for mdp in (det, sto):
        assert isinstance(mdp, RobotMDP) and isinstance(mdp, TabularMDP)
        assert mdp.transition.shape == (36, 8, 36)
        assert mdp.forbidden_pairs == [(18, 2), (35, 7)]
        sums = mdp.transition.sum(axis=-1)
        np.testing.assert_allclose(sums[mdp.allowed_actions], 1.0, atol=1e-12)
        assert np.all(sums[~mdp.allowed_actions] == 0)
        assert mdp.state_coords is not None and mdp.state_coords.shape == (36, 2)
        assert mdp.start_distribution[35] == 1 and mdp.terminal.tolist().count(True) == 1
        assert mdp.terminal[22] and mdp.reward[0, 0, 22] == 1.0
    # spec statistics: 286 allowed pairs, 2.13 successors (max 4), 0.68 bit; 49 self-loops
    allowed = sto.allowed_actions
    assert allowed.sum() == 286
    successors = np.count_nonzero(sto.transition, axis=-1)[allowed]
    assert successors.mean() == pytest.approx(2.13, abs=0.005) and successors.max() == 4
    assert outcome_entropy(sto.transition)[allowed].mean() == pytest.approx(0.68, abs=0.005)
    self_loops = sum(det.transition[s, a, s] == 1 for s, a in np.argwhere(allowed))
    assert self_loops == 49


def test_deterministic_is_argmax_of_stochastic_with_reference_ties() -> None:
    sto = circular_maze("stochastic").transition
    det = circular_maze("deterministic").transition
    np.testing.assert_array_equal(det, deterministic_transition(sto, tie_rule="second"))
    for (s, a), successor in REFERENCE_TIES.items():
        assert det[s, a, successor] == 1
    first = circular_maze("deterministic", tie_rule="first").transition
    differ = {(int(s), int(a)) for s, a in np.argwhere(np.any(first != det, axis=-1))}
    assert differ == set(REFERENCE_TIES)
    assert np.all(circular_maze("deterministic").entropy == 0)


def test_circular_greedy_paths_of_spec() -> None:
    assert greedy_path(circular_maze("deterministic", goal=22), 35, 22) == [
        35,
        28,
        26,
        1,
        23,
        10,
        22,
    ]
    assert greedy_path(circular_maze("deterministic", goal=4), 35, 4) == [35, 28, 27, 30, 3, 4]


def test_circular_goal_none_and_bad_goal() -> None:
    bare = circular_maze("stochastic", goal=None)
    assert not bare.terminal.any() and np.all(bare.reward == 0)
    with pytest.raises(ValueError, match="goal 36 out of range"):
        circular_maze(goal=36)
    with pytest.raises(ValueError, match="world must be"):
        circular_maze("noisy")  # type: ignore[arg-type]


def test_realistic_world() -> None:
    mdp = realistic_world()
    assert mdp.transition.shape == (38, 8, 38) and mdp.allowed_actions.all()
    np.testing.assert_allclose(mdp.transition.sum(axis=-1), 1.0, atol=1e-12)
    assert mdp.goal == 18 and not mdp.terminal.any()
    np.testing.assert_allclose(mdp.transition[18][:, [0, 32]], 0.5)
    assert mdp.start_distribution[[0, 32]].tolist() == [0.5, 0.5]
    assert mdp.reward[3, 0, 18] == 1 and mdp.reward[3, 0, 34] == 0
    # the data rows: T = count / sum, with the duplicate (32, 4 -> 14) merged (10 of 5357)
    np.testing.assert_allclose(mdp.transition[32, 4, 14], 10 / mdp.counts[32, 4].sum())
    assert mdp.counts.sum() == 5357
    # spec: mean outcome entropy 1.04 bit, mean self-transition 0.25 (data rows)
    data = realistic_world(teleport=False)
    assert outcome_entropy(data.transition).mean() == pytest.approx(1.04, abs=0.01)
    self_prob = data.transition[np.arange(38), :, np.arange(38)]
    assert self_prob.mean() == pytest.approx(0.25, abs=0.01)
    moved = realistic_world(goal=34)
    np.testing.assert_array_equal(moved.transition[18], data.transition[18])
    np.testing.assert_allclose(moved.transition[34][:, [0, 32]], 0.5)
    assert realistic_world(first_state=0).start_distribution[0] == 1


def test_env_steps_follow_the_model() -> None:
    mdp = realistic_world()
    rng = np.random.default_rng(0)
    states = np.full(20000, 31)
    actions = np.full(20000, 2)
    nxt = mdp.sample_next_states(states, actions, rng)
    freq = np.bincount(nxt, minlength=38) / nxt.size
    # 4 standard errors of a binomial frequency
    bound = 4 * np.sqrt(mdp.transition[31, 2] * (1 - mdp.transition[31, 2]) / nxt.size) + 1e-12
    assert np.all(np.abs(freq - mdp.transition[31, 2]) <= bound)


def test_arena_maps_register_with_centres() -> None:
    circle = circular_maze_map()
    centres = circular_maze("stochastic").state_coords
    assert centres is not None
    rows, cols = circle.world_to_pixel(centres).T
    # the reference figure's registration is approximate: state 34 lands on the wall ring,
    # every other centre inside the free disc, and all within one pixel (8 cm) of it
    assert np.flatnonzero(circle.image[rows, cols] < 250).tolist() == [34]
    for r, c in zip(rows, cols, strict=True):
        assert np.any(circle.image[r - 1 : r + 2, c - 1 : c + 2] > 250)
    real = realistic_world_map()
    coords = realistic_world().state_coords
    assert coords is not None
    rows, cols = real.world_to_pixel(coords).T
    assert np.all(real.image[rows, cols] > 250)


def test_gymnasium_contract_and_pickle() -> None:
    import pickle

    from gymnasium.utils.env_checker import check_env

    for mdp in (circular_maze("stochastic"), realistic_world()):
        check_env(mdp, skip_render_check=True)
        clone = pickle.loads(pickle.dumps(mdp))
        np.testing.assert_array_equal(clone.transition, mdp.transition)
        assert clone.state_coords is not None
        a, _ = mdp.reset(seed=5)
        b, _ = clone.reset(seed=5)
        assert a == b
