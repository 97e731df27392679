"""Gridworlds built from ASCII maps.

Map characters: ``#`` wall (never entered), ``.`` free cell, ``S`` start (several allowed:
uniform start distribution), ``G`` goal (terminal; entering it gives ``goal_reward``), ``X`` pit
(terminal, ``pit_reward``). Actions are N, S, E, W (0..3), as in the lectures' Q-tables.
Moving into a wall or off the grid leaves the agent in place. With ``slip > 0`` the intended move
happens with probability ``1 - slip`` and each perpendicular move with ``slip / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from neurorl.envs.tabular import MDPValidationError, TabularMDP

ACTION_NAMES = ("N", "S", "E", "W")
_MOVES = {0: (-1, 0), 1: (1, 0), 2: (0, 1), 3: (0, -1)}
_PERPENDICULAR = {0: (2, 3), 1: (2, 3), 2: (0, 1), 3: (0, 1)}

# The navigation task of lecture 000 (an agent learning to reach a reward in a small arena with a
# few obstacles); the lecture shows no exact layout, so this one is ours.
LECTURE_GRID = """
#######
#S....#
#.##..#
#..#..#
#.....#
#.#..G#
#######
"""

# A 1-D corridor with a known optimum of 5 steps (diagnostic environment, STYLE.md tier 4).
CORRIDOR = "S....G"

OPEN_3X3 = """
S..
...
..G
"""


@dataclass(frozen=True)
class GridLayout:
    """A parsed ASCII map: cell coordinates of every state and the special cells."""

    rows: int
    cols: int
    coords: NDArray[np.intp]  # (S, 2) row, col of each state
    starts: tuple[int, ...]
    goals: tuple[int, ...]
    pits: tuple[int, ...]

    def state_of(self, row: int, col: int) -> int:
        """The state index of cell ``(row, col)``; raises if it is a wall."""
        hits = np.flatnonzero((self.coords[:, 0] == row) & (self.coords[:, 1] == col))
        if hits.size == 0:
            raise KeyError(f"cell ({row}, {col}) is a wall or outside the map")
        return int(hits[0])


def parse_ascii_map(text: str) -> GridLayout:
    """Parse a map; raises :class:`MDPValidationError` naming the bad line and column."""
    lines = [line.rstrip() for line in text.strip("\n").splitlines()]
    lines = [line for line in lines if line]
    if not lines:
        raise MDPValidationError("empty gridworld map")
    cols = max(len(line) for line in lines)
    coords: list[tuple[int, int]] = []
    starts: list[int] = []
    goals: list[int] = []
    pits: list[int] = []
    for r, line in enumerate(lines):
        for c, ch in enumerate(line.ljust(cols, "#")):
            if ch == "#":
                continue
            if ch not in ".SGX":
                raise MDPValidationError(
                    f"gridworld map line {r + 1}, column {c + 1}: unknown character {ch!r} "
                    "(use # . S G X)"
                )
            index = len(coords)
            coords.append((r, c))
            if ch == "S":
                starts.append(index)
            elif ch == "G":
                goals.append(index)
            elif ch == "X":
                pits.append(index)
    if not starts:
        raise MDPValidationError("gridworld map has no start cell 'S'")
    return GridLayout(
        len(lines), cols, np.array(coords, dtype=np.intp), tuple(starts), tuple(goals), tuple(pits)
    )


def gridworld(
    text: str = LECTURE_GRID,
    *,
    slip: float = 0.0,
    goal_reward: float = 1.0,
    pit_reward: float = -1.0,
    step_reward: float = 0.0,
    name: str = "gridworld",
) -> TabularMDP:
    """Build a :class:`TabularMDP` from an ASCII map (see the module docstring)."""
    if not 0.0 <= slip < 1.0:
        raise MDPValidationError(f"slip must lie in [0, 1), got {slip}")
    layout = parse_ascii_map(text)
    n = len(layout.coords)
    index = {(int(r), int(c)): s for s, (r, c) in enumerate(layout.coords)}
    transition = np.zeros((n, 4, n))
    for s, (r, c) in enumerate(layout.coords):
        for a in range(4):
            outcomes = [(a, 1.0 - slip)] + [(p, slip / 2) for p in _PERPENDICULAR[a]]
            for move, prob in outcomes:
                if prob == 0.0:
                    continue
                dr, dc = _MOVES[move]
                target = index.get((int(r) + dr, int(c) + dc), s)
                transition[s, a, target] += prob
    enter_reward = np.full(n, step_reward)
    enter_reward[list(layout.goals)] = goal_reward
    enter_reward[list(layout.pits)] = pit_reward
    start = np.zeros(n)
    start[list(layout.starts)] = 1.0 / len(layout.starts)
    labels = [f"({r},{c})" for r, c in layout.coords]
    return TabularMDP(
        transition,
        reward=enter_reward,
        start_distribution=start,
        terminal_states=list(layout.goals) + list(layout.pits),
        state_labels=labels,
        name=name,
    )


def shortest_path_length(env: TabularMDP) -> int:
    """Fewest steps from the (first) start to any terminal state, by breadth-first search.

    Only transitions with positive probability count. Raises if no terminal state is reachable.
    """
    start = int(np.flatnonzero(env.start_distribution)[0])
    reachable = env.transition.max(axis=1) > 0  # (S, S') some action reaches s'
    frontier, seen, depth = {start}, {start}, 0
    while frontier:
        if any(env.terminal[s] for s in frontier):
            return depth
        nxt = {int(s2) for s in frontier for s2 in np.flatnonzero(reachable[s])} - seen
        seen |= nxt
        frontier, depth = nxt, depth + 1
    raise ValueError(f"{env.name}: no terminal state is reachable from state {start}")
