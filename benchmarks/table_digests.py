"""Digest of every table of every registered experiment, run with ``--quick`` at seed 0.

A behaviour-preserving change (a refactoring, a speed-up) must leave these digests unchanged:
``--write FILE`` records them, ``--check FILE`` recomputes them and lists every table whose
digest moved or that is no longer written (exit 1); tables that the recorded file does not know
(new outputs) are listed but change no recorded result. The digest of a table is the SHA-256 of its column names, dtypes and
``pandas.util.hash_pandas_object`` row hashes, so it does not depend on the Parquet writer.
Wall-clock columns (``*seconds*``, ``*time_s*``) are machine dependent and left out of the digest.

Usage::

    python benchmarks/table_digests.py --write benchmarks/table_digests.json
    python benchmarks/table_digests.py --check benchmarks/table_digests.json [--only NAME ...]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pandas as pd

from neurorl.runner.executors import SerialExecutor
from neurorl.runner.registry import discover
from neurorl.runner.run import run_experiment

CLOCK_MARKERS = ("seconds", "time_s", "wall")
"""Substrings of column names that hold wall-clock measurements (not digested)."""


def table_digest(table: pd.DataFrame) -> str:
    """SHA-256 of a table's columns, dtypes and row hashes (clock columns dropped)."""
    kept = [c for c in table.columns if not any(m in str(c) for m in CLOCK_MARKERS)]
    table = table[kept]
    digest = hashlib.sha256()
    digest.update(json.dumps([[str(c), str(table[c].dtype)] for c in kept]).encode())
    digest.update(pd.util.hash_pandas_object(table, index=True).to_numpy().tobytes())
    return digest.hexdigest()


def experiment_digests(name: str, workdir: Path) -> tuple[dict[str, str], float]:
    """Run one experiment with ``--quick`` at seed 0 (no figures); digest each table."""
    experiment = discover()[name]
    config = experiment.default_config()
    if experiment.quick is not None:
        config = experiment.quick(config)
    started = time.perf_counter()
    results = run_experiment(
        experiment,
        config,
        workdir / name,
        seed=0,
        executor=SerialExecutor(),
        progress=False,
        make_figures=False,
    )
    took = time.perf_counter() - started
    return {t: table_digest(results.table(t)) for t in results.tables()}, took


def main() -> None:
    """Compute the digests; write or check them."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="write the digests to this JSON file")
    group.add_argument("--check", type=Path, help="compare with the digests in this JSON file")
    parser.add_argument("--only", nargs="*", help="experiments to run (default: all)")
    args = parser.parse_args()
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass
    names = args.only or sorted(discover())
    digests: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            digests[name], took = experiment_digests(name, Path(tmp))
            print(f"{name}: {len(digests[name])} tables in {took:.1f} s", flush=True)
    if args.write:
        args.write.write_text(json.dumps(digests, indent=2, sort_keys=True) + "\n")
        print(f"wrote {args.write}")
        return
    expected = json.loads(args.check.read_text())
    moved = [
        f"{name}/{table}: {expected[name][table]} -> {digest}"
        for name, tables in digests.items()
        for table, digest in tables.items()
        if table in expected.get(name, {}) and expected[name][table] != digest
    ]
    moved += [
        f"{name}/{table}: table no longer written"
        for name in names
        for table in expected.get(name, {})
        if table not in digests.get(name, {})
    ]
    added = [
        f"{name}/{table}"
        for name, tables in digests.items()
        for table in tables
        if table not in expected.get(name, {})
    ]
    if added:  # a new table changes no existing result; it is listed, not counted as a change
        print("tables not in the recorded digests (new): " + ", ".join(added))
    if moved:
        print("digests moved:\n  " + "\n  ".join(moved))
        sys.exit(1)
    kept = sum(len(t) for t in digests.values()) - len(added)
    print(f"all {kept} recorded table digests unchanged")


if __name__ == "__main__":
    main()
