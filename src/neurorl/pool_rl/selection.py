r"""Held-out selection of the TD3+BC trade-off :math:`\alpha` (no test shot is ever used).

TD3+BC (Fujimoto & Gu, 2021) maximises
:math:`\lambda Q(s, \pi(s)) - (\pi(s) - a)^2` with :math:`\lambda = \alpha / \frac{1}{N}\sum |Q(s_i, a_i)|`;
the paper's :math:`\alpha = 2.5` was tuned on dense-reward locomotion tasks. On the pool shots
(sparse 0/1 terminal reward) the right trade-off is data-dependent, so it is *selected* here:

1. the unperturbed **training** shots are split by shot (trial) into a fit part and a
   validation part (``validation_fraction``, default 20 %), with a permutation seeded from the
   run seed (the test shots are never looked at);
2. one TD3+BC agent per :math:`\alpha` of the grid is trained on the fit part for
   ``steps`` gradient steps (states and actions normalised with the fit part's statistics);
3. each agent is rolled out from the validation shots' first states and scored with the same
   success metric as the test (cue angle at the hit in the success range and force above the
   threshold; the criterion is fitted on the successful training shots, as for the test);
4. the :math:`\alpha` with the highest validation success rate wins (ties: the first in grid
   order). The caller retrains on the full training split with it and evaluates once on the
   test split.

Everything is seeded from the run seed alone, so every unit that needs the selected value
(the agent unit and the adaptation unit) computes the same selection; a per-process cache
avoids doing the work twice in one process.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from neurorl.offline import OfflineDataset
from neurorl.pool_rl.components import Evaluator, criterion, new_agent, schedule
from neurorl.pool_rl.config import PoolOfflineRLConfig
from neurorl.pool_rl.study import StudyData, WindowArrays, select
from neurorl.pool_rl.training import train

SELECTION_STREAM = 0x7D3BC
"""Mixed into the run seed so the selection's streams differ from the study's and the units'."""


@dataclass(frozen=True, slots=True)
class AlphaSelection:
    """The outcome of the held-out selection."""

    alpha: float
    """The selected trade-off (arg-max of ``table.validation_success_rate``, first on ties)."""
    table: pd.DataFrame
    """One row per grid value: alpha, validation_success_rate, n_fit_shots,
    n_validation_shots, steps."""
    validation_shots: tuple[tuple[int, int, int], ...]
    """(participant, block, trial) of every validation shot (all of them training shots)."""


def shot_keys(data: OfflineDataset) -> list[tuple[int, int, int]]:
    """(participant, block, trial) of every episode, the identity of a shot."""
    return [
        (int(ep.metadata["participant"]), int(ep.metadata["block"]), int(ep.metadata["trial"]))
        for ep in data.episodes
    ]


def validation_split(
    train: OfflineDataset, fraction: float, seed: int
) -> tuple[OfflineDataset, OfflineDataset]:
    """Split the training shots into (fit, validation) by shot with a seeded permutation.

    Args:
        train: The training shots (every episode must carry ``split == "train"``).
        fraction: Share of the shots held out for validation, in (0, 1).
        seed: Seed of the permutation (derived from the run seed by the caller).

    Raises:
        ValueError: If ``train`` holds a non-training shot, or either part would be empty.
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"validation fraction must be in (0, 1), got {fraction}")
    tags = {ep.metadata.get("split") for ep in train.episodes}
    if tags != {"train"}:
        raise ValueError(f"validation_split needs training shots only, got split tags {tags}")
    n = len(train.episodes)
    n_validation = round(fraction * n)
    if not 1 <= n_validation < n:
        raise ValueError(
            f"validation fraction {fraction} of {n} training shots leaves an empty part"
        )
    order = np.random.default_rng(seed).permutation(n)
    validation = np.sort(order[:n_validation])
    fit = np.sort(order[n_validation:])
    return train.subset(fit.tolist()), train.subset(validation.tolist())


def selection_seeds(run_seed: int) -> tuple[int, int]:
    """(split seed, network seed) of the selection, from the run seed alone."""
    split_seq, net_seq = np.random.SeedSequence((run_seed, SELECTION_STREAM)).spawn(2)
    return int(split_seq.generate_state(1)[0]), int(net_seq.generate_state(1)[0])


def validation_success(
    config: PoolOfflineRLConfig,
    study: StudyData,
    fit: OfflineDataset,
    validation: Evaluator,
    seed: int,
) -> float:
    """Train TD3+BC with ``config`` on ``fit``; its metric success rate on ``validation``."""
    agent, sampler = new_agent(config, study, "td3bc", fit, seed)
    steps = config.td3bc_selection_steps or config.steps
    train(agent.algorithm, sampler, schedule(config, steps, steps))
    result = validation.rollout(agent)
    theta, force = result.hit_actions[:, 0], result.hit_actions[:, 1]
    hits: NDArray[np.bool_] = validation.crit.success(theta, force)
    return float(hits.mean())


_CACHE: dict[tuple[Any, int, str], AlphaSelection] = {}


def select_td3bc_alpha(
    config: PoolOfflineRLConfig, study: StudyData, run_seed: int
) -> AlphaSelection:
    """Select ``td3bc_alpha`` from ``config.td3bc_alpha_grid`` on held-out training shots."""
    key = (config, run_seed, study.mdp.split_unit)  # each split selects on its own training shots
    if key in _CACHE:
        return _CACHE[key]
    training = select(study.dataset, "train", unperturbed=True)
    split_seed, net_seed = selection_seeds(run_seed)
    fit, validation = validation_split(training, config.td3bc_validation_fraction, split_seed)
    windows = WindowArrays.of(validation)
    evaluator = Evaluator(study, windows, criterion(config, study), 0, net_seed)
    rows = []
    for alpha in config.td3bc_alpha_grid:
        candidate = dataclasses.replace(config, td3bc_alpha=float(alpha))
        rows.append(
            {
                "alpha": float(alpha),
                "validation_success_rate": validation_success(
                    candidate, study, fit, evaluator, net_seed % 2**31
                ),
                "n_fit_shots": len(fit.episodes),
                "n_validation_shots": len(validation.episodes),
                "steps": config.td3bc_selection_steps or config.steps,
            }
        )
    table = pd.DataFrame(rows)
    best = int(np.argmax(table["validation_success_rate"].to_numpy()))  # first max on ties
    out = AlphaSelection(float(table["alpha"].iloc[best]), table, tuple(shot_keys(validation)))
    if len(_CACHE) >= 2:  # two selections in memory (one per split unit)
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = out
    return out
