"""The MF and MB experts of Massi et al. (2022) §4.1: updates, stop criteria, budgets, fast path."""

from __future__ import annotations

import numpy as np
import pytest

from neurorl.agents.experts import (
    HAVE_NUMBA,
    MBExpert,
    MBExpertConfig,
    MFExpert,
    MFExpertConfig,
    mf_replay,
)
from neurorl.rules.arbitration import activation_decay


def _random_mdp(n_states: int, n_actions: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.dirichlet(np.full(n_states, 0.3), size=(n_states, n_actions))


def _drive(
    mb: MBExpert | None,
    mf: MFExpert | None,
    transition: np.ndarray,
    steps: int,
    goal: int,
    seed: int,
) -> tuple[list[int], list[int]]:
    """Random behaviour in a random MDP with a rewarded goal; returns the backups per step."""
    rng = np.random.default_rng(seed)
    n_states, n_actions, _ = transition.shape
    s, skip = 0, False
    mb_counts, mf_counts = [], []
    for _ in range(steps):
        a = int(rng.integers(n_actions))
        s_next = int(rng.choice(n_states, p=transition[s, a]))
        r = 1.0 if s_next == goal else 0.0
        for expert in (mb, mf):
            if expert is None:
                continue
            if r > 0:
                expert.reward_received(s_next)
            if not skip:
                expert.learn(s, a, r, s_next)
        if mb is not None:
            mb_counts.append(mb.plan()["plan/backups"])
        if mf is not None:
            mf_counts.append(mf.plan()["plan/backups"])
        skip = r > 0
        s = 0 if r > 0 else s_next
    return mb_counts, mf_counts


# --- MF ------------------------------------------------------------------------------------


def test_mf_learn_is_eq1_and_fills_a_fifo_buffer() -> None:
    mf = MFExpert(3, 2, MFExpertConfig(buffer_size=2, q_init=0.5), np.random.default_rng(0))
    mf.learn(0, 1, 1.0, 2)
    assert mf.q_values[0, 1] == pytest.approx(0.5 + 0.6 * (1.0 + 0.9 * 0.5 - 0.5))
    mf.learn(1, 0, 0.0, 0)
    mf.learn(2, 1, 0.0, 1)  # evicts the oldest
    np.testing.assert_array_equal(mf.buffer, [[1, 0, 0.0, 0], [2, 1, 0.0, 1]])
    mf.reward_received(2)
    np.testing.assert_array_equal(mf.q_values[2], [0.0, 0.0])
    assert mf.plan()["plan/backups"] == 0  # replay disabled


def test_mf_replay_stops_by_the_activation_criterion_hand_case() -> None:
    # One stored transition (0, 0, r=1, 1) with Q = 0 and alpha = 0.5: delta_k = 0.5^k and the
    # activation is RB tau^k, so the criterion 100 (0.5 tau)^k < 0.1 first holds at k = 10.
    q = np.zeros((2, 1))
    buffer = np.array([[0.0, 0.0, 1.0, 1.0]])
    tau = activation_decay(100.0, 0.1)
    assert 100 * (0.5 * tau) ** 9 > 0.1 > 100 * (0.5 * tau) ** 10
    n = mf_replay(q, buffer, 1, 0.5, 0.9, 100.0, tau, 0.1, 10_000, False, np.random.default_rng(0))
    assert n == 10
    assert q[0, 0] == pytest.approx(1 - 0.5**10)
    # A budget stops it earlier, exactly at the budget.
    q = np.zeros((2, 1))
    assert (
        mf_replay(q, buffer, 1, 0.5, 0.9, 100.0, tau, 0.1, 4, False, np.random.default_rng(0)) == 4
    )
    assert (
        mf_replay(q, buffer, 0, 0.5, 0.9, 100.0, tau, 0.1, 4, False, np.random.default_rng(0)) == 0
    )


@pytest.mark.parametrize("sampling", ["shuffled", "with_replacement"])
def test_mf_replay_budget_is_never_exceeded(sampling: str) -> None:
    transition = _random_mdp(8, 3, 1)
    cfg = MFExpertConfig(replay=True, replay_budget=13, sampling=sampling)  # type: ignore[arg-type]
    mf = MFExpert(8, 3, cfg, np.random.default_rng(2))
    _, counts = _drive(None, mf, transition, 300, goal=7, seed=3)
    assert max(counts) == 13 and min(counts) >= 1


def test_mf_shuffled_replay_visits_every_tuple_once_per_pass() -> None:
    # Distinct pairs, no bootstrapping (s' = terminal-like state with Q = 0): after exactly one
    # pass over n tuples, each Q moved once.
    n = 5
    q = np.zeros((n + 1, 1))
    buffer = np.array([[s, 0, 1.0, n] for s in range(n)], dtype=float)
    mf_replay(q, buffer, n, 0.5, 0.9, 100.0, 0.9, 1e-12, n, False, np.random.default_rng(4))
    np.testing.assert_allclose(q[:n, 0], 0.5)


# --- MB ------------------------------------------------------------------------------------


def _teach_chain(mb: MBExpert) -> None:
    """States 0, 1 and goal 2; action 0 stays, action 1 moves right; reward 1 on entering 2."""
    mb.learn(0, 0, 0.0, 0)
    mb.learn(0, 1, 0.0, 1)
    mb.learn(1, 0, 0.0, 1)
    mb.reward_received(2)
    mb.learn(1, 1, 1.0, 2)


def test_mb_value_iteration_reaches_the_eq7_criterion_on_a_known_mdp() -> None:
    mb = MBExpert(3, 2, MBExpertConfig(epsilon=0.01), np.random.default_rng(0))
    _teach_chain(mb)
    assert mb.known_goal.tolist() == [False, False, True]
    assert mb.residual() > 0.01
    backups = mb.plan()["plan/backups"]
    assert backups > 0
    assert mb.residual() < 0.01
    # With a tiny threshold the Q-table is the analytic fixed point (gamma = 0.95).
    precise = MBExpert(3, 2, MBExpertConfig(epsilon=1e-12), np.random.default_rng(0))
    _teach_chain(precise)
    precise.plan()
    expected = [[0.95**2, 0.95], [0.95, 1.0], [0.0, 0.0]]
    np.testing.assert_allclose(precise.q_values, expected, atol=1e-10)
    assert precise.plan()["plan/backups"] == 0  # converged: nothing left to do


def test_mb_budget_is_never_exceeded_and_binds() -> None:
    transition = _random_mdp(10, 3, 5)
    mb = MBExpert(10, 3, MBExpertConfig(budget=7), np.random.default_rng(6))
    counts, _ = _drive(mb, None, transition, 200, goal=9, seed=7)
    assert max(counts) == 7
    unlimited = MBExpert(10, 3, MBExpertConfig(), np.random.default_rng(6))
    counts, _ = _drive(unlimited, None, transition, 200, goal=9, seed=7)
    assert max(counts) > 7
    assert unlimited.residual() < 0.01


def test_mb_goal_is_absorbing_and_its_value_is_overwritten() -> None:
    mb = MBExpert(3, 2, MBExpertConfig(), np.random.default_rng(0))
    mb.learn(2, 0, 0.0, 1)  # 2 is an ordinary state first
    assert mb.known_pair[2, 0]
    mb.learn(0, 1, 1.0, 2)
    assert mb.known_goal[2] and not mb.known_pair[2].any() and mb.goal_value[2] == 1.0
    mb.learn(2, 1, 0.0, 0)  # transitions out of a known goal are not learned
    assert not mb.known_pair[2].any()
    mb.learn(1, 1, 0.0, 2)  # entering the old goal without reward: r_g is overwritten to 0
    assert mb.goal_value[2] == 0.0


def test_mb_exact_window_keeps_the_last_outcomes() -> None:
    mb = MBExpert(3, 1, MBExpertConfig(window=3), np.random.default_rng(0))
    for s_next in (1, 1, 2, 2, 2):
        mb.learn(0, 0, 0.0, s_next)
    np.testing.assert_allclose(mb.transition[0, 0], [0.0, 0.0, 1.0])
    mb.learn(0, 0, 0.0, 1)
    np.testing.assert_allclose(mb.transition[0, 0], [0.0, 1 / 3, 2 / 3])


def test_mb_reference_window_per_successor() -> None:
    mb = MBExpert(3, 1, MBExpertConfig(window=3, window_rule="reference"), np.random.default_rng(0))
    mb.learn(0, 0, 0.0, 1)
    mb.learn(0, 0, 0.0, 1)  # window of 1: 0b11
    mb.learn(0, 0, 0.0, 2)  # new successor: fresh window 0b1, the other is not shifted
    np.testing.assert_allclose(mb.transition[0, 0], [0.0, 2 / 3, 1 / 3])
    mb.learn(0, 0, 0.0, 1)  # 1: 0b111, 2: 0b10
    np.testing.assert_allclose(mb.transition[0, 0], [0.0, 3 / 4, 1 / 4])


def test_configs_validate() -> None:
    with pytest.raises(ValueError, match="alpha"):
        MFExpertConfig(alpha=0.0)
    with pytest.raises(ValueError, match="budget"):
        MBExpertConfig(budget=-1)
    with pytest.raises(ValueError, match="window_rule"):
        MBExpertConfig(window_rule="sliding")  # type: ignore[arg-type]


# --- the compiled path equals the reference path -------------------------------------------


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_fast_path_is_bit_identical_to_the_reference_path() -> None:
    transition = _random_mdp(9, 3, 8)
    results = []
    for fast in (False, True):
        mb = MBExpert(9, 3, MBExpertConfig(budget=40), np.random.default_rng(9), fast=fast)
        cfg = MFExpertConfig(replay=True, sampling="shuffled")
        mf = MFExpert(9, 3, cfg, np.random.default_rng(10), fast=fast)
        counts = _drive(mb, mf, transition, 150, goal=8, seed=11)
        results.append(
            (counts, mb.q_values.copy(), mf.q_values.copy(), mb.rng.random(), mf.rng.random())
        )
    (c0, mbq0, mfq0, u0, v0), (c1, mbq1, mfq1, u1, v1) = results
    assert c0 == c1
    np.testing.assert_array_equal(mbq0, mbq1)
    np.testing.assert_array_equal(mfq0, mfq1)
    assert (u0, v0) == (u1, v1)  # the generators were consumed identically


# --- cross-checks against the replay layer's independent implementations --------------------


def test_mb_fixed_point_equals_neurorl_value_iteration() -> None:
    from neurorl.rules.planning import value_iteration

    transition = _random_mdp(6, 2, 12)
    mb = MBExpert(6, 2, MBExpertConfig(epsilon=1e-11), np.random.default_rng(13))
    _drive(mb, None, transition, 600, goal=5, seed=14)
    assert mb.known_pair[:5].all()  # every pair of the non-goal states was learned
    mb.plan()
    reward = mb.transition[:, :, mb.known_goal] @ mb.goal_value[mb.known_goal]
    expected, _ = value_iteration(mb.transition, reward, 0.95, tol=1e-13, terminal=mb.known_goal)
    np.testing.assert_allclose(mb.q_values[:5], expected[:5], atol=1e-9)


def test_mf_replay_stops_where_the_replay_layer_activation_decay_stops() -> None:
    from neurorl.replay.stopping import ActivationDecay

    rng = np.random.default_rng(15)
    n = 30
    buffer = np.column_stack(
        [
            rng.integers(0, 5, n),
            rng.integers(0, 2, n),
            (rng.random(n) < 0.2) * 1.0,
            rng.integers(0, 5, n),
        ]
    ).astype(float)
    q_start = rng.random((5, 2))
    # Our loop, drawing tuples with replacement.
    q = q_start.copy()
    count = mf_replay(
        q,
        buffer,
        n,
        0.6,
        0.9,
        100.0,
        activation_decay(100.0, 0.1),
        0.1,
        100_000,
        True,
        np.random.default_rng(16),
    )
    # The same draws, with the replay layer's criterion object deciding when to stop.
    q_check, draws, stop = q_start.copy(), np.random.default_rng(16), ActivationDecay(0.1, 100.0)
    stop.begin(None)
    reference_count = 0
    while True:
        s, a, r, s_next = buffer[min(int(draws.random() * n), n - 1)]
        s, a, s_next = int(s), int(a), int(s_next)
        old = q_check[s, a]
        q_check[s, a] = old + 0.6 * (r + 0.9 * q_check[s_next].max() - old)
        reference_count += 1
        if stop.after_backup(s, a, old, q_check[s, a]):
            break
    assert count == reference_count
    np.testing.assert_allclose(q, q_check, rtol=0, atol=1e-12)


def test_experts_act_alone_behind_the_agent_protocol() -> None:
    from neurorl.core.protocols import Agent
    from neurorl.envs import corridor
    from neurorl.runner.loop import run_episode

    env = corridor()  # S....G: the optimum is 5 steps east
    n_states, n_actions = env.transition.shape[:2]
    mb = MBExpert(n_states, n_actions, MBExpertConfig(), np.random.default_rng(0))
    mf = MFExpert(n_states, n_actions, MFExpertConfig(replay=True), np.random.default_rng(0))
    assert isinstance(mb, Agent) and isinstance(mf, Agent)
    lengths = {}
    for expert in (mb, mf):
        episodes = [run_episode(env, expert, max_steps=200, seed=i) for i in range(30)]
        assert all(e.terminated for e in episodes[-5:])
        lengths[expert.name] = [e.length for e in episodes]
        assert expert.metrics()["plan/backups"] > 0
    # The model-based expert knows the way after a few episodes: the last ones are near the
    # optimum of 5 steps (the softmax with beta = 50 still explores a little).
    assert np.mean(lengths["mb"][-5:]) <= 7
    assert np.mean(lengths["mf"][-5:]) < np.mean(lengths["mf"][:3])


def _toy_expert(**options: object) -> MBExpert:
    """Three states; (1, 0) once wandered into 2 without reward, then (0, 0) is rewarded there."""
    config = MBExpertConfig(q_init=0.0, **options)  # type: ignore[arg-type]
    mb = MBExpert(3, 2, config, np.random.default_rng(0), fast=False)
    mb.learn(1, 0, 0.0, 2)  # 2 is not a goal yet
    mb.learn(0, 0, 1.0, 2)  # the reward: 2 becomes the goal, delivered by (0, 0)
    return mb


def test_only_the_pair_that_delivered_the_reward_is_credited() -> None:
    # spec §4.2: R^(s, a) = T^(s, a, g) r_g for the recorded links only
    mb = _toy_expert()
    assert mb.expected_reward().tolist() == [[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    # the earlier rule credits every known pair with T^(s, a, 2) > 0, (1, 0) included
    every = _toy_expert(reward_credit="every_pair")
    assert every.expected_reward().tolist() == [[1.0, 0.0], [1.0, 0.0], [0.0, 0.0]]
    # a second pair that delivers the reward is credited from then on
    mb.learn(1, 1, 1.0, 2)
    assert mb.expected_reward()[1].tolist() == [0.0, 1.0]


def test_after_the_goal_moves_the_old_goal_is_learned_again() -> None:
    mb = _toy_expert()
    mb.learn(2, 0, 0.0, 0)  # absorbing while it is the goal: not learned
    assert not mb.known_pair[2].any()
    mb.learn(0, 0, 0.0, 2)  # entered without reward: the goal has moved
    assert not mb.known_goal[2] and mb.expected_reward().sum() == 0.0
    mb.learn(2, 0, 0.0, 0)  # now an ordinary state: its transition enters the model
    assert mb.known_pair[2, 0] and mb.transition[2, 0, 0] == 1.0
    # the earlier rule keeps the old goal absorbing with value 0
    kept = _toy_expert(old_goal="absorbing")
    kept.learn(0, 0, 0.0, 2)
    kept.learn(2, 0, 0.0, 0)
    assert kept.known_goal[2] and kept.goal_value[2] == 0.0 and not kept.known_pair[2].any()
