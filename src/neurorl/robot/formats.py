r"""Readers for the robot data formats of Massi et al. (2022), each validating its input.

Every reader takes a path and returns a frozen container of numpy arrays; a problem in the file
raises :class:`RobotDataError` whose message starts with ``file:line:`` (compiler style) and
names the offending field. The formats (see ``docs/robot.md`` and ``neurorl/data/README.md``):

* :func:`load_transition_counts`: ``s0,a,s1, count`` CSV (``Massi2022/transitions.txt``);
* :func:`load_transition_table`: ``s0,a,s1, p`` CSV (``transitions_stochastic.txt``, ...);
* :func:`load_state_coords`: ``state,x,y`` CSV with header (``state_coords_derived.csv``);
* :func:`load_voronoi_centres`: ``id x y 0`` lines (``voronoiCenters_exp.dat``).

The real robot's files (``realisticWorld``, ``keyStates.txt``, ``Goals.txt``, the pose log,
``param_exp0.txt``) are read by :mod:`neurorl.robot.real_arena`; occupancy maps (ROS YAML +
PGM) by :mod:`neurorl.robot.maps`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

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
    require_exits: bool = True,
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
        require_exits: require every state that the file leads to (or, with ``n_states``,
            every state) to have at least one outgoing count. A file cut short (at a line
            boundary, or mid-line where the partial last line is skipped) leaves the states of
            its missing lines without exits; the shipped file has exits for all 45 states.

    Returns:
        The counts ``(S, A, S)`` and the skipped line numbers.

    Raises:
        RobotDataError: a bad line (field count, non-number, negative or fractional count,
            state or action out of range, duplicate key), naming file and line; or states
            without exits, naming the file's last line (where a truncated file was cut).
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
    if require_exits:
        _check_exits(p, counts, entries, lines, skipped, every_state=n_states is not None)
    return TransitionCounts(counts, p, tuple(skipped), repeated, len(entries))


def _check_exits(
    path: Path,
    counts: FloatArray,
    entries: list[_Entry],
    lines: list[tuple[int, str]],
    skipped: list[int],
    *,
    every_state: bool,
) -> None:
    exits = counts.sum(axis=(1, 2))
    entered = counts.sum(axis=(0, 1))
    stuck = [s for s in range(len(exits)) if exits[s] == 0 and (every_state or entered[s] > 0)]
    if not stuck:
        return
    last_number, last_content = lines[-1]
    shown = ", ".join(str(s) for s in stuck[:8]) + (", ..." if len(stuck) > 8 else "")
    first_entry = next((e.line for e in entries if e.s1 == stuck[0]), None)
    reached = f" (state {stuck[0]} is reached at line {first_entry})" if first_entry else ""
    cut = (
        f"it ends with the partial line {last_content!r}"
        if skipped and skipped[-1] == last_number
        else "it ends here"
    )
    raise RobotDataError(
        path,
        last_number,
        f"{len(stuck)} state(s) have no outgoing count: {shown}{reached}; {cut}: "
        "the file looks truncated (load with require_exits=False to accept states without exits)",
    )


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
