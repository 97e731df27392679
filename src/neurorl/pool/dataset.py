"""The recording layout of the pool study (schema version 1) and its validating loader.

Real recordings (Unity/motion-capture logs) are converted to this layout and then load exactly
like the simulated ones. One Parquet file, one row per tracker sample (90 Hz), rows in recording
order (participant, trial, sample):

==========================  =======  ===============================================================
column                      type     meaning
==========================  =======  ===============================================================
``participant``             int32    participant id
``group``                   string   feedback group, ``"error"`` or ``"reward"`` (any label allowed)
``block``                   int32    1-based block (1-3 baseline, 4-9 rotation, 10 wash-out)
``trial``                   int32    1-based shot number within the participant (1..250)
``sample``                  int32    0-based sample index within the trial
``time``                    float64  seconds since the start of the trial's recording
``<var>_x|_y|_z``           float32  the 7 tracked 3-D variables below, metres (velocity m/s)
``success``                 bool     the target ball was pocketed (constant within a trial)
``rotation_deg``            float32  perturbation of the cue-ball trajectory in this trial
==========================  =======  ===============================================================

Tracked variables (report §3.2, spec §2), in Unity world coordinates: ``y`` is vertical (the
table surface is at about 0.82 m, ball centres at 0.85 m), the table plane is ``(x, z)``:
``cueballpos``, ``cueballvel``, ``targetballpos``, ``cornerpos`` (the target pocket),
``cueposfront`` (cue tip marker), ``cueposback`` (back marker), ``cuedir`` (front - back).

The file's Parquet schema metadata holds JSON under the key ``b"neurorl.pool"``:
``{"schema_version": 1, "sample_rate_hz": 90.0, "source": ..., ...}``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

SCHEMA_VERSION = 1
METADATA_KEY = b"neurorl.pool"
VARIABLES = (
    "cueballpos",
    "cueballvel",
    "targetballpos",
    "cornerpos",
    "cueposfront",
    "cueposback",
    "cuedir",
)
AXES = ("x", "y", "z")
TRACKED_COLUMNS = tuple(f"{v}_{a}" for v in VARIABLES for a in AXES)
KEY_COLUMNS = ("participant", "group", "block", "trial", "sample", "time")
LABEL_COLUMNS = ("success", "rotation_deg")
COLUMNS = KEY_COLUMNS + TRACKED_COLUMNS + LABEL_COLUMNS
MAX_ABS_COORDINATE = 10.0
"""Positions beyond 10 m of the origin are impossible in a lab."""
MAX_SPEED = 20.0
"""Ball speeds above 20 m/s are impossible in pool (a break shot is about 10 m/s)."""


class RecordingError(ValueError):
    """A recording file is unusable; the message lists every problem by trial."""


@dataclass(frozen=True, slots=True)
class Problem:
    """One validation finding."""

    participant: int | None
    """Participant id (``None`` for file-level problems)."""
    trial: int | None
    """Trial (``None`` for file-level problems)."""
    kind: str
    """missing-columns, non-monotonic-time, gap, nan-run, impossible-value, inconsistent-label."""
    detail: str
    """Human-readable explanation with samples and columns."""

    def __str__(self) -> str:
        where = (
            "file" if self.trial is None else f"participant {self.participant} trial {self.trial}"
        )
        return f"{where}: {self.kind}: {self.detail}"


@dataclass(frozen=True, slots=True)
class Recordings:
    """A loaded recording table and what validation found."""

    frame: pd.DataFrame
    """The samples (columns of :data:`COLUMNS`)."""
    sample_rate: float
    """Tracker rate in Hz."""
    metadata: dict[str, Any] = field(default_factory=dict)
    """The file's JSON metadata."""
    problems: tuple[Problem, ...] = ()
    """Validation findings (empty for a clean file)."""


def write_recordings(frame: pd.DataFrame, path: str | Path, metadata: dict[str, Any]) -> Path:
    """Write ``frame`` (the columns of :data:`COLUMNS`) as a schema-v1 Parquet file."""
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise RecordingError(f"{path}: cannot write, missing columns {missing}")
    meta = {"schema_version": SCHEMA_VERSION, **metadata}
    table = pa.Table.from_pandas(frame[list(COLUMNS)], preserve_index=False)
    schema_meta = dict(table.schema.metadata or {})
    schema_meta[METADATA_KEY] = json.dumps(meta).encode()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table.replace_schema_metadata(schema_meta), tmp)
    tmp.replace(path)
    return path


def load_recordings(
    path: str | Path, *, sample_rate: float | None = None, strict: bool = True
) -> Recordings:
    """Load and validate a recording file.

    Args:
        path: a schema-v1 Parquet file, or a directory holding ``recordings.parquet``.
        sample_rate: the tracker rate; default the file's metadata, else 90 Hz.
        strict: raise :class:`RecordingError` listing every problem; else return them.

    Raises:
        RecordingError: unreadable file, missing columns (always), or any problem when strict.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "recordings.parquet"
    if not path.exists():
        raise RecordingError(f"{path}: no such recording file")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise RecordingError(f"{path}: not a readable Parquet file ({exc})") from exc
    raw_meta = (table.schema.metadata or {}).get(METADATA_KEY)
    metadata: dict[str, Any] = json.loads(raw_meta) if raw_meta else {}
    version = metadata.get("schema_version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise RecordingError(
            f"{path}: schema_version {version} is not supported (expected {SCHEMA_VERSION})"
        )
    frame = table.to_pandas()
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise RecordingError(
            f"{path}: missing columns {missing} (the layout is documented in neurorl.pool.dataset)"
        )
    non_numeric = [
        c
        for c in COLUMNS
        if c != "group"
        and not pd.api.types.is_numeric_dtype(frame[c])
        and not pd.api.types.is_bool_dtype(frame[c])
    ]
    if non_numeric:
        raise RecordingError(f"{path}: columns {non_numeric} must be numeric")
    rate = float(sample_rate or metadata.get("sample_rate_hz", 90.0))
    problems = tuple(validate_frame(frame, rate))
    if problems and strict:
        shown = "\n  ".join(str(p) for p in problems[:50])
        more = f"\n  ... and {len(problems) - 50} more" if len(problems) > 50 else ""
        raise RecordingError(f"{path}: {len(problems)} problem(s):\n  {shown}{more}")
    return Recordings(frame, rate, metadata, problems)


def _trial_bounds(frame: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start index of each contiguous (participant, trial) run, and the run's keys."""
    part = frame["participant"].to_numpy()
    trial = frame["trial"].to_numpy()
    change = np.ones(len(frame), dtype=bool)
    change[1:] = (part[1:] != part[:-1]) | (trial[1:] != trial[:-1])
    starts = np.flatnonzero(change)
    return starts, part[starts], trial[starts]


def validate_frame(
    frame: pd.DataFrame, sample_rate: float, gap_factor: float = 1.5
) -> list[Problem]:
    """Every problem of a recording table, by trial (see :class:`Problem` for the kinds).

    The checks are vectorised over the whole table; only trials with a finding are visited.
    """
    if len(frame) == 0:
        return [Problem(None, None, "empty", "the file has no samples")]
    starts, parts, trials = _trial_bounds(frame)
    ends = np.append(starts[1:], len(frame))
    keys = list(zip(parts.tolist(), trials.tolist(), strict=True))
    problems: list[Problem] = []
    seen: set[tuple[int, int]] = set()
    for k, key in enumerate(keys):
        if key in seen:
            problems.append(
                Problem(
                    *key,
                    "inconsistent-label",
                    f"rows of this trial are not contiguous (another run starts at row {starts[k]})",
                )
            )
        seen.add(key)
    run = np.repeat(np.arange(len(starts)), ends - starts)
    first_row = starts[run]
    time = frame["time"].to_numpy(dtype=np.float64)
    values = frame[list(TRACKED_COLUMNS)].to_numpy()
    magnitude = np.abs(values)  # NaN compares False below
    suspicious = (
        ~np.isfinite(time)
        | np.isnan(values).any(axis=1)
        | (magnitude[:, :3] > MAX_ABS_COORDINATE).any(axis=1)
        | (magnitude[:, 3:6] > MAX_SPEED).any(axis=1)
        | (magnitude[:, 6:] > MAX_ABS_COORDINATE).any(axis=1)
    )
    step = np.diff(time, prepend=np.nan)
    inside = np.arange(len(frame)) != first_row
    suspicious |= inside & ((step <= 0) | (step > gap_factor / sample_rate))
    problems += _label_problems(frame, keys, starts, ends, run)
    for k in np.unique(run[suspicious]):
        lo, hi = starts[k], ends[k]
        problems += _time_problems(keys[k], time[lo:hi], sample_rate, gap_factor)
        problems += _value_problems(keys[k], values[lo:hi].astype(np.float64))
    return problems


def _label_problems(
    frame: pd.DataFrame,
    keys: list[tuple[int, int]],
    starts: np.ndarray,
    ends: np.ndarray,
    run: np.ndarray,
) -> list[Problem]:
    """Per-trial labels (group, block, success, rotation) must be constant within a trial."""
    out = []
    for name in ("group", "block", "success", "rotation_deg"):
        column = frame[name].to_numpy()
        changed = column != column[starts[run]]
        for k in np.unique(run[changed]):
            chunk = column[starts[k] : ends[k]]
            other = chunk[chunk != chunk[0]][0]
            participant, trial = keys[int(k)]
            out.append(
                Problem(
                    participant,
                    trial,
                    "inconsistent-label",
                    f"column {name!r} changes within the trial "
                    f"(from {_plain(chunk[0])!r} to {_plain(other)!r})",
                )
            )
    return out


def _plain(value: Any) -> Any:
    """A numpy scalar as a plain Python value (for messages)."""
    return value.item() if isinstance(value, np.generic) else value


def _time_problems(
    key: tuple[int, int], time: np.ndarray, rate: float, gap_factor: float
) -> list[Problem]:
    out = []
    if np.any(~np.isfinite(time)):
        out.append(
            Problem(
                *key, "nan-run", f"column 'time' has NaN at samples {_runs(~np.isfinite(time))}"
            )
        )
        return out
    step = np.diff(time)
    back = np.flatnonzero(step <= 0)
    if back.size:
        out.append(
            Problem(
                *key,
                "non-monotonic-time",
                f"time does not increase at samples {(back + 1).tolist()[:10]}",
            )
        )
    gaps = np.flatnonzero(step > gap_factor / rate)
    if gaps.size:
        worst = float(step[gaps].max())
        out.append(
            Problem(
                *key,
                "gap",
                f"{gaps.size} gap(s) longer than {gap_factor}/{rate:g} s after samples {gaps.tolist()[:10]} (longest {worst:.3f} s)",
            )
        )
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first sample, length) of each run of True."""
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b - a)) for a, b in zip(edges[::2], edges[1::2], strict=True)][:10]


def _value_problems(key: tuple[int, int], values: np.ndarray) -> list[Problem]:
    out = []
    nan = np.isnan(values)
    for col in np.flatnonzero(nan.any(axis=0)):
        out.append(
            Problem(
                *key,
                "nan-run",
                f"column {TRACKED_COLUMNS[col]!r}: NaN runs (first sample, length) {_runs(nan[:, col])}",
            )
        )
    finite = np.where(nan, 0.0, values)
    far = np.abs(finite) > MAX_ABS_COORDINATE
    velocity = slice(3, 6)
    far[:, velocity] = np.abs(finite[:, velocity]) > MAX_SPEED
    for col in np.flatnonzero(far.any(axis=0)):
        first = int(np.argmax(far[:, col]))
        out.append(
            Problem(
                *key,
                "impossible-value",
                f"column {TRACKED_COLUMNS[col]!r} = {values[first, col]:.4g} at sample {first} (limit {MAX_SPEED if 3 <= col < 6 else MAX_ABS_COORDINATE:g})",
            )
        )
    return out


def trial_arrays(
    recordings: Recordings, variables: Sequence[str] = VARIABLES
) -> list[tuple[dict[str, Any], np.ndarray]]:
    """Per trial: its labels and the tracked values ``(n_samples, 3 * len(variables))``."""
    columns = [f"{v}_{a}" for v in variables for a in AXES]
    frame = recordings.frame
    starts, _, _ = _trial_bounds(frame)
    ends = np.append(starts[1:], len(frame))
    values = frame[columns].to_numpy(dtype=np.float64)
    label_cols = {
        c: frame[c].to_numpy()
        for c in ("participant", "group", "block", "trial", "success", "rotation_deg")
    }
    out = []
    for lo, hi in zip(starts, ends, strict=True):
        labels = {
            c: col[lo].item() if hasattr(col[lo], "item") else col[lo]
            for c, col in label_cols.items()
        }
        out.append((labels, values[lo:hi]))
    return out
