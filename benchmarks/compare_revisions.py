r"""Benchmark: the same benchmark script on two source trees, interleaved, in one run.

A refactoring must leave the paper-scale benchmarks no slower. This machine is shared and noisy,
so the two revisions are timed side by side: ``A B A B ...`` (after one unmeasured warm-up each,
which compiles or loads numba's cache), and the report gives each one's median CPU seconds, as
the benchmark script itself prints them, and the ratio after / before.

Usage::

    git worktree add /tmp/before <REV>
    PYTHONPATH=src python benchmarks/compare_revisions.py --before /tmp/before --after . \\
        --repeat 3 massi2022_tmaze.py --individuals 20

Each tree runs its own copy of ``benchmarks/<script>`` with ``PYTHONPATH=<tree>/src``. The CPU
figure is the first number matched by ``--pattern`` in the script's output (default: the
``simulation: X s CPU`` line of the Massi benchmarks; ``--pattern 'CPU ([0-9.]+) s'`` for
``massi2022_hybrid.py``).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path


def run_once(tree: Path, script: str, script_args: list[str], pattern: re.Pattern[str]) -> float:
    """Run ``script`` of ``tree`` once; return the CPU seconds it reports."""
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), PYTHONHASHSEED="0")
    env.setdefault("NUMBA_NUM_THREADS", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    result = subprocess.run(
        [sys.executable, str(tree / "benchmarks" / script), *script_args],
        env=env,
        cwd=tree,
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode != 0:
        raise SystemExit(f"{tree}: {script} failed ({result.returncode}):\n{result.stderr[-2000:]}")
    match = pattern.search(result.stdout)
    if match is None:
        raise SystemExit(f"{tree}: no CPU figure matching {pattern.pattern!r} in:\n{result.stdout}")
    return float(match.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--before", type=Path, required=True, help="source tree of the old revision"
    )
    parser.add_argument("--after", type=Path, required=True, help="source tree of the new revision")
    parser.add_argument(
        "--repeat", type=int, default=3, help="measured runs of each (after warm-up)"
    )
    parser.add_argument("--pattern", default=r"simulation: ([0-9.]+) s CPU")
    parser.add_argument("script", help="a script in benchmarks/, e.g. massi2022_tmaze.py")
    parser.add_argument("script_args", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    pattern = re.compile(args.pattern)
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    for tree in trees.values():
        if not (tree / "benchmarks" / args.script).is_file():
            parser.error(f"{tree / 'benchmarks' / args.script} does not exist")
    for tree in trees.values():  # warm-up: numba compiles or loads its cache
        run_once(tree, args.script, args.script_args, pattern)
    seconds: dict[str, list[float]] = {name: [] for name in trees}
    for k in range(args.repeat):
        for name, tree in trees.items():
            seconds[name].append(run_once(tree, args.script, args.script_args, pattern))
            print(f"run {k + 1} {name:6s} {seconds[name][-1]:8.2f} s CPU", flush=True)
    medians = {name: statistics.median(values) for name, values in seconds.items()}
    print(f"{args.script} {' '.join(args.script_args)}")
    for name, tree in trees.items():
        print(f"  {name:6s} median {medians[name]:8.2f} s CPU  ({tree})")
    print(f"  after / before = {medians['after'] / medians['before']:.3f}")


if __name__ == "__main__":
    main()
