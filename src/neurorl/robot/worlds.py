r"""The two robot worlds of Massi et al. (2022) as :class:`neurorl.envs.TabularMDP`.

* :func:`circular_maze` (experiment 2, section 3): 36 states, 8 allocentric actions, counts of
  a simulated Turtlebot in Gazebo; ``world="stochastic"`` (counts normalised per pair) or
  ``"deterministic"`` (arg-max successor, the reference tie rule by default). Start 35, goal 22
  (trials 1-25) then 4 (trials 26-50): build one MDP per goal, ``circular_maze(world, goal=4)``;
  the goal is terminal and gives ``reward_value`` on entry. Forbidden pairs (18, 2), (35, 7).
* :func:`realistic_world` (experiment 3, section 4): 38 states from the real Turtlebot's counts
  (``realisticWorld``), a continuing task: entering the goal (18, then 34 from action 1601)
  gives its reward, and the next action from the goal, whatever it is, teleports the robot to
  a departure state (0 or 32) drawn uniformly. Build ``realistic_world(goal=34)`` for the
  second phase; only the goal's row differs.

Both return a :class:`RobotMDP`, a ``TabularMDP`` that also carries the ``counts`` it was
estimated from, the cell centres ``state_coords`` (metres, for figures) and the per-state
entropy of Eq. 5 (:attr:`RobotMDP.entropy`). Occupancy maps for figure backgrounds:
:func:`~neurorl.robot.maps.circular_maze_map`, :func:`~neurorl.robot.maps.realistic_world_map`.

Data are read at run time through ``neurorl.data.data_folder`` (``$NEURORL_DATA`` overrides), or
from ``data_dir`` when given (a folder laid out like the bundled ``Massi2022`` or
``combining_MB_MF_replay`` folders).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from neurorl.data import data_folder
from neurorl.envs import TabularMDP
from neurorl.robot import model
from neurorl.robot.formats import (
    FloatArray,
    load_state_coords,
    load_transition_counts,
    load_transition_table,
    load_voronoi_centres,
)
from neurorl.robot.real_arena import load_key_states, load_realistic_world

World = Literal["deterministic", "stochastic"]

CIRCULAR_N_STATES = 36
"""States kept by the circular-maze model (the robot found 45; ids >= 36 are dropped)."""
CIRCULAR_START = 35
"""Start state of every trial of experiment 2."""
CIRCULAR_GOALS = (22, 4)
"""Goal of trials 1-25, then of trials 26-50."""
CIRCULAR_SWITCH_TRIAL = 25
"""0-based trial index from which the second goal is rewarded."""
REALISTIC_N_STATES = 38
"""States of the real arena of experiment 3."""


class RobotMDP(TabularMDP):
    """A :class:`~neurorl.envs.TabularMDP` estimated from robot data.

    Extra attributes: ``counts`` ``(S, A, S)`` (the data; the transition of a teleporting goal
    row is not in them), ``state_coords`` ``(S, 2)`` metres or ``None``, ``world`` (a label such
    as ``"stochastic"``), ``goal`` (or ``None``).
    """

    def __init__(
        self,
        transition: ArrayLike,
        *,
        counts: ArrayLike,
        state_coords: ArrayLike | None = None,
        world: str = "",
        goal: int | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(transition, **kwargs)
        self.counts: FloatArray = np.asarray(counts, dtype=np.float64)
        self.state_coords: FloatArray | None = (
            None if state_coords is None else np.asarray(state_coords, dtype=np.float64)
        )
        self.world = world
        self.goal = goal

    @property
    def entropy(self) -> FloatArray:
        """Eq. 5 per state (bits), over the allowed actions.

        Computed on :attr:`transition`; for the data-only map of the real arena (Fig. 10B) use
        ``realistic_world(teleport=False)``, whose goal row is the data's, not the teleport.
        """
        return model.state_entropy(self.transition, self.allowed_actions)

    @property
    def forbidden_pairs(self) -> list[tuple[int, int]]:
        """``(s, a)`` pairs without data."""
        return model.forbidden_pairs(self.allowed_actions)


def mdp_from_counts(
    counts: ArrayLike,
    *,
    world: World = "stochastic",
    tie_rule: model.TieRule = "first",
    goal: int | None = None,
    start: int | ArrayLike = 0,
    reward_value: float = 1.0,
    state_coords: ArrayLike | None = None,
    no_data: Literal["error", "stay"] = "error",
    name: str = "robot-mdp",
) -> RobotMDP:
    """An MDP from anyone's ``(s, a, s')`` counts: the entry point for one's own robot data.

    Args:
        counts: ``(S, A, S)`` non-negative counts (e.g. from
            :func:`neurorl.robot.decomposition.counts_from_positions`).
        world: ``"stochastic"`` (normalised counts) or ``"deterministic"`` (arg-max).
        tie_rule: arg-max tie rule of the deterministic world (default: the lowest id).
        goal: a rewarded, terminal state, or ``None``.
        start: start state or ``(S,)`` start distribution.
        reward_value: reward for entering the goal.
        state_coords: ``(S, 2)`` cell centres for figures.
        no_data: a state without any counted action is an error (``"error"``) or gets a
            self-loop under every action (``"stay"``); pairs without data are forbidden.
        name: the environment's name.
    """
    if world not in ("deterministic", "stochastic"):
        raise ValueError(f"world must be 'deterministic' or 'stochastic', got {world!r}")
    c = np.asarray(counts, dtype=np.float64)
    transition = model.transition_from_counts(c)
    allowed = model.allowed_actions_from_counts(c)
    empty = np.flatnonzero(~allowed.any(axis=1))
    if empty.size and no_data == "error":
        raise ValueError(
            f"{name}: states {empty.tolist()} have no counted action; explore longer, drop "
            "them, or pass no_data='stay'"
        )
    if world == "deterministic":
        transition = model.deterministic_transition(transition, tie_rule=tie_rule)
    for s in empty:
        transition[s, :, s] = 1.0
        allowed[s] = True
    reward, terminal = _terminal_goal(goal, c.shape[0], reward_value)
    return RobotMDP(
        transition,
        counts=c,
        state_coords=state_coords,
        world=world,
        goal=goal,
        reward=reward,
        start_distribution=start,
        terminal_states=terminal,
        allowed_actions=allowed,
        name=name,
    )


def circular_maze_counts(data_dir: Path | str | None = None) -> FloatArray:
    """Counts ``(36, 8, 36)`` of the circular maze: ``transitions.txt`` cropped to 36 states."""
    raw = load_transition_counts(data_folder("Massi2022", data_dir) / "transitions.txt")
    return model.crop_counts(raw.counts, CIRCULAR_N_STATES)


def circular_maze_transition(
    world: World,
    *,
    tie_rule: model.TieRule = "second",
    source: Literal["counts", "tables"] = "counts",
    data_dir: Path | str | None = None,
) -> FloatArray:
    """``(36, 8, 36)`` transition of the circular maze.

    Args:
        world: ``"stochastic"`` (normalised counts) or ``"deterministic"`` (arg-max).
        tie_rule: deterministic world only; ``"second"`` is the reference rule (9 two-way ties).
        source: rebuild from the raw counts (default) or read the shipped 36-state tables
            ``transitions_stochastic.txt`` / ``transitions_deterministic.txt`` (the reference
            tie rule is baked into the latter).
        data_dir: folder holding the Massi2022 files.
    """
    if world not in ("deterministic", "stochastic"):
        raise ValueError(f"world must be 'deterministic' or 'stochastic', got {world!r}")
    folder = data_folder("Massi2022", data_dir)
    if source == "tables":
        return load_transition_table(
            folder / f"transitions_{world}.txt", n_states=CIRCULAR_N_STATES
        )
    if source != "counts":
        raise ValueError(f"source must be 'counts' or 'tables', got {source!r}")
    stochastic = model.transition_from_counts(circular_maze_counts(folder))
    if world == "stochastic":
        return stochastic
    return model.deterministic_transition(stochastic, tie_rule=tie_rule)


def circular_maze(
    world: World = "deterministic",
    *,
    goal: int | None = CIRCULAR_GOALS[0],
    start: int = CIRCULAR_START,
    reward_value: float = 1.0,
    tie_rule: model.TieRule = "second",
    source: Literal["counts", "tables"] = "counts",
    data_dir: Path | str | None = None,
) -> RobotMDP:
    """Experiment 2's circular maze (Massi et al. 2022, section 3; Fig. 2A).

    Args:
        world: ``"deterministic"`` or ``"stochastic"``.
        goal: the rewarded, terminal state (22 in trials 1-25, 4 afterwards); ``None`` for
            the bare dynamics (no reward, no terminal state).
        start: the start state (35).
        reward_value: reward for entering the goal.
        tie_rule: see :func:`circular_maze_transition`.
        source: see :func:`circular_maze_transition`.
        data_dir: folder holding the Massi2022 files (default: the data folder, bundled or ``$NEURORL_DATA``).

    Returns:
        A :class:`RobotMDP` with ``allowed_actions`` False on (18, 2) and (35, 7).
    """
    folder = data_folder("Massi2022", data_dir)
    counts = circular_maze_counts(folder)
    transition = circular_maze_transition(world, tie_rule=tie_rule, source=source, data_dir=folder)
    reward, terminal = _terminal_goal(goal, CIRCULAR_N_STATES, reward_value)
    return RobotMDP(
        transition,
        counts=counts,
        state_coords=load_state_coords(folder / "state_coords_derived.csv"),
        world=world,
        goal=goal,
        reward=reward,
        start_distribution=start,
        terminal_states=terminal,
        allowed_actions=model.allowed_actions_from_counts(counts),
        name=f"massi2022-circular-{world}",
    )


def realistic_world(
    *,
    goal: int | None = None,
    departures: Sequence[int] | None = None,
    reward_value: float | None = None,
    teleport: bool = True,
    first_state: int | None = None,
    data_dir: Path | str | None = None,
) -> RobotMDP:
    """Experiment 3's 38-state arena learned by the real Turtlebot (Massi et al. 2022, 4.1).

    Args:
        goal: the rewarded state; default from ``keyStates.txt`` (18). Use 34 for the phase
            after action 1600 (``Goals.txt``).
        departures: where the robot restarts after a reward; default from ``keyStates.txt``
            (0 and 32).
        reward_value: reward for entering the goal; default from ``keyStates.txt`` (1).
        teleport: replace the goal's row by a uniform jump to the departures for every action
            (the task's rule); ``False`` keeps the goal's data row.
        first_state: the first state; ``None`` draws it uniformly from the departures (paper;
            the reference code starts in 0).
        data_dir: folder laid out like ``combining_MB_MF_replay``.

    Returns:
        A continuing-task :class:`RobotMDP` (no terminal state), all 8 actions allowed.
    """
    folder = data_folder("combining_MB_MF_replay", data_dir)
    counts = load_realistic_world(folder / "realisticWorld").counts
    n_states = counts.shape[0]
    keys = load_key_states(folder / "keyStates.txt", n_states=n_states)
    goal = keys.goal_state if goal is None else goal
    starts = tuple(keys.departures if departures is None else departures)
    value = keys.goal_value if reward_value is None else reward_value
    _check_state(goal, n_states, "goal")
    for s in starts:
        _check_state(s, n_states, "departure state")
    transition = model.transition_from_counts(counts)
    allowed = model.allowed_actions_from_counts(counts)
    if teleport:
        transition[goal] = 0.0
        transition[goal][:, list(starts)] = 1.0 / len(starts)
        allowed[goal] = True
    start_distribution = np.zeros(n_states)
    if first_state is None:
        start_distribution[list(starts)] = 1.0 / len(starts)
    else:
        _check_state(first_state, n_states, "first state")
        start_distribution[first_state] = 1.0
    reward = np.zeros(n_states)
    reward[goal] = value
    return RobotMDP(
        transition,
        counts=counts,
        state_coords=load_voronoi_centres(folder / "mapDataPath" / "voronoiCenters_exp.dat"),
        world="realistic",
        goal=goal,
        reward=reward,
        start_distribution=start_distribution,
        allowed_actions=allowed,
        name="massi2022-realistic-world",
    )


def _terminal_goal(
    goal: int | None, n_states: int, reward_value: float
) -> tuple[FloatArray, tuple[int, ...]]:
    """``(reward, terminal states)`` of an episodic task whose goal (if any) ends it."""
    reward = np.zeros(n_states)
    if goal is None:
        return reward, ()
    _check_state(goal, n_states, "goal")
    reward[goal] = reward_value
    return reward, (goal,)


def _check_state(state: int, n_states: int, what: str) -> None:
    if not 0 <= int(state) < n_states:
        raise ValueError(f"{what} {state} out of range [0, {n_states})")
