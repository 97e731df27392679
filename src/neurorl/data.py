"""Locating the experiment data (robot transition maps, maze layouts, pose logs).

The data of the original experiments are not packaged; they are read from a data directory:
``$NEURORL_DATA`` when set, else the ``shared/data`` directory that sits beside the repository
(the layout of a development checkout and of CI). Origins and licences are in each data
folder's ``SOURCE.md``.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "NEURORL_DATA"


def data_root() -> Path:
    """The data directory (see the module docstring); raises if none is found."""
    override = os.environ.get(ENV_VAR)
    if override:
        root = Path(override)
        if not root.is_dir():
            raise FileNotFoundError(f"${ENV_VAR}={override!r} is not a directory")
        return root
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "shared" / "data"
        if candidate.is_dir():
            return candidate
        candidate = parent.parent / "shared" / "data"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"no experiment data directory found: set ${ENV_VAR} to the folder that holds "
        "Massi2022/, RLwithReplay/ and combining_MB_MF_replay/"
    )


def data_path(*parts: str) -> Path:
    """Path of a data file, e.g. ``data_path("Massi2022", "transitions.txt")``."""
    path = data_root().joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"data file {path} not found (data root: {data_root()})")
    return path
