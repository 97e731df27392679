"""Learning curves of CQL-SAC on the "medium" Pendulum dataset, with critic diagnostics.

Prints one JSON line per checkpoint: the mean training metrics since the last checkpoint, the
mean return of ``--episodes`` deterministic rollouts, and diagnostics on every 40th training
state: ``std`` (mean policy sigma before tanh), ``bc_err`` (mean |tanh(mu(s)) - a_data| in
[-1, 1] units; a perfect clone of the behaviour mean scores 0.145), ``q_argmax_err`` (the same
for the argmax of min_k Q_k(s, .) on a 41-point action grid) and ``q_spread`` (max - min of
that Q over the grid), ``lse_ess`` (the effective number of the ``3N`` importance-corrected
samples in the log-sum-exp, ``1 / sum_j p_j^2`` of their softmax weights, averaged over critics
and states: 1 means a hard max). Used for the table in docs/offline.md. One thread.

Example::

    PYTHONPATH=src python examples/cql_pendulum_curves.py --steps 30000 --every 5000 \
        --set "hidden=(64,64)" "cql_weight=5.0" --reward-scale 0.1
"""

import argparse
import ast
import json
import tempfile
import time

import numpy as np
import torch

from neurorl.offline.cql import CQLConfig
from neurorl.offline.pendulum import make_pendulum_dataset
from neurorl.offline.training import TrainConfig, Trainer, rollout_returns


def lse_effective_samples(trainer: Trainer, rows: torch.Tensor, seed: int) -> float:
    """Mean ``1 / sum_j p_j^2`` of the CQL log-sum-exp weights (own generator, no training RNG)."""
    agent, cfg = trainer.agent, trainer.agent.config
    batch = trainer.sampler.batch_from_rows(trainer.sampler.table[rows])
    gen = torch.Generator().manual_seed(seed)
    n, d_a = cfg.n_action_samples, batch.actions.shape[1]
    with torch.no_grad():
        at_s = agent.actor.sample(batch.observations, n, gen)
        at_next = agent.actor.sample(batch.next_observations, n, gen)
        uniform = torch.rand((len(rows), n, d_a), generator=gen) * 2 - 1
        actions = torch.cat([uniform, at_s.actions, at_next.actions], 1)
        log_uniform = torch.full((len(rows), n), -d_a * float(np.log(2.0)))
        log_density = torch.cat([log_uniform, at_s.log_prob, at_next.log_prob], 1)
        logits = (agent.critic(batch.observations, actions) - log_density) / cfg.cql_temperature
        weights = logits.softmax(-1)
    return float((1.0 / (weights**2).sum(-1)).mean())


def main() -> None:
    """Train and print the curve (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--every", type=int, default=5_000)
    parser.add_argument("--set", nargs="*", default=[], help="CQLConfig fields, key=value")
    parser.add_argument("--reward-scale", type=float, default=1.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(1)
    overrides = {k: ast.literal_eval(v) for k, v in (s.split("=", 1) for s in args.set)}
    config = CQLConfig(**overrides)
    data = make_pendulum_dataset("medium", n_episodes=100, horizon=200, seed=0)
    train_config = TrainConfig(
        steps=args.steps, eval_every=0, progress=False, reward_scale=args.reward_scale
    )
    out = tempfile.mkdtemp(prefix="cql-curve-")
    trainer = Trainer("cql", data, out, config, train_config, seed=args.seed)
    agent, sampler = trainer.agent, trainer.sampler
    every_40th = sampler.all()
    rows = torch.arange(0, len(sampler), 40)
    obs, data_actions = every_40th.observations[rows], every_40th.actions[rows]
    grid = torch.linspace(-1, 1, 41).view(1, 41, 1).expand(len(rows), 41, 1)
    print(json.dumps({"behaviour_return": data.describe()["mean_return"], "config": overrides}))
    start, sums = time.time(), {}
    for step in range(1, args.steps + 1):
        for key, value in agent.update(sampler.sample(config.batch_size)).items():
            sums[key] = sums.get(key, 0.0) + value
        if step % args.every:
            continue
        trainer.step = step
        with torch.no_grad():
            mean, log_std = agent.actor.distribution(obs)
            q = agent.critic(obs, grid).min(0).values
        argmax = grid[:, :, 0].gather(1, q.argmax(1, keepdim=True))[:, 0]
        rng = np.random.default_rng([1, step])
        returns = rollout_returns(trainer.policy(), str(data.env_id), args.episodes, rng, 200)
        row = {k: round(v / args.every, 3) for k, v in sums.items()}
        row |= {
            "step": step,
            "return": round(float(np.mean(returns)), 1),
            "seconds": round(time.time() - start),
            "std": round(float(log_std.exp().mean()), 3),
            "bc_err": round(float((torch.tanh(mean) - data_actions).abs().mean()), 3),
            "q_argmax_err": round(float((argmax - data_actions[:, 0]).abs().mean()), 3),
            "q_spread": round(float((q.max(1).values - q.min(1).values).mean()), 2),
            "lse_ess": round(lse_effective_samples(trainer, rows, step), 2),
        }
        print(json.dumps(row), flush=True)
        sums = {}


if __name__ == "__main__":
    main()
