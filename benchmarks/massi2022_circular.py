"""Benchmark: the full circular-maze experiment of Massi et al. (2022), experiment 2, one core.

2 worlds x 4 agents x 100 individuals x 50 trials (``neurorl run massi2022-circular``). Prints
the CPU seconds of every work unit (tables included), agent-trials per second and the Fig. 5
window medians. Then it runs the replay layer's readable agents (``neurorl.agents``) on the
first ``--check`` individuals of each world for the agents they can replay draw for draw (MF
no replay, MF backward, MB prioritized sweeping with predecessors in a fixed order) and checks
that the numbers of actions are identical. Target: under 25 CPU seconds.

Usage: ``PYTHONPATH=src python benchmarks/massi2022_circular.py [--individuals N] [--check K]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import pandas as pd

from neurorl.analysis.massi2022_replay import trial_windows, window_statistics
from neurorl.experiments.massi2022_circular import (
    WORLDS,
    CircularConfig,
    agent_parameters,
    build_task,
    run_unit,
    units,
)
from neurorl.experiments.massi2022_common import simulate


def _readable_agents_check(config: CircularConfig, n_check: int) -> None:
    sys.path.insert(0, str(Path(__file__).parents[1] / "tests" / "experiments"))
    from test_massi2022_circular import _drive, _replay_layer_agent

    for kind in ("mf-no-replay", "mf-backward", "mb-prioritized-sweeping"):
        for world in WORLDS:
            task = build_task(config, world)
            params = dataclasses.replace(agent_parameters(config), ps_shuffle_predecessors=False)
            t_fast = t_slow = 0.0
            same = True
            for individual in range(n_check):
                t0 = time.process_time()
                rng = np.random.default_rng(individual)
                theirs = _drive(_replay_layer_agent(kind, task, rng, e1=False), task, rng)
                t_slow += time.process_time() - t0
                t0 = time.process_time()
                mine = simulate(task, kind, params, np.random.default_rng(individual))
                t_fast += time.process_time() - t0
                same &= bool(np.array_equal(theirs, mine.n_actions))
            print(f"  {world:13s} {kind:24s} identical: {same}; readable {t_slow:.2f} s, "
                  f"compiled {t_fast:.3f} s ({t_slow / max(t_fast, 1e-9):.0f}x)")  # fmt: skip


def main() -> None:
    """Time the run and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--individuals", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--variant", choices=("paper", "reference"), default="paper")
    parser.add_argument("--check", type=int, default=5, help="individuals for the check")
    args = parser.parse_args()
    from neurorl.experiments.massi2022_circular import REFERENCE

    base = REFERENCE if args.variant == "reference" else CircularConfig()
    config = dataclasses.replace(base, n_individuals=args.individuals)

    start = time.process_time()
    for world in config.worlds:  # compile (or load the numba cache) and build the worlds once
        for agent in config.agents:
            simulate(build_task(config, world), agent, agent_parameters(config),
                     np.random.default_rng(0))  # fmt: skip
    warmup = time.process_time() - start

    start, wall = time.process_time(), time.perf_counter()
    frames, per_cell = [], {}
    for unit in units(config):
        t0 = time.process_time()
        frames.append(run_unit(config, unit, unit.seed_sequence(args.seed))["trials"])
        key = (str(unit["world"]), str(unit["agent"]))
        per_cell[key] = per_cell.get(key, 0.0) + time.process_time() - t0
    cpu, wall = time.process_time() - start, time.perf_counter() - wall
    trials = pd.concat(frames, ignore_index=True)
    print(f"massi2022-circular ({args.variant}): {len(config.worlds)} worlds x "
          f"{len(config.agents)} agents x {args.individuals} individuals x {config.n_trials} "
          f"trials = {len(trials)} agent-trials")  # fmt: skip
    print(f"compilation / cache load: {warmup:.2f} s CPU")
    for (world, agent), seconds in per_cell.items():
        print(f"  {world:13s} {agent:24s} {seconds:6.2f} s CPU")
    print(f"simulation: {cpu:.2f} s CPU ({wall:.2f} s wall), {len(trials) / cpu:,.0f} "
          "agent-trials/s")  # fmt: skip
    print(f"target: < 25 s CPU -> {'met' if cpu + warmup < 25 else 'NOT met'}")
    windows = trial_windows(config.window_reading, config.switch_trial, config.n_trials)
    table = window_statistics(trials, windows)
    print("window medians of the individual mean number of actions:")
    print(table.pivot_table(index=["world", "agent"], columns="window", values="median")
          [list(windows)].round(1).to_string())  # fmt: skip
    if args.check > 0:
        print(f"readable replay-layer agents on {args.check} individuals per world:")
        _readable_agents_check(config, args.check)


if __name__ == "__main__":
    main()
