"""``selftest``: a tiny experiment that checks a set-up (local workers, a Dask cluster).

Each unit draws numbers from its own seeded stream and, optionally, sleeps or raises, so that
``neurorl run selftest --scheduler tcp://HOST:8786`` shows within seconds whether a cluster runs
neurorl units, returns bit-identical tables to a serial run, and reports failing units. The test
suite uses it to check scheduling independence, resumption after a kill and failure reporting.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from neurorl.runner.registry import Experiment, register
from neurorl.runner.results import ResultsDir
from neurorl.runner.units import Unit


@dataclass(frozen=True, slots=True)
class SelfTestConfig:
    """Parameters of the self-test."""

    n_units: int = 8
    """Number of independent units."""
    draws_per_unit: int = 100
    """Random numbers drawn (and summed into a random walk) per unit."""
    seconds_per_unit: float = 0.0
    """Sleep per unit, to make runs long enough to interrupt."""
    fail_units: tuple[int, ...] = ()
    """Indices of units that raise on purpose."""

    def __post_init__(self) -> None:
        if self.n_units < 1 or self.draws_per_unit < 1 or self.seconds_per_unit < 0:
            raise ValueError("need n_units >= 1, draws_per_unit >= 1, seconds_per_unit >= 0")


def units(config: SelfTestConfig) -> list[Unit]:
    """``n_units`` units named by index."""
    return [Unit.of(index=i) for i in range(config.n_units)]


def run_unit(
    config: SelfTestConfig, unit: Unit, seed_seq: np.random.SeedSequence
) -> dict[str, pd.DataFrame]:
    """A seeded random walk; raises for the units listed in ``fail_units``."""
    index = int(unit["index"])
    if index in config.fail_units:
        raise RuntimeError(f"unit {index} fails on purpose (fail_units={config.fail_units})")
    time.sleep(config.seconds_per_unit)
    rng = np.random.default_rng(seed_seq)
    steps = rng.normal(size=config.draws_per_unit)
    return {
        "walks": pd.DataFrame(
            {"index": index, "step": np.arange(config.draws_per_unit), "value": np.cumsum(steps)}
        )
    }


def plot(results: ResultsDir) -> list[Path]:
    """The random walks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = results.table("walks")
    fig, ax = plt.subplots(figsize=(6, 4))
    for index, group in table.groupby("index"):
        ax.plot(group["step"], group["value"], lw=1, label=str(index))
    ax.set(xlabel="step", ylabel="random walk", title="selftest: one walk per unit")
    path = results.figures_dir / "selftest.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return [path]


EXPERIMENT = register(
    Experiment(
        name="selftest",
        description="Seeded random walks: checks workers, a Dask cluster, resume and failure reports",
        config_type=SelfTestConfig,
        units=units,
        run_unit=run_unit,
        plot=plot,
        cli_aliases={"units": "n_units"},
    )
)
