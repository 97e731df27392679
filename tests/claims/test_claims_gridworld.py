"""``gridworld``: near-shortest paths after training, checked on hand-made ``episodes`` tables.

The lecture grid's shortest path is 8 steps, so "near-shortest" means a median of at most
1.5 * 8 = 12 steps over the last 10 episodes, and "far faster than at first" a smaller median
than over the first 10 episodes.
"""

import pandas as pd
import pytest
from claim_tables import claims_of

NAME = "gridworld"
N_EPISODES = 20
RUNS = [("q-learning", "softmax"), ("sarsa", "epsilon-greedy")]


def episodes(curves: dict) -> pd.DataFrame:
    """Two seeds per (algorithm, exploration), both with that pair's steps per episode."""
    rows = [
        {"algorithm": a, "exploration": e, "seed": seed, "episode": episode, "steps": steps,
         "return": 1.0, "reached_goal": True, "mean_abs_td": 0.0}
        for (a, e), curve in curves.items()
        for seed in (0, 1)
        for episode, steps in enumerate(curve)
    ]  # fmt: skip
    return pd.DataFrame(rows)


def curve(first: int, last: int) -> list[int]:
    """``first`` steps in each of the first 10 episodes, ``last`` in each of the last 10."""
    return [first] * 10 + [last] * 10


def run(tmp_path, curves):
    (claim,) = claims_of(tmp_path, NAME, {"episodes": episodes(curves)}, n_episodes=N_EPISODES)
    return claim


def test_learning_to_near_shortest_paths_holds(tmp_path):
    claim = run(tmp_path, {RUNS[0]: curve(60, 8), RUNS[1]: curve(40, 12)})
    assert claim.holds is True
    assert "(8 steps)" in claim.claim
    assert (
        claim.measured == "q-learning/softmax: 60 -> 8 steps; sarsa/epsilon-greedy: 40 -> 12 steps"
    )


def test_medians_not_means(tmp_path):
    # One bad episode at the end moves the mean (8.5 + ...) but not the median (8).
    late = [8] * 9 + [100]
    claim = run(tmp_path, {RUNS[0]: [60] * 10 + late, RUNS[1]: curve(40, 8)})
    assert claim.holds is True
    assert "q-learning/softmax: 60 -> 8 steps" in claim.measured


@pytest.mark.parametrize(
    ("second", "shown"),
    [
        (curve(40, 13), "40 -> 13 steps"),  # 13 > 12 steps: not near-shortest
        (curve(8, 8), "8 -> 8 steps"),  # shortest from the start: no learning
        (curve(10, 12), "10 -> 12 steps"),  # slower than at first
    ],
)
def test_one_learner_failing_fails_the_claim(tmp_path, second, shown):
    claim = run(tmp_path, {RUNS[0]: curve(60, 8), RUNS[1]: second})
    assert claim.holds is False
    assert f"sarsa/epsilon-greedy: {shown}" in claim.measured
