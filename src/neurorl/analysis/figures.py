"""Saving figures: the one ending every neurorl figure shares (headless ``Agg`` backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.figure import Figure


def save_figure(fig: Figure, path: Path, dpi: int) -> Path:
    """``tight_layout``, save ``fig`` as ``path`` at ``dpi``, close it; return ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
