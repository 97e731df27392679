"""The CQL Lagrange multiplier alpha' on the medium Pendulum split: does it move both ways?

With the -log(3N) of the importance-sampled log-sum-exp in place (issue 27), the gap is an
estimate of ``log int exp Q da - Q(s, a_data)`` and the dual step on ``log alpha'`` has the sign
of ``w gap - tau_gap``. This script trains CQL with ``lagrange=True`` and prints, every
``--every`` updates, the mean alpha', gap and ``w gap - tau_gap`` over those updates (from
train.csv), then the mean return of 20 deterministic rollouts at the end.

Usage::

    .venv/bin/python benchmarks/offline_cql_lagrange.py --steps 6000 --every 500 \
        --lagrange-lr 1e-3
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import warnings
from pathlib import Path

import torch

from neurorl.offline.cql import CQLConfig
from neurorl.offline.normalization import ActionBoundsWarning
from neurorl.offline.pendulum import make_pendulum_dataset
from neurorl.offline.training import TrainConfig, Trainer


def main() -> None:
    """Train once and print the alpha' trajectory."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--every", type=int, default=500)
    parser.add_argument("--lagrange-lr", type=float, default=1e-4)
    parser.add_argument("--threshold", type=float, default=10.0)
    parser.add_argument("--weight", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    torch.use_deterministic_algorithms(True)
    data = make_pendulum_dataset("medium", n_episodes=100, horizon=200, seed=0)
    config = CQLConfig(
        hidden=(64, 64),
        lagrange=True,
        lagrange_lr=args.lagrange_lr,
        lagrange_threshold=args.threshold,
        cql_weight=args.weight,
    )
    train_config = TrainConfig(
        steps=args.steps,
        eval_every=args.steps,
        checkpoint_every=args.steps,
        log_every=args.every,
        n_eval_episodes=20,
        progress=False,
    )
    print(
        f"CQL lagrange: w={args.weight} tau_gap={args.threshold} lr={args.lagrange_lr} "
        f"seed={args.seed}, 2x64, {args.steps} updates"
    )
    with tempfile.TemporaryDirectory() as out, warnings.catch_warnings():
        warnings.simplefilter("ignore", ActionBoundsWarning)
        Trainer("cql", data, out, config, train_config, seed=args.seed).train()
        rows = list(csv.DictReader((Path(out) / "train.csv").open()))
        evals = list(csv.DictReader((Path(out) / "eval.csv").open()))
    for row in rows:
        gap = float(row["train/cql_gap"])
        print(
            f"step {int(row['step']):6d}  alpha' {float(row['train/alpha_prime']):.4f}  "
            f"gap {gap:+.3f}  w*gap - tau {args.weight * gap - args.threshold:+.2f}"
        )
    print(f"return of 20 rollouts at {args.steps}: {float(evals[-1]['eval/return']):.1f}")


if __name__ == "__main__":
    main()
