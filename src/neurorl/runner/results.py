"""The results store: one directory per run, written atomically.

Layout of a results directory::

    DIR/
      config.json        the frozen experiment config (dataclasses.asdict), experiment name, seed
      manifest.json      package versions, git revision, seed, command line, start/end times
      ledger.jsonl       one line per finished work unit (written after its parts)
      failures.jsonl     units that raised: unit id, seed, config, traceback
      parts/TABLE/UNIT.parquet   each unit's rows of each table
      TABLE.parquet      the tidy table, all units concatenated in unit order
      figures/*.png      figures made from the saved tables only
      run.log            the run's log

Every file is written to a temporary name in the same directory and renamed into place, so an
interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import pandas as pd

TRACKED_PACKAGES = (
    "neurorl",
    "numpy",
    "scipy",
    "pandas",
    "pyarrow",
    "gymnasium",
    "matplotlib",
    "dask",
    "distributed",
    "torch",
)


@contextlib.contextmanager
def _atomic_path(path: Path) -> Iterator[Path]:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (temporary file + rename)."""
    with _atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with _atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON, atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def write_parquet(path: Path, table: pd.DataFrame) -> None:
    """Write a DataFrame as Parquet, atomically."""
    with _atomic_path(path) as tmp:
        table.to_parquet(tmp, index=False)


def append_jsonl(path: Path, record: Mapping[str, Any]) -> None:
    """Append one JSON line and fsync, so that a finished unit is never forgotten."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as fh:
        fh.write(json.dumps(record, sort_keys=True, default=_json_default) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Read a JSON-lines file; a torn last line (killed mid-write) is ignored."""
    if not path.exists():
        return []
    records = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def _json_default(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages that shape the numbers."""
    versions = {"python": platform.python_version()}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def git_revision(start: Path | None = None) -> str | None:
    """The git commit of the working tree the package runs from, when there is one."""
    where = start or Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=where,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def now_iso() -> str:
    """The current UTC time, ISO 8601."""
    return _dt.datetime.now(tz=_dt.UTC).isoformat(timespec="seconds")


class ResultsDir:
    """A run's results directory (see the module docstring for its layout)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)

    # paths
    @property
    def config_path(self) -> Path:
        """``config.json``."""
        return self.path / "config.json"

    @property
    def manifest_path(self) -> Path:
        """``manifest.json``."""
        return self.path / "manifest.json"

    @property
    def ledger_path(self) -> Path:
        """``ledger.jsonl``."""
        return self.path / "ledger.jsonl"

    @property
    def failures_path(self) -> Path:
        """``failures.jsonl``."""
        return self.path / "failures.jsonl"

    @property
    def figures_dir(self) -> Path:
        """``figures/`` (created on access)."""
        d = self.path / "figures"
        d.mkdir(parents=True, exist_ok=True)
        return d

    @property
    def log_path(self) -> Path:
        """``run.log``."""
        return self.path / "run.log"

    def part_path(self, table: str, unit_id: str) -> Path:
        """Where one unit's rows of ``table`` go."""
        return self.path / "parts" / table / f"{unit_id}.parquet"

    def table_path(self, table: str) -> Path:
        """Where the final ``table`` goes."""
        return self.path / f"{table}.parquet"

    # contents
    def config(self) -> dict[str, Any]:
        """The saved ``config.json``."""
        if not self.config_path.exists():
            raise FileNotFoundError(
                f"{self.path} is not a neurorl results directory (no config.json)"
            )
        loaded: dict[str, Any] = json.loads(self.config_path.read_text(encoding="utf-8"))
        return loaded

    def manifest(self) -> dict[str, Any]:
        """The saved ``manifest.json``."""
        loaded: dict[str, Any] = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        return loaded

    def table(self, name: str) -> pd.DataFrame:
        """Read a final table; the error lists the tables that exist."""
        path = self.table_path(name)
        if not path.exists():
            have = sorted(p.stem for p in self.path.glob("*.parquet"))
            raise FileNotFoundError(f"{self.path}: no table {name!r}; tables here: {have}")
        return pd.read_parquet(path)

    def tables(self) -> list[str]:
        """Names of the final tables."""
        return sorted(p.stem for p in self.path.glob("*.parquet"))

    def finished_units(self) -> set[str]:
        """Unit ids recorded in the ledger."""
        return {rec["unit"] for rec in read_jsonl(self.ledger_path)}

    def write_manifest(self, **fields: Any) -> None:
        """Create or update ``manifest.json`` with ``fields``."""
        manifest: dict[str, Any] = {}
        if self.manifest_path.exists():
            manifest = self.manifest()
        else:
            manifest = {
                "versions": package_versions(),
                "git_revision": git_revision(),
                "command": sys.argv,
                "platform": platform.platform(),
            }
        manifest.update(fields)
        write_json(self.manifest_path, manifest)
