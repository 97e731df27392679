"""Scaling benchmark: a whole reproduction on 1 worker (CPU seconds) and on K workers (wall).

Usage::

    python benchmarks/scale.py [--target massi2022] [--workers 2] [--quick] [--out DIR]

Runs ``neurorl reproduce TARGET`` twice, into two fresh directories: serially in this process
(reporting its CPU time, which excludes nothing since all work happens here) and with K local
worker processes (reporting wall time). The speed-up printed is serial wall / parallel wall,
measured side by side in the same invocation. It also checks that both runs produced identical
tables, which is the point of deriving every unit's seed from its identity.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from neurorl.analysis.report import write_report
from neurorl.runner.executors import ProcessExecutor, SerialExecutor
from neurorl.runner.reproduce import run_reproduction
from neurorl.runner.results import ResultsDir


def _timed(target: str, out: Path, quick: bool, factory) -> tuple[float, float]:
    wall0, cpu0 = time.perf_counter(), time.process_time()
    write_report(run_reproduction(target, out, quick=quick, seed=0, executor_factory=factory), out)
    return time.perf_counter() - wall0, time.process_time() - cpu0


def _same_tables(a: Path, b: Path) -> bool:
    for run_dir in sorted(p for p in a.iterdir() if (p / "config.json").exists()):
        for name in ResultsDir(run_dir).tables():
            left = ResultsDir(run_dir).table(name)
            right = ResultsDir(b / run_dir.name).table(name)
            if not left.equals(right):
                drop = [c for c in left.columns if "seconds" in c or c == "cost_time"]
                if not left.drop(columns=drop).equals(right.drop(columns=drop)):
                    return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", default="massi2022")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    root = args.out or Path(tempfile.mkdtemp(prefix="neurorl-scale-"))
    serial_dir, parallel_dir = root / "serial", root / f"workers{args.workers}"
    for d in (serial_dir, parallel_dir):
        shutil.rmtree(d, ignore_errors=True)
    serial_wall, serial_cpu = _timed(args.target, serial_dir, args.quick, SerialExecutor)
    parallel_wall, _ = _timed(
        args.target, parallel_dir, args.quick, lambda: ProcessExecutor(args.workers)
    )
    identical = _same_tables(serial_dir, parallel_dir)
    scale = "quick" if args.quick else "full"
    print(
        f"target {args.target} ({scale}): 1 worker {serial_cpu:.1f} CPU s "
        f"({serial_wall:.1f} wall s)"
    )
    print(f"target {args.target} ({scale}): {args.workers} workers {parallel_wall:.1f} wall s")
    print(f"speed-up 1 -> {args.workers} workers: {serial_wall / parallel_wall:.2f}x")
    print(f"identical tables: {identical}")


if __name__ == "__main__":
    main()
