"""Gradient updates per second of neurorl's TD3+BC and CQL, side by side with d3rlpy.

Setup (spec offline_rl.md §9): one CPU thread, batch 256, 2x256 networks, 100k synthetic
transitions (obs ~ N(0,1)^17, actions ~ U(-1,1)^6, rewards ~ N(0,1), no terminals; a timeout every
1000 steps for d3rlpy), sampling included (d3rlpy's fit path: ``sample_transition_batch`` then
``update``). d3rlpy is measured only if importable (it is not a dependency). Rounds are
interleaved round-robin so that background load hits every implementation alike; the median
and max over rounds are printed, then the ratios in one run (of the medians, and the median and
range of the per-round ratios).

Usage::

    PYTHONPATH=src python benchmarks/offline_updates.py [--rounds 5] [--bf16] [--autograd]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch

from neurorl.offline.cql import CQL, CQLConfig
from neurorl.offline.episodes import Transitions
from neurorl.offline.sampler import TransitionSampler
from neurorl.offline.td3_bc import TD3BC, TD3BCConfig

N_TRANSITIONS, OBS_DIM, ACTION_DIM, BATCH = 100_000, 17, 6, 256


def synthetic(seed: int = 0) -> Transitions:
    rng = np.random.default_rng(seed)
    n = N_TRANSITIONS
    return Transitions(
        observations=rng.normal(size=(n, OBS_DIM)).astype(np.float32),
        actions=rng.uniform(-1, 1, size=(n, ACTION_DIM)).astype(np.float32),
        rewards=rng.normal(size=n).astype(np.float32),
        next_observations=rng.normal(size=(n, OBS_DIM)).astype(np.float32),
        terminals=np.zeros(n, np.float32),
        episode_index=np.arange(n) // 1000,
        step_index=np.arange(n) % 1000,
    )


def ours(algo: str, data: Transitions, bf16: bool, autograd: bool = False) -> Callable[[], None]:
    sampler = TransitionSampler(data, seed=0)
    agent: TD3BC | CQL
    if algo == "td3bc":
        agent = TD3BC.build(OBS_DIM, ACTION_DIM, TD3BCConfig(), seed=0)
        agent.hand_gradients = not autograd
    else:
        agent = CQL.build(OBS_DIM, ACTION_DIM, CQLConfig(), seed=0)

    def step() -> None:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            agent.update(sampler.sample(BATCH))

    return step


def d3rlpy_step(algo: str, data: Transitions) -> Callable[[], None] | None:
    try:
        import d3rlpy
    except ImportError:
        return None
    timeouts = np.zeros(N_TRANSITIONS, np.float32)
    timeouts[999::1000] = 1.0
    dataset = d3rlpy.dataset.MDPDataset(
        observations=data.observations,
        actions=data.actions,
        rewards=data.rewards,
        terminals=data.terminals,
        timeouts=timeouts,
    )
    if algo == "td3bc":
        config = d3rlpy.algos.TD3PlusBCConfig(
            batch_size=BATCH, observation_scaler=d3rlpy.preprocessing.StandardObservationScaler()
        )
    else:
        config = d3rlpy.algos.CQLConfig(batch_size=BATCH)  # its defaults: Lagrange on
    model = config.create(device="cpu:0")
    if model.config.observation_scaler is not None:
        model.config.observation_scaler.fit_with_transition_picker(
            dataset.episodes, dataset.transition_picker
        )
    model.build_with_dataset(dataset)

    def step() -> None:
        model.update(dataset.sample_transition_batch(BATCH))

    return step


def rate(step: Callable[[], None], n_updates: int) -> float:
    start = time.perf_counter()
    for _ in range(n_updates):
        step()
    return n_updates / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--td3-updates", type=int, default=200, help="timed updates per round")
    parser.add_argument("--cql-updates", type=int, default=30, help="timed updates per round")
    parser.add_argument("--bf16", action="store_true", help="also time a bfloat16 autocast run")
    parser.add_argument(
        "--autograd",
        action="store_true",
        help="also time TD3+BC with its gradients through autograd (hand_gradients=False)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    data = synthetic()
    contenders: dict[str, tuple[Callable[[], None], int]] = {}
    for algo, n in (("td3bc", args.td3_updates), ("cql", args.cql_updates)):
        contenders[algo] = (ours(algo, data, bf16=False), n)
        if args.bf16:
            contenders[f"{algo}-bf16"] = (ours(algo, data, bf16=True), n)
        if args.autograd and algo == "td3bc":
            contenders["td3bc-autograd"] = (ours(algo, data, bf16=False, autograd=True), n)
        peer = d3rlpy_step(algo, data)
        if peer is not None:
            contenders[f"d3rlpy-{algo}"] = (peer, n)
    for step, n in contenders.values():  # warm-up
        rate(step, max(n // 5, 5))
    rates: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(args.rounds):
        for name, (step, n) in contenders.items():
            rates[name].append(rate(step, n))
    medians = {name: statistics.median(r) for name, r in rates.items()}
    for name, r in rates.items():
        print(f"{name} {medians[name]:.1f} updates/s (median; max {max(r):.1f}, rounds {len(r)})")
    for algo in ("td3bc", "cql"):
        if f"d3rlpy-{algo}" in medians:
            # per-round ratios too: each round times both back to back, so slow drifts of the
            # machine's speed cancel within a round
            per_round = [a / b for a, b in zip(rates[algo], rates[f"d3rlpy-{algo}"], strict=True)]
            print(
                f"ratio {algo}/d3rlpy {medians[algo] / medians[f'd3rlpy-{algo}']:.2f}x "
                f"(per round: median {statistics.median(per_round):.2f}x, "
                f"range {min(per_round):.2f}-{max(per_round):.2f})"
            )
        for variant in ("bf16", "autograd"):
            if f"{algo}-{variant}" in medians:
                ratio = medians[f"{algo}-{variant}"] / medians[algo]
                print(f"ratio {algo}-{variant}/{algo} {ratio:.2f}x")


if __name__ == "__main__":
    main()
