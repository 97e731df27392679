"""Readers of the real robot's files (``combining_MB_MF_replay``, Massi et al. 2022, section 4).

``realisticWorld`` (JSON transition counts), ``keyStates.txt``, ``Goals.txt``, the pose log
``poseCell_log*.dat`` and ``param_exp0.txt``. Errors are :class:`~neurorl.robot.formats.RobotDataError`
naming the file and line (or the JSON location). The cell centres ``voronoiCenters_exp.dat`` are
read by :func:`neurorl.robot.formats.load_voronoi_centres`.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from neurorl.robot.formats import (
    N_DIRECTIONS,
    FloatArray,
    IntArray,
    RobotDataError,
    TransitionCounts,
    _accumulate,
    _check_index,
    _Entry,
    _numbered_lines,
    _parse_float,
    _parse_int,
    _read_text,
)


@dataclass(frozen=True)
class KeyStates:
    """The task definition of ``keyStates.txt`` (Massi et al. 2022, section 4.1).

    Attributes:
        departures: states where the robot starts and returns after a reward (``init``).
        goal_state: the rewarded state (``goal``).
        goal_value: its reward.
        new_goals: ``(iteration, state, value)`` of each ``new_goal`` line (informative in the
            reference code, which does not parse it).
        new_walls: the raw fields of each ``new_wall`` line (informative, unused).
    """

    departures: tuple[int, ...]
    goal_state: int
    goal_value: float
    new_goals: tuple[tuple[int, int, float], ...] = ()
    new_walls: tuple[tuple[str, ...], ...] = ()


@dataclass(frozen=True)
class GoalChange:
    """From action ``iteration`` on (1-based, as in ``Goals.txt``), ``state`` gives ``value``."""

    iteration: int
    state: int
    value: float


@dataclass(frozen=True)
class PoseLog:
    """A robot pose log: one row per sample.

    Attributes:
        time: ``(T,)`` unix time in seconds.
        xy: ``(T, 2)`` position in metres (map frame).
        theta: ``(T,)`` heading in radians.
        cell: ``(T,)`` the state (cell) the robot's software assigned.
        n_cells: ``(T,)`` number of cells created so far (non-decreasing).
        path: the file read.
    """

    time: FloatArray
    xy: FloatArray
    theta: FloatArray
    cell: IntArray
    n_cells: IntArray
    path: Path

    def __len__(self) -> int:
        return int(self.time.shape[0])


# --------------------------------------------------------------------------------------------
# combining_MB_MF_replay: JSON counts, key states, goal changes, pose log, cell radius
# --------------------------------------------------------------------------------------------
def load_realistic_world(
    path: Path | str,
    *,
    n_states: int | None = None,
    n_actions: int = N_DIRECTIONS,
    duplicates: Literal["sum", "error"] = "sum",
) -> TransitionCounts:
    """Read the real robot's transition counts (``realisticWorld`` JSON).

    Format: ``{"timecount": ..., "actioncount": ..., "transitionActions": [{"state": s,
    "transitions": [{"action": a, "state": s1, "prob": COUNT}, ...]}, ...]}``. Despite its
    name ``prob`` is an integer count (793 entries, total 5,357 in the shipped file). The
    entry (32, 4 -> 14) is listed twice; by default duplicates are summed (effective count 10),
    which is what the reference sampler does in effect (Massi 2022 spec, section 4.1).

    Raises:
        RobotDataError: invalid JSON (with its line), a missing or mistyped field, a negative
            or fractional count, an id out of range; JSON locations are named like
            ``transitionActions[3].transitions[5]``.
    """
    p, text = _read_text(path)
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RobotDataError(p, exc.lineno, f"invalid JSON: {exc.msg}") from None
    if not isinstance(document, dict) or not isinstance(document.get("transitionActions"), list):
        raise RobotDataError(p, None, "expected an object with a 'transitionActions' list")
    entries: list[_Entry] = []
    for i, block in enumerate(document["transitionActions"]):
        where = f"transitionActions[{i}]"
        s0 = _json_int(p, block, "state", where)
        transitions = block.get("transitions") if isinstance(block, dict) else None
        if not isinstance(transitions, list):
            raise RobotDataError(p, None, f"{where}: 'transitions' must be a list")
        for j, item in enumerate(transitions):
            at = f"{where}.transitions[{j}] (state {s0})"
            a = _json_int(p, item, "action", at)
            s1 = _json_int(p, item, "state", at)
            count = _json_int(p, item, "prob", at)
            if count < 0:
                raise RobotDataError(p, None, f"{at}: count 'prob' = {count} is negative")
            if a >= n_actions:
                raise RobotDataError(p, None, f"{at}: action {a} out of range [0, {n_actions})")
            for value in (s0, s1):
                if n_states is not None and value >= n_states:
                    raise RobotDataError(
                        p, None, f"{at}: state {value} out of range [0, {n_states})"
                    )
            entries.append(_Entry(None, at, s0, a, s1, float(count)))
    if not entries:
        raise RobotDataError(p, None, "no transitions found")
    size = n_states if n_states is not None else 1 + max(max(e.s0, e.s1) for e in entries)
    counts, repeated = _accumulate(p, entries, size, n_actions, duplicates)
    return TransitionCounts(counts, p, (), repeated, len(entries))


def _json_int(path: Path, item: Any, field: str, where: str) -> int:
    if not isinstance(item, dict) or field not in item:
        raise RobotDataError(path, None, f"{where}: missing field {field!r}")
    value = item[field]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RobotDataError(path, None, f"{where}: {field!r} = {value!r} is not a number")
    if not math.isfinite(value) or value != int(value):
        raise RobotDataError(path, None, f"{where}: {field!r} = {value!r} is not an integer")
    if value < 0:
        raise RobotDataError(path, None, f"{where}: {field!r} = {value!r} is negative")
    return int(value)


def load_key_states(path: Path | str, *, n_states: int | None = None) -> KeyStates:
    """Read ``keyStates.txt``: ``init s ...`` (departures), ``goal s value``, informative lines.

    ``new_goal ITER STATE VALUE`` and ``new_wall ITER A-B C-D`` are parsed but, as in the
    reference code, not used by the task (the goal move comes from ``Goals.txt``).
    """
    p, text = _read_text(path)
    departures: tuple[int, ...] | None = None
    goal: tuple[int, float] | None = None
    new_goals: list[tuple[int, int, float]] = []
    new_walls: list[tuple[str, ...]] = []
    for number, content in _numbered_lines(text):
        if not content or content.startswith("#"):
            continue
        keyword, *fields = content.split()
        if keyword == "init":
            if not fields:
                raise RobotDataError(p, number, "'init' needs at least one departure state")
            departures = tuple(_state_field(p, number, f, n_states) for f in fields)
        elif keyword == "goal":
            if len(fields) != 2:
                raise RobotDataError(p, number, "expected 'goal STATE VALUE'")
            goal = (
                _state_field(p, number, fields[0], n_states),
                _parse_float(p, number, "goal value", fields[1]),
            )
        elif keyword == "new_goal":
            if len(fields) != 3:
                raise RobotDataError(p, number, "expected 'new_goal ITERATION STATE VALUE'")
            new_goals.append(
                (
                    _parse_int(p, number, "iteration", fields[0]),
                    _state_field(p, number, fields[1], n_states),
                    _parse_float(p, number, "goal value", fields[2]),
                )
            )
        elif keyword == "new_wall":
            new_walls.append(tuple(fields))
        else:
            raise RobotDataError(p, number, f"unknown keyword {keyword!r}")
    if departures is None:
        raise RobotDataError(p, None, "no 'init' line (departure states)")
    if goal is None:
        raise RobotDataError(p, None, "no 'goal' line")
    return KeyStates(departures, goal[0], goal[1], tuple(new_goals), tuple(new_walls))


def _state_field(path: Path, line: int, token: str, n_states: int | None) -> int:
    state = _parse_int(path, line, "state", token)
    _check_index(path, line, "state", state, n_states)
    return state


def load_goal_changes(path: Path | str, *, n_states: int | None = None) -> tuple[GoalChange, ...]:
    """Read ``Goals.txt``: ``[{"iter": 1601, "new_goal": {"state": 34, "value": 1}}, ...]``."""
    p, text = _read_text(path)
    try:
        document = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RobotDataError(p, exc.lineno, f"invalid JSON: {exc.msg}") from None
    if not isinstance(document, list):
        raise RobotDataError(p, None, "expected a JSON list of goal changes")
    changes: list[GoalChange] = []
    for i, item in enumerate(document):
        where = f"[{i}]"
        iteration = _json_int(p, item, "iter", where)
        goal = item.get("new_goal")
        state = _json_int(p, goal, "state", f"{where}.new_goal")
        if n_states is not None and state >= n_states:
            raise RobotDataError(p, None, f"{where}.new_goal: state {state} out of range")
        value = goal.get("value")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise RobotDataError(p, None, f"{where}.new_goal: 'value' must be a number")
        changes.append(GoalChange(iteration, state, float(value)))
    if any(b.iteration < a.iteration for a, b in itertools.pairwise(changes)):
        raise RobotDataError(p, None, "goal changes must be in increasing order of 'iter'")
    return tuple(changes)


def load_pose_log(path: Path | str) -> PoseLog:
    """Read a pose log of 6 columns ``unix_time x y theta cell_id n_cells_so_far``.

    Checks: 6 finite numbers per line, whole non-negative cell ids and cell counts, time and
    ``n_cells_so_far`` non-decreasing, every cell id below the final number of cells.
    """
    p, text = _read_text(path)
    numbers: list[int] = []
    values: list[list[float]] = []
    for number, content in _numbered_lines(text):
        if not content or content.startswith("#"):
            continue
        fields = content.split()
        if len(fields) != 6:
            raise RobotDataError(
                p, number, f"expected 6 fields 'time x y theta cell n_cells', got {len(fields)}"
            )
        names = ("time", "x", "y", "theta", "cell id", "n_cells")
        row = [_parse_float(p, number, name, f) for name, f in zip(names, fields, strict=True)]
        for name, value in (("cell id", row[4]), ("n_cells", row[5])):
            if value < 0 or value != int(value):
                raise RobotDataError(p, number, f"{name} {value:g} is not a whole number >= 0")
        numbers.append(number)
        values.append(row)
    if not values:
        raise RobotDataError(p, None, "empty pose log")
    data = np.asarray(values)
    for column, name in ((0, "time"), (5, "n_cells")):
        drops = np.flatnonzero(np.diff(data[:, column]) < 0)
        if drops.size:
            line = numbers[int(drops[0]) + 1]
            raise RobotDataError(p, line, f"{name} decreases (from the previous line)")
    n_final = int(data[-1, 5])
    beyond = np.flatnonzero(data[:, 4] >= max(n_final, 1))
    if beyond.size:
        line = numbers[int(beyond[0])]
        raise RobotDataError(p, line, f"cell id {int(data[beyond[0], 4])} >= {n_final} cells")
    return PoseLog(
        time=data[:, 0].copy(),
        xy=data[:, 1:3].copy(),
        theta=data[:, 3].copy(),
        cell=data[:, 4].astype(np.int64),
        n_cells=data[:, 5].astype(np.int64),
        path=p,
    )


def load_cell_radius(path: Path | str) -> float:
    """Read ``cellradius: R`` (metres) from a ``param_exp*.txt`` file."""
    p, text = _read_text(path)
    for number, content in _numbered_lines(text):
        key, _, value = content.partition(":")
        if key.strip() == "cellradius":
            radius = _parse_float(p, number, "cellradius", value)
            if radius <= 0:
                raise RobotDataError(p, number, f"cellradius {radius:g} must be positive")
            return radius
    raise RobotDataError(p, None, "no 'cellradius:' line")
