"""What the Massi et al. (2022) analyses share: agent names, labels, colours, config, saving."""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from neurorl.analysis.figures import save_figure
from neurorl.runner.results import ResultsDir

__all__ = [
    "AGENT_COLOURS",
    "AGENT_LABELS",
    "AGENT_ORDER",
    "AGENT_SHORT",
    "agents_present",
    "run_config",
    "save_figure",
]

FloatArray = NDArray[np.float64]

AGENT_ORDER = ("mf-no-replay", "mf-backward", "mf-shuffled", "mb-prioritized-sweeping")
AGENT_LABELS = {
    "mf-no-replay": "MF no replay",
    "mf-backward": "MF backward replay",
    "mf-shuffled": "MF shuffled replay",
    "mb-prioritized-sweeping": "MB prioritized sweeping",
}
AGENT_SHORT = {
    "mf-no-replay": "none",
    "mf-backward": "backward",
    "mf-shuffled": "shuffled",
    "mb-prioritized-sweeping": "PS",
}
AGENT_COLOURS = {
    "mf-no-replay": "tab:grey",
    "mf-backward": "tab:blue",
    "mf-shuffled": "tab:orange",
    "mb-prioritized-sweeping": "tab:green",
}
ClaimDict = dict[str, Any]


def agents_present(table: pd.DataFrame) -> list[str]:
    """The agents of ``table``, in the paper's order."""
    present = set(table["agent"])
    return [a for a in AGENT_ORDER if a in present]


def run_config(results: ResultsDir) -> dict[str, Any]:
    """The experiment config saved with the run (``{}`` if absent)."""
    config: dict[str, Any] = results.config().get("config", {})
    return config
