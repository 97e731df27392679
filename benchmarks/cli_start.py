"""Benchmark: wall time of ``neurorl --help`` and ``neurorl list`` (target: under a second each).

Runs each command ``--rounds`` times as a fresh process (the installed ``neurorl`` script next to
this Python) and prints the median and the slowest run; exits with status 1 when a median
exceeds ``--bound`` seconds. The load of the machine is printed with it: the times grow with it.

Usage: ``python benchmarks/cli_start.py [--rounds 5] [--bound 1.0]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def main() -> int:
    """Time the commands; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--bound", type=float, default=1.0, help="seconds, for the median")
    args = parser.parse_args()
    script = Path(sys.executable).with_name("neurorl")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "neurorl.cli.main"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average (1 min): {load:.2f}; {os.cpu_count()} cores")
    status = 0
    for extra in (["--help"], ["list"]):
        times = []
        for _ in range(args.rounds):
            start = time.perf_counter()
            subprocess.run([*command, *extra], check=True, capture_output=True)
            times.append(time.perf_counter() - start)
        median = statistics.median(times)
        verdict = "ok" if median <= args.bound else f"OVER the {args.bound} s bound"
        print(
            f"neurorl {' '.join(extra)}: median {median:.2f} s, max {max(times):.2f} s ({verdict})"
        )
        status |= median > args.bound
    return status


if __name__ == "__main__":
    sys.exit(main())
