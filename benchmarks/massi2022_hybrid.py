"""Benchmark: the full Massi et al. (2022) experiment 3 (8 agents x 50 runs x 4,000 actions).

Runs every unit serially on one core through the regular runner, with the deterministic backup
cost, and prints CPU seconds, iterations per second and the Fig. 9C statistics.
Target (issue 6): under 4.5 minutes of CPU (the reference code needs about 1.5 hours).

    PYTHONPATH=src python benchmarks/massi2022_hybrid.py [--runs 50] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from neurorl.agents.experts import HAVE_NUMBA, warm_up
from neurorl.analysis.massi2022_hybrid import tradeoff_table
from neurorl.experiments.massi2022_hybrid import EXPERIMENT, HybridConfig
from neurorl.runner.run import run_experiment


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--iterations", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    cfg = dataclasses.replace(HybridConfig(), n_runs=args.runs, n_iterations=args.iterations)
    warm_up()  # JIT compilation (or loading numba's cache) is not part of the measurement
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "massi2022-hybrid"
        cpu, wall = time.process_time(), time.perf_counter()
        results = run_experiment(
            EXPERIMENT, cfg, out, seed=args.seed, progress=False, make_figures=False
        )
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        iterations = len(cfg.agents) * cfg.n_runs * cfg.n_iterations
        ledger = results.ledger_path.read_text().splitlines()
        print(f"numba: {HAVE_NUMBA}")
        print(f"{len(ledger)} units, {iterations} iterations")
        print(f"CPU {cpu:.1f} s, wall {wall:.1f} s, {iterations / cpu:,.0f} iterations/s (CPU)")
        table = tradeoff_table(results.table("summary"))
        columns = [
            "agent",
            "reward_q25",
            "reward_q50",
            "reward_q75",
            "cost_q50",
            "chebyshev",
            "pareto",
        ]
        print(table[columns].to_string(index=False, float_format=lambda x: f"{x:.3f}"))
        for claim in EXPERIMENT.claims(results) if EXPERIMENT.claims else []:
            print(f"[{'holds' if claim.holds else 'FAILS'}] {claim.claim} -- {claim.measured}")


if __name__ == "__main__":
    main()
