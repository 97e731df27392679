"""The offline training loop: split, normalise, update, evaluate, log, checkpoint, export.

Output directory::

    DIR/config.json      algorithm + training configs, dataset summary, seed, test episodes
    DIR/train.csv        one row per ``log_every`` updates: step and mean training metrics
    DIR/eval.csv         one row per evaluation: step, OPE on the test split, rollout returns
    DIR/checkpoint.pt    everything needed to resume exactly (nets, optimisers, RNG streams)
    DIR/policy.pt        the final policy (loads with neurorl.offline.policy, no training code)

Seeds: ``SeedSequence(seed).spawn(4)`` gives the split, the network/noise, the sampler and the
evaluation streams. Evaluation uses its own stream re-derived from ``(seed, step)``, so
evaluating never changes the training trajectory, and resuming from a checkpoint repeats the
remaining updates bit for bit (``torch.use_deterministic_algorithms(True)``, one thread).

Evaluation: weighted IS (and per-decision WIS) of the current policy on the held-out episodes
(for TD3+BC its Gaussian surrogate, sigma ``ope_sigma``; ``eval/ope_reliable`` is 0 when their
effective sample size is below ``ope.MIN_ESS``, and then the two estimates are not to be read), with the behaviour density logged in
the dataset or else a cross-fitted conditional Gaussian (:mod:`neurorl.offline.ope`); the mean
test-set Bellman target and Q gap; and, when the dataset names a Gymnasium env, the mean return
of ``n_eval_episodes`` deterministic rollouts.
"""

from __future__ import annotations

import csv
import dataclasses
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from neurorl.core.io import now_iso, update_manifest, write_json
from neurorl.offline.algorithms import (
    Algo,
    OfflineAgent,
    build_algorithm,
)
from neurorl.offline.cql import CQLConfig
from neurorl.offline.dataset import OfflineDataset
from neurorl.offline.normalization import (
    Normalizer,
    action_clip_report,
    normalized_transitions,
)
from neurorl.offline.policy import SavedPolicy, export_policy
from neurorl.offline.sampler import TransitionSampler
from neurorl.offline.td3_bc import TD3BCConfig

Agent = OfflineAgent


@dataclass(frozen=True, slots=True)
class TrainConfig:
    """Settings of the training loop (not of the algorithm)."""

    steps: int = 100_000
    """Gradient updates in total (the report: 500k; CPU-sized default)."""
    eval_every: int = 5_000
    """Updates between evaluations (sfujim: 5k); 0 disables periodic evaluation."""
    checkpoint_every: int = 10_000
    """Updates between checkpoints (also written at the end)."""
    log_every: int = 1_000
    """Updates averaged into one row of train.csv."""
    test_fraction: float = 0.2
    """Fraction of episodes held out for evaluation (the report: 80/20)."""
    state_normalization: Literal["standard", "minmax", "none"] = "standard"
    """State scaling fitted on the training split (the report: minmax)."""
    reward_scale: float = 1.0
    """Training rewards are multiplied by this (1: none). The CQL gap's gradient is bounded (w
    per state) while the Bellman gradient grows with the reward scale, so scaling rewards by c
    acts like weight w/c and log-sum-exp temperature T/c in the raw units (docs/offline.md: 0.1
    makes CQL w = 5 beat the behaviour policy on Pendulum from 5k updates instead of 20k).
    Logged Q-values and targets are in scaled units; OPE and rollout returns are not."""
    n_eval_episodes: int = 10
    """Rollouts per evaluation when the dataset names a Gymnasium env."""
    ope_sigma: float = 0.1
    """Std of the Gaussian surrogate of a deterministic policy for IS, in [-1, 1] units."""
    progress: bool = True
    """Show a progress bar."""
    tensorboard: bool = False
    """Also write TensorBoard scalars (needs the tensorboard package)."""
    bf16: bool = False
    """Run the updates under bfloat16 autocast (matmuls in bf16, AMX on recent Xeons; the
    parameters, optimiser state and losses stay float32)."""

    def __post_init__(self) -> None:
        if self.steps < 1 or self.log_every < 1 or self.checkpoint_every < 1:
            raise ValueError("steps, log_every and checkpoint_every must be >= 1")
        if self.eval_every < 0 or self.n_eval_episodes < 0:
            raise ValueError("eval_every and n_eval_episodes must be >= 0")
        if not 0 < self.test_fraction < 1:
            raise ValueError(f"test_fraction must be in (0, 1), got {self.test_fraction}")
        if self.ope_sigma <= 0:
            raise ValueError(f"ope_sigma must be > 0, got {self.ope_sigma}")
        if not self.reward_scale > 0:
            raise ValueError(f"reward_scale must be > 0, got {self.reward_scale}")


def _require_tensorboard() -> None:
    try:
        import tensorboard  # type: ignore[import-untyped,unused-ignore]  # noqa: F401
    except ImportError as error:
        raise ImportError(
            "TrainConfig(tensorboard=True) / --tensorboard needs the tensorboard package "
            "(part of the 'deep' extra: pip install 'neurorl[deep]', or pip install tensorboard)"
        ) from error


def cpu_has_native_bf16() -> bool:
    """Whether oneDNN finds native bfloat16 on this CPU (AVX512-BF16 or AMX)."""
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


def _warn_if_bf16_is_emulated() -> None:
    if not cpu_has_native_bf16():
        warnings.warn(
            "TrainConfig(bf16=True) / --bf16: this CPU has no native bfloat16 (oneDNN finds "
            "neither AVX512-BF16 nor AMX), so bfloat16 matmuls are emulated; on an AVX2-only "
            "AMD EPYC CQL ran about 10x slower than float32 (docs/offline.md, Benchmark)",
            RuntimeWarning,
            stacklevel=3,
        )


def _seeds(seed: int) -> tuple[int, int, int, int]:
    streams = np.random.SeedSequence(seed).spawn(4)
    a, b, c, d = (int(s.generate_state(1)[0]) for s in streams)
    return a, b, c, d


class Trainer:
    """Owns the loop; see the module docstring for files, seeds and evaluation."""

    def __init__(
        self,
        algo: Algo,
        dataset: OfflineDataset,
        out_dir: str | Path,
        algo_config: TD3BCConfig | CQLConfig | None = None,
        train_config: TrainConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.algo, self.dataset, self.seed = algo, dataset, seed
        self.out = Path(out_dir)
        self.train_config = train_config or TrainConfig()
        if self.train_config.tensorboard:
            _require_tensorboard()  # fail now, not at the first log line after training started
        if self.train_config.bf16:
            _warn_if_bf16_is_emulated()
        split_seed, agent_seed, sampler_seed, self.eval_seed = _seeds(seed)
        train_idx, test_idx = dataset.split_indices(
            self.train_config.test_fraction, np.random.default_rng(split_seed)
        )
        self.test_indices = [int(i) for i in test_idx]
        self.train_set, self.test_set = dataset.subset(train_idx), dataset.subset(test_idx)
        self.normalizer = Normalizer.fit(
            self.train_set,
            self.train_config.state_normalization,
            env_bounds=env_action_bounds(dataset.env_id),
        )
        self.agent = build_algorithm(
            algo, dataset.observation_dim, dataset.action_dim, algo_config, agent_seed
        )
        raw_actions = np.concatenate([ep.actions for ep in self.train_set.episodes])
        self.action_clipping = action_clip_report(raw_actions, self.normalizer)
        """Logged training actions outside the action bounds (clipped; in config.json)."""
        transitions = normalized_transitions(self.train_set, self.normalizer)
        if self.train_config.reward_scale != 1.0:
            scaled = transitions.rewards * self.train_config.reward_scale
            transitions = transitions._replace(rewards=scaled)
        self.sampler = TransitionSampler(transitions, sampler_seed)
        self.step = 0
        self._behavior: list[np.ndarray] | None = None
        self._writer: Any = None

    @property
    def checkpoint_path(self) -> Path:
        """``DIR/checkpoint.pt``."""
        return self.out / "checkpoint.pt"

    # ------------------------------------------------------------------ persistence
    def save_checkpoint(self) -> Path:
        """Write the resumable state atomically."""
        state = {
            "algo": self.algo,
            "step": self.step,
            "agent": self.agent.state_dict(),
            "sampler": self.sampler.state_dict(),
            "normalizer": self.normalizer.to_dict(),
        }
        tmp = self.checkpoint_path.with_suffix(".tmp")
        torch.save(state, tmp)
        tmp.replace(self.checkpoint_path)
        if self._writer is not None:  # scalars up to the checkpoint survive an interruption
            self._writer.flush()
        return self.checkpoint_path

    def load_checkpoint(self) -> None:
        """Restore the state written by :meth:`save_checkpoint` and trim the logs after it."""
        state = torch.load(self.checkpoint_path, weights_only=False)
        if state["algo"] != self.algo:
            raise ValueError(f"{self.checkpoint_path} holds a {state['algo']} run, not {self.algo}")
        self.agent.load_state_dict(state["agent"])
        self.sampler.load_state_dict(state["sampler"])
        self.normalizer = Normalizer.from_dict(state["normalizer"])
        self.step = int(state["step"])
        for name in ("train.csv", "eval.csv"):
            _trim_csv(self.out / name, self.step)

    def export(self, path: str | Path | None = None) -> Path:
        """Write the current policy as a standalone ``policy.pt``."""
        kind = "deterministic" if self.algo == "td3bc" else "tanh_gaussian"
        return export_policy(
            path or self.out / "policy.pt",
            self.agent.actor.body,
            kind,
            self.normalizer,
            {"algo": self.algo, "steps": self.step, "dataset": self.dataset.describe()},
        )

    def _write_config(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        payload = {
            "algo": self.algo,
            "seed": self.seed,
            "algo_config": dataclasses.asdict(self.agent.config),
            "train_config": dataclasses.asdict(self.train_config),
            "dataset": self.dataset.describe(),
            "test_episodes": self.test_indices,
            "normalizer": self.normalizer.to_dict(),
            "action_clipping": dataclasses.asdict(self.action_clipping),
        }
        write_json(self.out / "config.json", payload)  # atomic
        # versions, git revision, command line and seed beside the results, as for every run
        update_manifest(
            self.out / "manifest.json", seed=self.seed, algo=self.algo, started=now_iso()
        )

    # ------------------------------------------------------------------ loop
    def train(self, resume: bool = False, callback: Callable[[int], None] | None = None) -> Path:
        """Run until ``steps`` updates; returns the exported policy path."""
        cfg = self.train_config
        if resume and self.checkpoint_path.exists():
            self.load_checkpoint()
        else:
            self._write_config()
        batch_size = self.agent.config.batch_size
        sums: dict[str, float] = {}
        counts: dict[str, int] = {}
        with _progress(cfg.progress, cfg.steps, self.step) as advance:
            while self.step < cfg.steps:
                with torch.autocast("cpu", dtype=torch.bfloat16, enabled=cfg.bf16):
                    metrics = self.agent.update(self.sampler.sample(batch_size))
                self.step += 1
                for key, value in metrics.items():
                    sums[key] = sums.get(key, 0.0) + value
                    counts[key] = counts.get(key, 0) + 1
                if self.step % cfg.log_every == 0 or self.step == cfg.steps:
                    row = {k: sums[k] / counts[k] for k in sums}
                    self._log("train.csv", {"step": self.step, **row})
                    sums, counts = {}, {}
                if cfg.eval_every and self.step % cfg.eval_every == 0:
                    self._log("eval.csv", {"step": self.step, **self.evaluate()})
                if self.step % cfg.checkpoint_every == 0 or self.step == cfg.steps:
                    self.save_checkpoint()
                if callback is not None:
                    callback(self.step)
                advance()
        if self._writer is not None:
            self._writer.flush()  # the event file is buffered: make every scalar readable now
        return self.export()

    def _log(self, name: str, row: Mapping[str, float | int]) -> None:
        _append_csv(self.out / name, row)
        if self.train_config.tensorboard:
            if self._writer is None:
                from torch.utils.tensorboard import SummaryWriter

                self._writer = SummaryWriter(str(self.out / "tensorboard"))
            for key, value in row.items():
                if key != "step":
                    self._writer.add_scalar(key, value, int(row["step"]))

    # ------------------------------------------------------------------ evaluation
    def policy(self) -> SavedPolicy:
        """The current policy as a :class:`SavedPolicy` (through a temporary export)."""
        path = self.export(self.out / ".eval_policy.pt")
        return SavedPolicy(path, sigma=self.train_config.ope_sigma)

    def evaluate(self) -> dict[str, float]:
        """OPE on the test split and, if the dataset names an env, rollout returns."""
        from neurorl.offline import ope

        rng = np.random.default_rng([self.eval_seed, self.step])
        policy = self.policy()
        gamma = self.agent.config.gamma
        if self._behavior is None:
            self._behavior = ope.behavior_log_probs(
                self.test_set, self.train_set, seed=self.eval_seed
            )
        results = ope.importance_sampling_estimates(
            self.test_set,
            policy.log_prob,
            self._behavior,
            gamma,
            rng,
            n_bootstrap=200,
            policy=policy.label(stochastic=True),
            warn=False,  # logged instead: eval/ope_reliable
        )
        out: dict[str, float] = {}
        for name in ("wis", "wpdis"):
            out[f"eval/{name}"] = results[name].estimate
        out["eval/ess"] = results["wis"].ess
        # 0 when the ESS is below ope.MIN_ESS: then eval/wis and eval/wpdis rest on a few episodes
        out["eval/ope_reliable"] = float(results["wis"].reliable)
        if self.dataset.env_id is not None and self.train_config.n_eval_episodes:
            horizon = self.dataset.metadata.get("max_episode_steps")
            returns = rollout_returns(
                policy, self.dataset.env_id, self.train_config.n_eval_episodes, rng, horizon
            )
            out["eval/return"] = float(np.mean(returns))
            out["eval/return_std"] = float(np.std(returns))
        return out


def env_action_bounds(env_id: str | None) -> tuple[list[float], list[float]] | None:
    """``(low, high)`` of a Gymnasium env's finite Box action space, else None.

    None when there is no env id, the id is not registered or the space is not a finite Box.
    The trainer scales actions with these bounds when the dataset declares none.
    """
    if env_id is None:
        return None
    import gymnasium as gym

    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        return None  # e.g. the pool task's id, which is not a registered Gymnasium env
    env = gym.make(spec)
    try:
        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            return None
        low, high = np.asarray(space.low, float), np.asarray(space.high, float)
    finally:
        env.close()
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        return None
    return low.tolist(), high.tolist()


def rollout_returns(
    policy: Callable[[np.ndarray], np.ndarray],
    env_id: str,
    n_episodes: int,
    rng: np.random.Generator,
    max_episode_steps: int | None = None,
) -> list[float]:
    """Undiscounted returns of deterministic rollouts of ``policy`` (raw observations)."""
    import gymnasium as gym

    env = gym.make(env_id, max_episode_steps=max_episode_steps)
    low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
    returns = []
    for _ in range(n_episodes):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        total, done = 0.0, False
        while not done:
            action = np.clip(policy(np.asarray(obs)[None])[0], low, high)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    env.close()
    return returns


def _append_csv(path: Path, row: Mapping[str, float | int]) -> None:
    new = not path.exists()
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(row))
        if new:
            writer.writeheader()
        writer.writerow(row)


def _trim_csv(path: Path, step: int) -> None:
    """Drop rows logged after the checkpoint's step (they will be logged again)."""
    if not path.exists():
        return
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    kept = [r for r in rows if int(r["step"]) <= step]
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(kept)


class _progress:
    """A rich progress bar (or nothing), used as ``with _progress(...) as advance``."""

    def __init__(self, enabled: bool, total: int, done: int) -> None:
        self.enabled, self.total, self.done = enabled, total, done
        self._bar: Any = None

    def __enter__(self) -> Callable[[], None]:
        if not self.enabled:
            return lambda: None
        from rich.progress import Progress

        self._bar = Progress(transient=False)
        self._bar.start()
        task = self._bar.add_task("updates", total=self.total, completed=self.done)
        return lambda: self._bar.advance(task)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()
