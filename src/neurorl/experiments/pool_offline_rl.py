r"""``pool-offline-rl``: learning pool shots from (simulated) humans with offline RL.

Reproduces chapter 5 of the billiards report: TD3+BC and
CQL-SAC trained on the report's MDP (states: the 7 tracked variables, actions: cue angle and
impulse force, sparse terminal reward) built from the shot windows around the hitting time;
80/20 split by shot; the agent is evaluated by rolling its policy out from the test windows'
first states with the cue's equations of motion up to the hit and scoring the action at the hit
with the success metric on the cue angle (range and hard range) plus the force threshold
(Fig. 5.7), and, beyond the report, by executing that action in the shot simulator
(:mod:`neurorl.pool.shots`, standing in for the report's Unity check, Fig. 5.10). TD3+BC's
alpha is selected on validation shots held out of the training split
(:mod:`neurorl.pool_rl.selection`), then the agent is retrained on the whole training split and
evaluated once on the test split. The learned
policies are also scored by off-policy evaluation (shot-level WIS; FQE when
``neurorl.offline.ope`` provides it) next to the simulator result. Finally the report's next
step: train on the baseline blocks, continue on the rotation blocks and compare the agent's
adaptation curve with the two human groups' (linear vs exponential fits).

Units: ``part=human`` (the humans' test-set numbers and adaptation curves), ``part=agent,algo=A``
per algorithm, and ``part=adaptation,algo=A``. All of them build the same study from the run
seed (the unit streams only seed the networks and the sampling). The main experiment uses the
unperturbed shots (blocks 1-3 and the wash-out), where the success range is well defined.

Deviations (see ``docs/experiments/pool-offline-rl.md``): the default networks, step counts and
study size are smaller than the report's (500k steps, 2-4 x 32-512 units) so a run fits a
2-core machine in minutes; the report's sizes and schedule are the ``report`` preset.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd

from neurorl.analysis.pool_offline_rl import claims, plot
from neurorl.runner.registry import Experiment, register
from neurorl.runner.units import Unit

ALGORITHMS = ("td3bc", "cql")


@dataclass(frozen=True, slots=True)
class PoolOfflineRLConfig:
    """Parameters of the pool offline-RL experiment (report defaults noted per field)."""

    algo: Literal["td3bc", "cql", "both"] = "both"
    """Algorithms to train (report: TD3+BC in 2-D, then CQL-SAC in 3-D)."""
    window: int = 5
    """Window length: 5 (3 samples before the hit, 2 after) or 35 (30 before, 5 after)."""
    dims: int = 2
    """2: planar states without the vertical axis (14 features); 3: all 21 features."""
    steps: int = 4000
    """Gradient steps per algorithm (report: 500,000)."""
    data: str = ""
    """Directory (or ``.parquet``) of real recordings in the neurorl.pool layout; empty: simulate."""
    n_participants: int = 40
    """Simulated participants (report: 40)."""
    trials_per_block: int = 25
    """Simulated shots per block (report: 25; 10 blocks)."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden widths of actors and critics (report: 2-4 layers of 32-512 units)."""
    batch_size: int = 256
    """Transitions per gradient step (report: 256)."""
    learning_rate: float = 0.0
    """Learning rate of actors and critics; 0 keeps each algorithm's default (report: 1e-5)."""
    lr_decay_every: int = 0
    """Decay every learning rate by ``lr_decay`` every this many steps (report: 150,000; 0: off)."""
    lr_decay: float = 0.1
    """The decay factor (report: 0.1)."""
    tau: float = 0.0
    """Soft target-update rate; 0 keeps each algorithm's default (report, CQL: 0.001)."""
    cql_action_samples: int = 4
    """CQL sampled actions per group (report: 10; fewer keeps CPU runs short)."""
    td3bc_alpha: float = 2.5
    """TD3+BC trade-off alpha (paper: 2.5); used as given only when ``td3bc_alpha_grid`` has
    fewer than two values, otherwise replaced by the held-out selection."""
    td3bc_alpha_grid: tuple[float, ...] = (0.0, 0.2, 0.5, 2.5)
    """Alphas among which TD3+BC's is selected on validation shots held out of the training
    split (never the test split; :mod:`neurorl.pool_rl.selection`). Fewer than two values: no
    selection, ``td3bc_alpha`` is used."""
    td3bc_validation_fraction: float = 0.2
    """Share of the training shots held out (by shot, seeded from the run seed) to select alpha."""
    td3bc_selection_steps: int = 0
    """Gradient steps of each selection run on the fit part (0: the experiment's ``steps``, the
    default; a smaller value shortens the selection when ``steps`` is large)."""
    fqe_steps: int = 1500
    """Gradient steps of fitted Q evaluation (0: skip FQE)."""
    failure_reward: float = 0.0
    """Terminal reward of a failed shot (0; -1 for the report's 'learning from failure')."""
    state_scaler: Literal["standard", "minmax"] = "standard"
    """State normalisation fitted on the training split (report: minmax)."""
    range_quantiles: tuple[float, float] = (0.05, 0.95)
    """Quantiles of the successful training shots' cue angle that bound the success range."""
    hard_quantiles: tuple[float, float] = (0.30, 0.70)
    """Quantiles bounding the hard range."""
    force_quantile: float = 0.02
    """Quantile of the successful shots' force at the hit used as the force threshold."""
    eval_every: int = 500
    """Steps between evaluations during training (Fig. 5.10)."""
    n_eval_shots: int = 200
    """Test shots executed in the simulator at each evaluation during training (all at the end)."""
    ope_target_sigma: float = 0.1
    """SD (in [-1, 1] action units) of the Gaussian surrogate of the agent used by WIS."""
    adaptation_algo: Literal["td3bc", "cql", "none"] = "td3bc"
    """Algorithm of the baseline -> rotation continuation ('none': skip)."""
    adaptation_steps: int = 3000
    """Steps of continued training on the rotation blocks."""
    adaptation_points: int = 15
    """Evaluations along the continued training (the agent's adaptation curve)."""

    def __post_init__(self) -> None:
        if self.algo not in (*ALGORITHMS, "both"):
            raise ValueError(f"algo must be td3bc, cql or both, got {self.algo!r}")
        if self.window not in (5, 35):
            raise ValueError(f"window must be 5 or 35 (the report's windows), got {self.window}")
        if self.dims not in (2, 3):
            raise ValueError(f"dims must be 2 or 3, got {self.dims}")
        positive = (
            "steps",
            "n_participants",
            "trials_per_block",
            "batch_size",
            "cql_action_samples",
            "n_eval_shots",
            "adaptation_points",
        )
        for name in positive:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.hidden or any(h < 1 for h in self.hidden):
            raise ValueError(f"hidden must be positive widths, got {self.hidden}")
        if self.learning_rate < 0 or self.tau < 0 or self.tau > 1 or not 0 < self.lr_decay <= 1:
            raise ValueError("need learning_rate >= 0, 0 <= tau <= 1 and 0 < lr_decay <= 1")
        if self.eval_every < 1 or self.adaptation_steps < self.adaptation_points:
            raise ValueError("need eval_every >= 1 and adaptation_steps >= adaptation_points")
        if self.td3bc_alpha < 0 or self.fqe_steps < 0 or self.td3bc_selection_steps < 0:
            raise ValueError("td3bc_alpha, fqe_steps and td3bc_selection_steps must be >= 0")
        if any(a < 0 for a in self.td3bc_alpha_grid):
            raise ValueError(f"td3bc_alpha_grid values must be >= 0, got {self.td3bc_alpha_grid}")
        if not 0 < self.td3bc_validation_fraction < 1:
            raise ValueError(
                f"td3bc_validation_fraction must be in (0, 1), got {self.td3bc_validation_fraction}"
            )
        if self.ope_target_sigma <= 0:
            raise ValueError(f"ope_target_sigma must be > 0, got {self.ope_target_sigma}")

    @property
    def selects_td3bc_alpha(self) -> bool:
        """Whether TD3+BC's alpha is selected on held-out training shots."""
        return len(self.td3bc_alpha_grid) >= 2

    @property
    def algorithms(self) -> tuple[str, ...]:
        """The algorithms to train."""
        return ALGORITHMS if self.algo == "both" else (self.algo,)


REPORT = PoolOfflineRLConfig(
    steps=500_000,
    hidden=(256, 256, 256),
    learning_rate=1e-5,
    lr_decay_every=150_000,
    tau=1e-3,
    cql_action_samples=10,
    td3bc_alpha=2.5,
    td3bc_alpha_grid=(),
    fqe_steps=20_000,
    state_scaler="minmax",
    eval_every=25_000,
    adaptation_steps=100_000,
    adaptation_points=30,
)
"""The report's network sizes and schedule (§4, §5.2): for a machine with a GPU or days of CPU.

TD3+BC uses the paper's alpha = 2.5 without selection here (a 4-value selection would add four
500k-step trainings); ``--set td3bc_alpha_grid=...`` turns it back on."""


def units(config: PoolOfflineRLConfig) -> list[Unit]:
    """The human reference, one unit per algorithm, and the adaptation continuation."""
    out = [Unit.of(part="human")]
    out += [Unit.of(part="agent", algo=a) for a in config.algorithms]
    if config.adaptation_algo != "none":
        out.append(Unit.of(part="adaptation", algo=config.adaptation_algo))
    return out


def run_unit(
    config: PoolOfflineRLConfig, unit: Unit, seed_seq: np.random.SeedSequence
) -> dict[str, pd.DataFrame]:
    """Run one unit; the study is built from the run seed (``seed_seq.entropy``) alone."""
    from neurorl.pool_rl import experiment_parts as parts

    run_seed = int(seed_seq.entropy) if isinstance(seed_seq.entropy, int) else 0
    study = parts.build_study(config, run_seed)
    unit_seed = int(seed_seq.generate_state(1)[0])
    part = unit["part"]
    if part == "human":
        return parts.human_tables(config, study)
    if part == "agent":
        return parts.agent_tables(config, study, str(unit["algo"]), unit_seed, run_seed)
    if part == "adaptation":
        return parts.adaptation_tables(config, study, str(unit["algo"]), unit_seed, run_seed)
    raise ValueError(f"unknown unit part {part!r} in {unit.unit_id}")


def _quick(config: PoolOfflineRLConfig) -> PoolOfflineRLConfig:
    return dataclasses.replace(
        config,
        n_participants=4,
        trials_per_block=10,
        steps=60,
        hidden=(16, 16),
        batch_size=64,
        eval_every=30,
        n_eval_shots=20,
        cql_action_samples=2,
        fqe_steps=50,
        adaptation_steps=40,
        adaptation_points=4,
        td3bc_alpha_grid=(0.2, 2.5),
        td3bc_selection_steps=60,
    )


EXPERIMENT = register(
    Experiment(
        name="pool-offline-rl",
        description="Offline RL (TD3+BC, CQL-SAC) on simulated or recorded pool shots (billiards report ch. 5)",
        config_type=PoolOfflineRLConfig,
        units=units,
        run_unit=run_unit,
        plot=plot,
        presets={"paper": PoolOfflineRLConfig(), "report": REPORT},
        quick=_quick,
        cli_aliases={
            "algo": "algo",
            "window": "window",
            "dims": "dims",
            "steps": "steps",
            "data": "data",
        },
        claims=claims,
        reproductions=("billiards",),
        order=20,
    )
)
