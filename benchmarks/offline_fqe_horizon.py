"""FQE on the medium Pendulum split (horizon 200, gamma 0.99): old CLI defaults vs fqe_config_for.

The target is a known Gaussian policy around the scripted controller (``--sigma``, ``--shift``),
whose discounted value is measured by Monte Carlo rollouts (the ground truth). The old
``neurorl offline evaluate`` defaults (5,000 steps, hard target update every 100, i.e. 50
backups, lr 1e-4, batch 100, 2x256) are compared with :func:`neurorl.offline.ope.fqe_config_for`
(as many backups as the horizon, 200 x 50 steps, lr 1e-3, batch 256, 2x64).

Usage::

    .venv/bin/python benchmarks/offline_fqe_horizon.py --episodes 100 --mc-episodes 300
"""

from __future__ import annotations

import argparse
import time

import torch

from neurorl.offline import ope
from neurorl.offline.pendulum import GaussianPolicy, make_pendulum_dataset, monte_carlo_value


def main() -> None:
    """Print the Monte Carlo value and each FQE estimate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--horizon", type=int, default=200)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--sigma", type=float, default=0.5)
    parser.add_argument("--shift", type=float, default=0.0)
    parser.add_argument("--mc-episodes", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(1)
    data = make_pendulum_dataset("medium", args.episodes, args.horizon, seed=0)
    target = GaussianPolicy(sigma=args.sigma, shift=args.shift)
    truth, se = monte_carlo_value(target, args.mc_episodes, args.horizon, args.gamma, seed=123)
    print(
        f"target N(controller + {args.shift:g}, {args.sigma:g}^2), gamma {args.gamma}, "
        f"horizon {args.horizon}: Monte Carlo {truth:.2f} +- {se:.2f} ({args.mc_episodes} ep.)"
    )
    configs = {
        "old CLI default": ope.FQEConfig(steps=5000),
        "fqe_config_for": ope.fqe_config_for(data, args.gamma),
    }
    for name, config in configs.items():
        start = time.perf_counter()
        res = ope.fitted_q_evaluation(data, target.sample, args.gamma, config, seed=0)
        backups = config.steps // config.target_update_every
        print(
            f"{name:16s} steps {config.steps:6d} backups {backups:4d}: FQE {res.estimate:8.2f} "
            f"(error {res.estimate - truth:+.2f}, {100 * (res.estimate - truth) / abs(truth):+.1f} %)"
            f"  {time.perf_counter() - start:.0f} s",
            flush=True,
        )


if __name__ == "__main__":
    main()
