r"""Readers for the robot data formats of Massi et al. (2022), each validating its input.

Every reader takes a path and returns a frozen container of numpy arrays; a problem in the file
raises :class:`RobotDataError` whose message starts with ``file:line:`` (compiler style) and
names the offending field. The formats (see ``docs/robot.md`` and ``shared/data/README.md``):

=================================  ===========================================================
reader                             file
=================================  ===========================================================
:func:`load_transition_counts`     ``s0,a,s1, count`` CSV (``Massi2022/transitions.txt``)
:func:`load_transition_table`      ``s0,a,s1, p`` CSV (``transitions_stochastic.txt`` etc.)
:func:`load_state_coords`          ``state,x,y`` CSV with header (``state_coords_derived.csv``)
:func:`load_realistic_world`       JSON counts (``combining_MB_MF_replay/realisticWorld``)
:func:`load_key_states`            ``keyStates.txt`` (``init``/``goal``/``new_goal``/``new_wall``)
:func:`load_goal_changes`          ``Goals.txt`` (JSON list of goal moves)
:func:`load_voronoi_centres`       ``voronoiCenters_exp.dat`` (``id x y 0``)
:func:`load_pose_log`              ``poseCell_log*.dat`` (``time x y theta cell n_cells``)
:func:`load_cell_radius`           ``param_exp0.txt`` (``cellradius: 0.35``)
=================================  ===========================================================

Occupancy maps (ROS YAML + PGM) are read by :mod:`neurorl.robot.maps`.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

N_DIRECTIONS = 8
"""The 8 allocentric directions of motion of both robot experiments."""

PROBABILITY_TOLERANCE = 1e-6
"""Tolerance on a probability row summing to 1 in the ``s0,a,s1, p`` tables."""


class RobotDataError(ValueError):
    """A robot data file is malformed; the message names the file, the line and the field."""

    def __init__(self, path: Path | str, line: int | None, message: str) -> None:
        self.path = Path(path)
        self.line = line
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        super().__init__(f"{where}: {message}")


# --------------------------------------------------------------------------------------------
# containers
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TransitionCounts:
    """Counts ``counts[s, a, s']`` of observed transitions, with what the reader noticed.

    Attributes:
        counts: ``(S, A, S)`` float array of non-negative counts.
        path: the file read.
        skipped_lines: 1-based numbers of lines skipped (the truncated last line of
            ``transitions.txt``).
        duplicates: ``(s, a, s')`` keys listed more than once (their counts were summed).
        n_records: number of count records read (a duplicated key counts twice).
    """

    counts: FloatArray
    path: Path
    skipped_lines: tuple[int, ...] = ()
    duplicates: tuple[tuple[int, int, int], ...] = ()
    n_records: int = 0

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return int(self.counts.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions A."""
        return int(self.counts.shape[1])

    @property
    def total(self) -> float:
        """Sum of all counts."""
        return float(self.counts.sum())

    @property
    def n_entries(self) -> int:
        """Number of distinct ``(s, a, s')`` with a positive count."""
        return int(np.count_nonzero(self.counts))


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
# helpers
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Entry:
    """One ``(s0, a, s1, count)`` record and where it was read (a line or a JSON location)."""

    line: int | None
    where: str
    s0: int
    a: int
    s1: int
    count: float


def _read_text(path: Path | str) -> tuple[Path, str]:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"robot data file {p} not found")
    try:
        return p, p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise RobotDataError(p, None, f"not a UTF-8 text file ({exc})") from exc


def _numbered_lines(text: str) -> Iterator[tuple[int, str]]:
    for number, raw in enumerate(text.splitlines(), start=1):
        yield number, raw.strip()


def _parse_int(path: Path, line: int, field: str, token: str) -> int:
    try:
        value = float(token)
    except ValueError:
        raise RobotDataError(path, line, f"{field} {token.strip()!r} is not a number") from None
    if not math.isfinite(value) or value != int(value):
        raise RobotDataError(path, line, f"{field} {token.strip()!r} is not an integer")
    return int(value)


def _parse_float(path: Path, line: int, field: str, token: str) -> float:
    try:
        value = float(token)
    except ValueError:
        raise RobotDataError(path, line, f"{field} {token.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise RobotDataError(path, line, f"{field} {token.strip()!r} is not finite")
    return value


def _check_index(path: Path, line: int, field: str, value: int, size: int | None) -> None:
    if value < 0:
        raise RobotDataError(path, line, f"{field} {value} is negative")
    if size is not None and value >= size:
        raise RobotDataError(path, line, f"{field} {value} out of range [0, {size})")


def _split_csv4(path: Path, line: int, text: str) -> tuple[int, int, int, str]:
    fields = text.split(",")
    if len(fields) != 4:
        raise RobotDataError(
            path, line, f"expected 4 comma-separated fields 's0,a,s1,value', got {len(fields)}"
        )
    s0 = _parse_int(path, line, "state s0", fields[0])
    a = _parse_int(path, line, "action a", fields[1])
    s1 = _parse_int(path, line, "state s1", fields[2])
    return s0, a, s1, fields[3]


# --------------------------------------------------------------------------------------------
# s0,a,s1, value CSV files (Massi2022)
# --------------------------------------------------------------------------------------------
def load_transition_counts(
    path: Path | str,
    *,
    n_states: int | None = None,
    n_actions: int = N_DIRECTIONS,
    short_lines: Literal["last", "skip", "error"] = "last",
    duplicates: Literal["error", "sum"] = "error",
    integer_counts: bool = True,
) -> TransitionCounts:
    """Read raw transition counts from a ``s0,a,s1, count`` CSV (no header).

    This is the format of ``Massi2022/transitions.txt`` (1,081 lines of counts of the simulated
    Turtlebot, states 0-44, total 6,836, then a truncated last line ``31``).

    Args:
        path: the CSV file.
        n_states: number of states S; ids must be below it. ``None``: one more than the
            largest id in the file.
        n_actions: number of actions A (8 directions).
        short_lines: what to do with a line of fewer than 4 fields. ``"last"`` (default) skips
            it only when it is the file's last non-empty line, which is the truncation of the
            shipped file, and raises elsewhere; ``"skip"`` skips every such line (what the
            reference reader does); ``"error"`` always raises.
        duplicates: a repeated ``(s0, a, s1)`` key raises (``"error"``) or is summed.
        integer_counts: require whole-number counts.

    Returns:
        The counts ``(S, A, S)`` and the skipped line numbers.

    Raises:
        RobotDataError: a bad line (field count, non-number, negative or fractional count,
            state or action out of range, duplicate key), naming file and line.
    """
    p, text = _read_text(path)
    lines = [(k, t) for k, t in _numbered_lines(text) if t and not t.startswith("#")]
    entries: list[_Entry] = []
    skipped: list[int] = []
    for index, (number, content) in enumerate(lines):
        if content.count(",") < 3:
            is_last = index == len(lines) - 1
            if short_lines == "skip" or (short_lines == "last" and is_last):
                skipped.append(number)
                continue
            raise RobotDataError(
                p, number, f"expected 4 comma-separated fields 's0,a,s1,count', got {content!r}"
            )
        s0, a, s1, token = _split_csv4(p, number, content)
        count = _parse_float(p, number, "count", token)
        if count < 0:
            raise RobotDataError(p, number, f"count {count:g} is negative")
        if integer_counts and count != int(count):
            raise RobotDataError(p, number, f"count {count:g} is not a whole number")
        _check_index(p, number, "action a", a, n_actions)
        _check_index(p, number, "state s0", s0, n_states)
        _check_index(p, number, "state s1", s1, n_states)
        entries.append(_Entry(number, "", s0, a, s1, count))
    if not entries:
        raise RobotDataError(p, None, "no transition counts found")
    size = n_states if n_states is not None else 1 + max(max(e.s0, e.s1) for e in entries)
    counts, repeated = _accumulate(p, entries, size, n_actions, duplicates)
    return TransitionCounts(counts, p, tuple(skipped), repeated, len(entries))


def _accumulate(
    path: Path,
    entries: list[_Entry],
    n_states: int,
    n_actions: int,
    duplicates: Literal["error", "sum"],
) -> tuple[FloatArray, tuple[tuple[int, int, int], ...]]:
    counts = np.zeros((n_states, n_actions, n_states))
    first_seen: dict[tuple[int, int, int], str] = {}
    repeated: list[tuple[int, int, int]] = []
    for entry in entries:
        key = (entry.s0, entry.a, entry.s1)
        if key in first_seen:
            if duplicates == "error":
                raise RobotDataError(
                    path,
                    entry.line,
                    f"{entry.where + ': ' if entry.where else ''}transition (s0={entry.s0}, a={entry.a}, s1={entry.s1}) "
                    f"already listed at {first_seen[key]}",
                )
            repeated.append(key)
        else:
            first_seen[key] = f"line {entry.line}" if entry.line is not None else entry.where
        counts[key] += entry.count
    return counts, tuple(repeated)


def load_transition_table(
    path: Path | str,
    *,
    n_states: int,
    n_actions: int = N_DIRECTIONS,
    tolerance: float = PROBABILITY_TOLERANCE,
) -> FloatArray:
    """Read a transition table ``s0,a,s1, p`` (``transitions_stochastic.txt`` and ``_deterministic``).

    Missing triples are 0. Each ``(s0, a)`` row must sum to 1 (within ``tolerance``) or be all
    zero (a pair with no data, e.g. (18, 2) and (35, 7) of the circular maze).

    Returns:
        ``(S, A, S)`` probabilities.

    Raises:
        RobotDataError: bad line, probability outside [0, 1], id out of range, duplicate key,
            or a row that does not sum to 1 (named with the line of its last entry).
    """
    p, text = _read_text(path)
    table = np.zeros((n_states, n_actions, n_states))
    seen = np.zeros_like(table, dtype=bool)
    row_line = np.zeros((n_states, n_actions), dtype=np.int64)
    for number, content in _numbered_lines(text):
        if not content or content.startswith("#"):
            continue
        s0, a, s1, token = _split_csv4(p, number, content)
        prob = _parse_float(p, number, "probability", token)
        if not 0.0 <= prob <= 1.0:
            raise RobotDataError(p, number, f"probability {prob:g} is not in [0, 1]")
        _check_index(p, number, "action a", a, n_actions)
        _check_index(p, number, "state s0", s0, n_states)
        _check_index(p, number, "state s1", s1, n_states)
        if seen[s0, a, s1]:
            raise RobotDataError(p, number, f"transition (s0={s0}, a={a}, s1={s1}) listed twice")
        seen[s0, a, s1] = True
        table[s0, a, s1] = prob
        row_line[s0, a] = number
    sums = table.sum(axis=-1)
    bad = np.argwhere((sums > 0) & (np.abs(sums - 1.0) > tolerance))
    if bad.size:
        s0, a = (int(v) for v in bad[0])
        raise RobotDataError(
            p,
            int(row_line[s0, a]),
            f"probabilities of (s0={s0}, a={a}) sum to {sums[s0, a]:.6g}, not 1 or 0",
        )
    return table


# --------------------------------------------------------------------------------------------
# coordinates of the cell centres
# --------------------------------------------------------------------------------------------
def load_state_coords(path: Path | str) -> FloatArray:
    """Read cell centres from a ``state,x,y`` CSV with that header (metres).

    Returns:
        ``(S, 2)`` coordinates, row ``s`` for state ``s``; ids must be ``0..S-1``, each once.
    """
    p, text = _read_text(path)
    rows: list[tuple[int, int, float, float]] = []
    header_seen = False
    for number, content in _numbered_lines(text):
        if not content or content.startswith("#"):
            continue
        fields = [f.strip() for f in content.split(",")]
        if not header_seen:
            if fields != ["state", "x", "y"]:
                raise RobotDataError(p, number, f"expected the header 'state,x,y', got {content!r}")
            header_seen = True
            continue
        if len(fields) != 3:
            raise RobotDataError(p, number, f"expected 3 fields 'state,x,y', got {len(fields)}")
        state = _parse_int(p, number, "state", fields[0])
        _check_index(p, number, "state", state, None)
        x = _parse_float(p, number, "x", fields[1])
        y = _parse_float(p, number, "y", fields[2])
        rows.append((number, state, x, y))
    return _centres_array(p, rows)


def load_voronoi_centres(path: Path | str) -> FloatArray:
    """Read cell centres from whitespace-separated lines ``id x y [z]`` (``voronoiCenters_exp.dat``).

    Returns:
        ``(S, 2)`` coordinates in metres, row ``s`` for cell ``s``.
    """
    p, text = _read_text(path)
    rows: list[tuple[int, int, float, float]] = []
    for number, content in _numbered_lines(text):
        if not content or content.startswith("#"):
            continue
        fields = content.split()
        if len(fields) not in (3, 4):
            raise RobotDataError(p, number, f"expected 'id x y [z]', got {len(fields)} fields")
        cell = _parse_int(p, number, "cell id", fields[0])
        _check_index(p, number, "cell id", cell, None)
        rows.append(
            (
                number,
                cell,
                _parse_float(p, number, "x", fields[1]),
                _parse_float(p, number, "y", fields[2]),
            )
        )
    return _centres_array(p, rows)


def _centres_array(path: Path, rows: list[tuple[int, int, float, float]]) -> FloatArray:
    if not rows:
        raise RobotDataError(path, None, "no cell centres found")
    n = len(rows)
    coords = np.full((n, 2), np.nan)
    line_of: dict[int, int] = {}
    for number, state, x, y in rows:
        if state >= n:
            raise RobotDataError(
                path, number, f"state {state} out of range: {n} centres need ids 0..{n - 1}"
            )
        if state in line_of:
            raise RobotDataError(
                path, number, f"state {state} already given at line {line_of[state]}"
            )
        line_of[state] = number
        coords[state] = (x, y)
    return coords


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
