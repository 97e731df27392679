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

import json
from pathlib import Path
from typing import Any

import pandas as pd

from neurorl.core.io import read_jsonl, update_manifest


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
        """Create or update ``manifest.json`` with ``fields`` (see :func:`~neurorl.core.io.update_manifest`)."""
        update_manifest(self.manifest_path, **fields)
