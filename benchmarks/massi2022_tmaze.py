"""Benchmark: the full default run of Massi et al. (2022) experiment 1 on one core.

100 individuals x 4 agents x 200 trials of the multiple T-maze (``neurorl run massi2022-tmaze``
without options). Prints the CPU seconds of the simulation (every work unit, tables included),
the one-off numba compilation, and agent-trials per second. Target: under 60 CPU seconds.

Usage: ``PYTHONPATH=src python benchmarks/massi2022_tmaze.py [--individuals N]``
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from neurorl.experiments.massi2022_common import simulate
from neurorl.experiments.massi2022_tmaze import (
    TMazeConfig,
    agent_parameters,
    build_task,
    run_unit,
    units,
)


def main() -> None:
    """Time the run and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--individuals", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    config = TMazeConfig(n_individuals=args.individuals)

    start = time.process_time()
    task, params = build_task(config), agent_parameters(config)
    for agent in config.agents:  # compile (or load the numba cache) once
        simulate(task, agent, params, np.random.default_rng(0))
    warmup = time.process_time() - start

    start, wall = time.process_time(), time.perf_counter()
    n_trials = 0
    per_agent: dict[str, float] = {}
    for unit in units(config):
        t0 = time.process_time()
        tables = run_unit(config, unit, unit.seed_sequence(args.seed))
        agent = str(unit["agent"])
        per_agent[agent] = per_agent.get(agent, 0.0) + time.process_time() - t0
        n_trials += len(tables["trials"])
    cpu, wall = time.process_time() - start, time.perf_counter() - wall
    print(f"massi2022-tmaze: {args.individuals} individuals x {len(config.agents)} agents x "
          f"{2 * config.trials_per_phase} trials = {n_trials} agent-trials")  # fmt: skip
    print(f"compilation / cache load: {warmup:.2f} s CPU")
    for agent, seconds in per_agent.items():
        print(f"  {agent:24s} {seconds:6.2f} s CPU")
    print(f"simulation: {cpu:.2f} s CPU ({wall:.2f} s wall), {n_trials / cpu:,.0f} agent-trials/s")
    print(f"target: < 60 s CPU -> {'met' if cpu + warmup < 60 else 'NOT met'}")


if __name__ == "__main__":
    main()
