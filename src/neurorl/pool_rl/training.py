"""Driving an offline algorithm of :mod:`neurorl.offline` with logged losses and evaluations.

The algorithms (``TD3BC``, ``CQL``) expose ``update(batch) -> dict[str, float]`` (metric names
``train/actor_loss``, ``train/critic_loss``, ...) and their optimisers as attributes; this loop
samples mini-batches, applies the report's learning-rate schedule (x0.1 every 150k steps, §5.2)
when asked, averages the losses over logging intervals (Figs 5.1, 5.3, 5.5) and calls an
evaluation hook every ``eval_every`` steps (Fig. 5.10).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pandas as pd

OPTIMIZER_NAMES = ("actor_optimizer", "critic_optimizer", "temperature_optimizer")
"""Optimiser attributes of the offline algorithms that the learning-rate schedule decays."""


class OfflineAlgorithm(Protocol):
    """What the loop needs from ``neurorl.offline.td3_bc.TD3BC`` / ``neurorl.offline.cql.CQL``."""

    def update(self, batch: Any) -> dict[str, float]:
        """One gradient step; returns namespaced floats."""


class BatchSource(Protocol):
    """``neurorl.offline.sampler.TransitionSampler``."""

    def sample(self, batch_size: int) -> Any:
        """A uniform mini-batch."""


@dataclass(frozen=True, slots=True)
class Schedule:
    """Training length, logging and the learning-rate decay."""

    n_steps: int
    """Gradient steps (report: 500,000)."""
    batch_size: int = 256
    """Transitions per step (report: 256)."""
    log_every: int = 50
    """Steps averaged into one loss row."""
    eval_every: int = 500
    """Steps between evaluations (0: only at the end)."""
    lr_decay_every: int = 0
    """Multiply every learning rate by ``lr_decay`` every this many steps (report: 150,000; 0: off)."""
    lr_decay: float = 0.1
    """The decay factor (report: 0.1)."""

    def __post_init__(self) -> None:
        if self.n_steps < 1 or self.batch_size < 1 or self.log_every < 1:
            raise ValueError(
                f"Schedule: n_steps, batch_size and log_every must be >= 1, got {self}"
            )
        if self.eval_every < 0 or self.lr_decay_every < 0 or not 0 < self.lr_decay <= 1:
            raise ValueError(
                f"Schedule: need eval_every, lr_decay_every >= 0 and 0 < lr_decay <= 1, got {self}"
            )


def decay_learning_rates(algorithm: Any, factor: float) -> None:
    """Multiply the learning rate of every optimiser of ``algorithm`` by ``factor``."""
    for name in OPTIMIZER_NAMES:
        optimizer = getattr(algorithm, name, None)
        if optimizer is None:
            continue
        for group in optimizer.param_groups:
            group["lr"] *= factor


def train(
    algorithm: OfflineAlgorithm,
    sampler: BatchSource,
    schedule: Schedule,
    evaluate: Callable[[int], dict[str, float]] | None = None,
    start_step: int = 0,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run ``schedule.n_steps`` updates; return ``(losses, evaluations)`` tables.

    ``losses`` has one row per logging interval: ``step`` (the interval's last step) and the
    interval mean of every metric (e.g. ``actor_loss``, ``critic_loss``). ``evaluations`` has
    one row per call of ``evaluate(step)`` (also at step ``start_step`` before any update and
    after the last one). ``start_step`` offsets the step counter (continued training).
    """
    loss_rows: list[dict[str, float]] = []
    eval_rows: list[dict[str, float]] = []
    if evaluate is not None:
        eval_rows.append({"step": float(start_step), **evaluate(start_step)})
    window: dict[str, list[float]] = {}
    for i in range(1, schedule.n_steps + 1):
        metrics = algorithm.update(sampler.sample(schedule.batch_size))
        for key, value in metrics.items():
            window.setdefault(key.removeprefix("train/"), []).append(value)
        step = start_step + i
        if i % schedule.log_every == 0 or i == schedule.n_steps:
            loss_rows.append(
                {"step": float(step), **{k: float(np.mean(v)) for k, v in window.items()}}
            )
            window = {}
        if schedule.lr_decay_every and i % schedule.lr_decay_every == 0:
            decay_learning_rates(algorithm, schedule.lr_decay)
        due = schedule.eval_every and i % schedule.eval_every == 0
        if evaluate is not None and (due or i == schedule.n_steps):
            eval_rows.append({"step": float(step), **evaluate(step)})
    return pd.DataFrame(loss_rows), pd.DataFrame(eval_rows).drop_duplicates("step", keep="last")
