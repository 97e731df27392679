"""Diagnostic environments with a known optimum, shipped for smoke tests."""

from __future__ import annotations

import numpy as np

from neurorl.envs.gridworld import CORRIDOR, OPEN_3X3, gridworld
from neurorl.envs.tabular import TabularMDP


def corridor(length: int = 6) -> TabularMDP:
    """A 1-D corridor ``S....G``: the optimum is ``length - 1`` steps east, return 1."""
    text = CORRIDOR if length == 6 else "S" + "." * (length - 2) + "G"
    return gridworld(text, name=f"corridor-{length}")


def open_maze_3x3() -> TabularMDP:
    """A 3x3 open maze from corner to corner: the optimum is 4 steps."""
    return gridworld(OPEN_3X3, name="open-3x3")


def two_armed_bandit(p_left: float = 0.2, p_right: float = 0.8) -> TabularMDP:
    """One decision, two arms paying 1 with probabilities ``p_left`` and ``p_right``.

    States: 0 decision, 1 rewarded outcome, 2 unrewarded outcome (both terminal).
    """
    transition = np.zeros((3, 2, 3))
    transition[0, 0] = [0.0, p_left, 1.0 - p_left]
    transition[0, 1] = [0.0, p_right, 1.0 - p_right]
    transition[1, :, 1] = 1.0
    transition[2, :, 2] = 1.0
    return TabularMDP(
        transition,
        reward=np.array([0.0, 1.0, 0.0]),
        start_distribution=0,
        terminal_states=[1, 2],
        name="two-armed-bandit",
    )


def chain(n_states: int = 5, reward: float = 1.0) -> TabularMDP:
    """A deterministic chain ``0 -> 1 -> ... -> n-1`` with one action, rewarded on the last step.

    State ``n-1`` is terminal. ``V(k) = gamma^(n-2-k) * reward``: the analytic solution used in the
    tests and in the TD(0) worked example of lecture 000.
    """
    transition = np.zeros((n_states, 1, n_states))
    for s in range(n_states - 1):
        transition[s, 0, s + 1] = 1.0
    transition[n_states - 1, 0, n_states - 1] = 1.0
    r = np.zeros(n_states)
    r[n_states - 1] = reward
    return TabularMDP(
        transition,
        reward=r,
        start_distribution=0,
        terminal_states=[n_states - 1],
        name=f"chain-{n_states}",
    )
