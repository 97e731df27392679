"""``neurorl offline``: make the Pendulum dataset, train TD3+BC / CQL, evaluate a policy off-line.

torch is imported inside the commands, so ``neurorl --help`` stays fast without the ``deep`` extra.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

COMMAND_NAME = "offline"
app = typer.Typer(
    help="Offline deep RL: datasets, TD3+BC, CQL-SAC, off-policy evaluation.",
    no_args_is_help=True,
    add_completion=False,
)


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


@app.command("make-pendulum")
def make_pendulum(
    out: Annotated[Path, typer.Option(help="output file (.parquet or .npz)")] = Path(
        "pendulum-medium.parquet"
    ),
    quality: Annotated[str, typer.Option(help="medium or random")] = "medium",
    episodes: Annotated[int, typer.Option(help="number of episodes")] = 100,
    horizon: Annotated[int, typer.Option(help="steps per episode")] = 200,
    seed: Annotated[int, typer.Option(help="seed")] = 0,
) -> None:
    """Generate the local Pendulum-v1 dataset with exact behaviour log-probabilities."""
    from neurorl.offline.pendulum import make_pendulum_dataset

    if quality not in ("medium", "random"):
        _fail(f"--quality must be medium or random, got {quality!r}")
    data = make_pendulum_dataset(quality, episodes, horizon, seed)  # type: ignore[arg-type]
    path = data.save(out)
    typer.echo(json.dumps({"path": str(path), **data.describe()}))


@app.command("train")
def train(
    algo: Annotated[str, typer.Option(help="td3bc or cql")],
    dataset: Annotated[Path, typer.Option(help="dataset (.parquet, .npz or minari:<id>)")],
    steps: Annotated[int, typer.Option(help="gradient updates")] = 100_000,
    seed: Annotated[int, typer.Option(help="seed")] = 0,
    out: Annotated[Path | None, typer.Option(help="output directory")] = None,
    eval_every: Annotated[int, typer.Option(help="updates between evaluations (0: none)")] = 5000,
    checkpoint_every: Annotated[int, typer.Option(help="updates between checkpoints")] = 10_000,
    hidden: Annotated[str, typer.Option(help="hidden widths, e.g. 256,256")] = "256,256",
    state_norm: Annotated[str, typer.Option(help="standard, minmax or none")] = "standard",
    resume: Annotated[bool, typer.Option(help="resume from OUT/checkpoint.pt")] = False,
    tensorboard: Annotated[bool, typer.Option(help="also write TensorBoard scalars")] = False,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    bf16: Annotated[bool, typer.Option(help="bfloat16 autocast for the updates")] = False,
    reward_scale: Annotated[
        float, typer.Option(help="multiply training rewards by this (CQL on Pendulum: 0.1)")
    ] = 1.0,
) -> None:
    """Train TD3+BC or CQL-SAC on an offline dataset."""
    import torch

    from neurorl.offline.algorithms import algorithm_config
    from neurorl.offline.dataset import OfflineDataset
    from neurorl.offline.episodes import DatasetValidationError
    from neurorl.offline.training import TrainConfig, Trainer

    if algo not in ("td3bc", "cql"):
        _fail(f"--algo must be td3bc or cql, got {algo!r}")
    torch.set_num_threads(1)
    try:
        data = OfflineDataset.load(dataset)
        widths = tuple(int(h) for h in hidden.split(","))
        algo_config = algorithm_config(algo, hidden=widths)
        train_config = TrainConfig(
            steps=steps,
            eval_every=eval_every,
            checkpoint_every=min(checkpoint_every, steps),
            log_every=min(1000, steps),
            state_normalization=state_norm,  # type: ignore[arg-type]
            tensorboard=tensorboard,
            progress=progress,
            bf16=bf16,
            reward_scale=reward_scale,
        )
        out_dir = out or Path("results") / f"offline-{algo}-{dataset.stem}-seed{seed}"
        trainer = Trainer(algo, data, out_dir, algo_config, train_config, seed)  # type: ignore[arg-type]
        policy = trainer.train(resume=resume)
    except (DatasetValidationError, FileNotFoundError, ValueError) as exc:
        _fail(str(exc))
        return
    typer.echo(f"policy: {policy}")
    typer.echo(f"logs: {out_dir}/train.csv {out_dir}/eval.csv")


@app.command("evaluate")
def evaluate(
    policy: Annotated[Path, typer.Option(help="policy.pt written by `neurorl offline train`")],
    dataset: Annotated[Path, typer.Option(help="evaluation dataset")],
    gamma: Annotated[float, typer.Option(help="discount factor")] = 0.99,
    sigma: Annotated[float, typer.Option(help="surrogate std of a deterministic policy")] = 0.1,
    fqe_steps: Annotated[int, typer.Option(help="FQE gradient steps (0: skip FQE)")] = 5000,
    fqe_refits: Annotated[
        int,
        typer.Option(help="bootstrapped-FQE refits for the FQE interval (0: start states only)"),
    ] = 0,
    rollouts: Annotated[int, typer.Option(help="env rollouts when the dataset names an env")] = 0,
    seed: Annotated[int, typer.Option(help="seed")] = 0,
    out: Annotated[Path | None, typer.Option(help="write the results as JSON here")] = None,
) -> None:
    """Off-policy evaluation: IS, PDIS, WIS, weighted PDIS and FQE with bootstrap CIs and ESS."""
    import dataclasses

    import numpy as np
    import torch

    from neurorl.offline import ope
    from neurorl.offline.dataset import OfflineDataset
    from neurorl.offline.episodes import DatasetValidationError
    from neurorl.offline.policy import SavedPolicy
    from neurorl.offline.training import rollout_returns

    torch.set_num_threads(1)
    try:
        data = OfflineDataset.load(dataset)
        target = SavedPolicy(policy, sigma=sigma)
    except (DatasetValidationError, FileNotFoundError, ValueError) as exc:
        _fail(str(exc))
        return
    rng = np.random.default_rng(seed)
    behavior = ope.behavior_log_probs(data, seed=seed)
    results = ope.importance_sampling_estimates(data, target.log_prob, behavior, gamma, rng)
    report = {
        "behavior_density": "logged" if data.has_behavior_log_prob else "estimated",
        **{name: dataclasses.asdict(r) for name, r in results.items()},
    }
    if fqe_steps:
        fqe = ope.fitted_q_evaluation(
            data,
            target.sample,
            gamma,
            ope.FQEConfig(steps=fqe_steps),
            seed=seed,
            n_refits=fqe_refits,
        )
        report["fqe"] = dataclasses.asdict(fqe)
    if rollouts and data.env_id is not None:
        horizon = data.metadata.get("max_episode_steps")
        returns = rollout_returns(target, data.env_id, rollouts, rng, horizon)
        report["rollout_return"] = {"mean": float(np.mean(returns)), "std": float(np.std(returns))}
    text = json.dumps(report, indent=2)
    if out is not None:
        out.write_text(text + "\n")
    typer.echo(text)
