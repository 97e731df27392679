"""What every Massi et al. (2022) figure does last: lay it out, write the PNG, free it."""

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
