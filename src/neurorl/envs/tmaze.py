"""The multiple T-maze of Gupta et al. (2010), as simulated by Massi et al. (2022, section 2).

The maze is read from ``RLwithReplay/tmaze_mdp_derived.json`` (derived from the MATLAB code of
M. Khamassi's ``RLwithReplay`` repository, BSD-2-Clause; see that folder's SOURCE.md). The file
uses MATLAB's 1-based ids; this module stores 0-based ids and keeps the original ids as
``state_labels``.

Layout (1-based ids, grid column x, row y, ``s = 6 (x - 1) + y``, row 1 is the north edge):
the agent leaves the departure state 25 to the west (left loop, reward on 5 -S-> 6 in the first
phase) or to the east (right loop, reward on 53 -S-> 54 in the second phase), comes back along the
central arm 24 -N-> 23 -N-> 22 -N-> 21 and returns to 25 by 21 -E-> 27 -N-> 26 -N-> 25, or takes
the dead end 21 -W-> 15 -E-> 21. Only forward moves are allowed (the reference's
``constraint = 1``); a move into a wall leaves the agent in place.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from neurorl.data import data_path
from neurorl.envs.tabular import MDPValidationError, RewardSchedule, TabularMDP

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

ACTION_NAMES = ("N", "S", "E", "W")
"""Action ids 0..3 (the file's 1..4)."""

DEPARTURE_STATE = 24
"""State 25 of the paper (0-based 24): start, end of every trial, replay location (paper)."""

REFERENCE_REPLAY_STATE = 22
"""State 23 of the reference code (0-based 22): where ``main.m`` replays, once per lap."""

LEFT_REWARD = (4, 1, 5)
"""``(s, a, s')`` rewarded in the first phase: 5 -S-> 6 (1-based), the left arm."""

RIGHT_REWARD = (52, 1, 53)
"""``(s, a, s')`` rewarded in the second phase: 53 -S-> 54 (1-based), the right arm."""

LAP_LENGTHS = {"W": 18, "E": 20}
"""Steps of the shortest left and right laps (the right loop is two columns wider).

The spec says both laps have 18 steps; counting its own right-lap sequence gives 20."""

_REQUIRED_KEYS = (
    "nS",
    "nA",
    "accessible_states_stata",
    "transitions_s_a_next_prob",
    "possibleMoves_constraint1",
    "possibleMoves_constraint0",
    "grid_xy_stateToCoordinate",
    "departureState",
    "replayPosition_main_m",
)


@dataclass(frozen=True)
class TMazeData:
    """The multiple T-maze as arrays (0-based ids)."""

    transition: FloatArray
    """``T[s, a, s']``, shape ``(54, 4, 54)``, deterministic."""
    task_actions: BoolArray
    """Allowed forward moves (``possibleMoves_constraint1``), shape ``(54, 4)``."""
    free_actions: BoolArray
    """Moves that do not bump into a wall (``possibleMoves_constraint0``, pre-training)."""
    corridor: BoolArray
    """True for the 32 accessible cells."""
    coordinates: NDArray[np.int64]
    """Grid ``(x, y)`` of every cell, 1-based as in the file, shape ``(54, 2)``."""
    departure_state: int
    """0-based id of the departure state (24)."""
    replay_state: int
    """0-based id of the reference code's replay position (22)."""

    @property
    def n_states(self) -> int:
        """Number of grid cells (54)."""
        return int(self.transition.shape[0])

    @property
    def labels(self) -> list[str]:
        """The file's 1-based ids, for plots."""
        return [str(s + 1) for s in range(self.n_states)]


def load_tmaze(path: Path | str | None = None) -> TMazeData:
    """Read the T-maze JSON file and check its invariants.

    Args:
        path: the JSON file (default: ``RLwithReplay/tmaze_mdp_derived.json`` of the data folder).

    Raises:
        MDPValidationError: a key is missing, an id is out of range, a row does not sum to 1, a
            corridor leads into a wall, or the laps do not have 18 (left) and 20 (right) steps.
    """
    file = Path(path) if path is not None else data_path("RLwithReplay", "tmaze_mdp_derived.json")
    try:
        raw: dict[str, Any] = json.loads(file.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise MDPValidationError(f"{file}: not valid JSON (line {exc.lineno}): {exc.msg}") from exc
    missing = [k for k in _REQUIRED_KEYS if k not in raw]
    if missing:
        raise MDPValidationError(f"{file}: missing key(s) {missing}")
    n_states, n_actions = int(raw["nS"]), int(raw["nA"])
    transition = _transition_tensor(raw["transitions_s_a_next_prob"], n_states, n_actions, file)
    data = TMazeData(
        transition=transition,
        task_actions=_moves(raw["possibleMoves_constraint1"], n_states, n_actions, file, "1"),
        free_actions=_moves(raw["possibleMoves_constraint0"], n_states, n_actions, file, "0"),
        corridor=_corridor(raw["accessible_states_stata"], n_states, file),
        coordinates=np.asarray(raw["grid_xy_stateToCoordinate"], dtype=np.int64),
        departure_state=_state_id(raw["departureState"], n_states, file, "departureState"),
        replay_state=_state_id(raw["replayPosition_main_m"], n_states, file, "replay position"),
    )
    validate_tmaze(data, file)
    return data


def _state_id(value: Any, n_states: int, file: Path, what: str) -> int:
    s = int(value)
    if not 1 <= s <= n_states:
        raise MDPValidationError(f"{file}: {what} {s} is not a state id in 1..{n_states}")
    return s - 1


def _transition_tensor(rows: Any, n_states: int, n_actions: int, file: Path) -> FloatArray:
    transition = np.zeros((n_states, n_actions, n_states))
    for i, row in enumerate(rows):
        if len(row) != 4:
            raise MDPValidationError(f"{file}: transition row {i} {row} is not [s, a, s', p]")
        s, a, s_next, p = int(row[0]), int(row[1]), int(row[2]), float(row[3])
        if not (1 <= s <= n_states and 1 <= s_next <= n_states and 1 <= a <= n_actions):
            raise MDPValidationError(f"{file}: transition row {i} {row} has an id out of range")
        if not 0.0 <= p <= 1.0:
            raise MDPValidationError(f"{file}: transition row {i} {row}: p is not in [0, 1]")
        transition[s - 1, a - 1, s_next - 1] += p
    sums = transition.sum(axis=-1)
    bad = np.argwhere(np.abs(sums - 1.0) > 1e-9)
    if bad.size:
        s, a = bad[0]
        raise MDPValidationError(
            f"{file}: probabilities of state {s + 1}, action {ACTION_NAMES[a]} sum to "
            f"{sums[s, a]:.6g}, not 1"
        )
    return transition


def _moves(entries: Any, n_states: int, n_actions: int, file: Path, which: str) -> BoolArray:
    if len(entries) != n_states:
        raise MDPValidationError(
            f"{file}: possibleMoves_constraint{which} has {len(entries)} entries, need {n_states}"
        )
    allowed = np.zeros((n_states, n_actions), dtype=bool)
    for s, entry in enumerate(entries):
        actions = entry if isinstance(entry, list) else [entry]
        for a in actions:
            if not 1 <= int(a) <= n_actions:
                raise MDPValidationError(
                    f"{file}: possibleMoves_constraint{which}, state {s + 1}: action {a} "
                    f"is not in 1..{n_actions}"
                )
            allowed[s, int(a) - 1] = True
    return allowed


def _corridor(states: Any, n_states: int, file: Path) -> BoolArray:
    corridor = np.zeros(n_states, dtype=bool)
    for s in states:
        corridor[_state_id(s, n_states, file, "accessible state")] = True
    return corridor


def follow_forward(data: TMazeData, start: int, first_action: int) -> list[int]:
    """States of one lap from ``start`` taking ``first_action`` first, then the only forward move.

    At the junction 21 (1-based) the lap goes east, skipping the dead end; the lap ends on the
    first return to ``start``.
    """
    path = [start]
    s = int(np.argmax(data.transition[start, first_action]))
    while s != start:
        path.append(s)
        if len(path) > data.n_states:
            raise MDPValidationError(f"the forward path from {start + 1} never returns")
        actions = np.flatnonzero(data.task_actions[s])
        action = actions[0] if len(actions) == 1 else ACTION_NAMES.index("E")
        s = int(np.argmax(data.transition[s, action]))
    return path


def validate_tmaze(data: TMazeData, source: Path | str = "T-maze") -> None:
    """Check the invariants of spec section 2.1 (walls, junctions, lap lengths)."""
    corridors = np.flatnonzero(data.corridor)
    for s in corridors:
        for a in range(data.transition.shape[1]):
            s_next = int(np.argmax(data.transition[s, a]))
            if not data.corridor[s_next]:
                raise MDPValidationError(
                    f"{source}: state {s + 1}, action {ACTION_NAMES[a]} enters wall {s_next + 1}"
                )
    junctions = [int(s) + 1 for s in corridors if data.task_actions[s].sum() > 1]
    if junctions != [21, 25]:
        raise MDPValidationError(f"{source}: junctions are {junctions}, expected [21, 25]")
    for name, expected in LAP_LENGTHS.items():
        lap = follow_forward(data, data.departure_state, ACTION_NAMES.index(name))
        if len(lap) != expected:
            raise MDPValidationError(
                f"{source}: the lap starting {name} has {len(lap)} steps, expected {expected}"
            )


def tmaze_rewards(n_states: int = 54, n_actions: int = 4) -> tuple[FloatArray, FloatArray]:
    """The reward tensors ``(S, A, S)`` of the two phases: left arm, then right arm."""
    left = np.zeros((n_states, n_actions, n_states))
    right = np.zeros((n_states, n_actions, n_states))
    left[LEFT_REWARD] = 1.0
    right[RIGHT_REWARD] = 1.0
    return left, right


def multiple_tmaze(
    switch_trial: int = 100, data: TMazeData | None = None, path: Path | str | None = None
) -> TabularMDP:
    """The multiple T-maze as a continuing :class:`TabularMDP` (Massi et al. 2022, section 2.1).

    ## Description
    54 grid cells, 32 of them corridors. The reward (1) is given on the transition 5 -S-> 6
    (left arm, 1-based ids) until ``switch_trial``, then on 53 -S-> 54 (right arm).

    ## Action Space
    4 actions N, S, E, W; only the forward move (two at the junctions 21 and 25) is allowed.

    ## Starting State
    The departure state 25 (0-based 24).

    ## Episode End
    None: the task is continuing; a *trial* ends whenever the agent enters 25 again, which the
    trial loop of :mod:`neurorl.experiments.massi2022_common` detects. An episode of the
    environment counts as one trial for the reward schedule.

    ## Arguments
    ``switch_trial``: first trial (0-based) rewarded on the right; ``data``/``path``: the maze.
    """
    maze = data if data is not None else load_tmaze(path)
    left, right = tmaze_rewards(maze.n_states, maze.transition.shape[1])
    return TabularMDP(
        transition=maze.transition,
        start_distribution=maze.departure_state,
        allowed_actions=maze.task_actions,
        reward_schedule=RewardSchedule(((0, left), (switch_trial, right)), unit="episode"),
        state_labels=maze.labels,
        name="multiple-tmaze",
    )
