"""The experiment data of the original studies, bundled with the package.

The Massi et al. (2022) experiments read environment data recorded or derived by the original
studies: robot transition maps, maze layouts, arena maps and a robot's pose log (about 1.6 MB).
They travel with the package, under ``neurorl/data/<folder>/``, each folder with a
``SOURCE.md`` that names the origin repository, the commit, the paper to cite, the licence
status and what was derived and how. :data:`BUNDLED` lists every file with its origin.

``$NEURORL_DATA`` overrides the bundled copy: it names a folder laid out like the bundle (the
easiest start is ``neurorl data export DIR``, then edit the copy). A folder that is given but
lacks a bundled file is refused by :func:`data_root` with the list of what is missing; a file
whose content is malformed is refused by its loader (``neurorl.robot.formats``,
``neurorl.envs.tmaze``) with the file and the line, and ``neurorl data check`` runs every loader
over a folder before any work starts.

This module is the bottom of the package: it imports nothing of neurorl.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

ENV_VAR = "NEURORL_DATA"
"""Environment variable naming a data folder that replaces the bundled one."""

_RLWR = "MehdiKhamassi/RLwithReplay @ 969ed07c (BSD-2-Clause)"
_M22 = "esther-poniatowski/Massi2022 @ 60dd820e (no licence file: reproduction only)"
_CMB = "elimas9/combining_MB_MF_replay @ 23706ba0 (no licence file: reproduction only)"


@dataclass(frozen=True)
class DataFile:
    """One bundled file: where it lies in the data folder and where it comes from."""

    path: str
    """Path inside the data folder, with ``/`` separators (``Massi2022/transitions.txt``)."""
    origin: str
    """Origin repository, commit and licence status."""
    how: str
    """``copied`` (byte for byte) or ``derived`` (generated from the origin; see SOURCE.md)."""
    content: str
    """What the file holds, in a few words."""
    used_by: tuple[str, ...]
    """Registered experiments that read it (empty: figures or documentation only)."""
    sha256: str
    """Digest of the bundled copy (checked by the tests, reported by ``neurorl data list``)."""


# fmt: off
BUNDLED: tuple[DataFile, ...] = (
    DataFile(
        "RLwithReplay/tmaze_mdp_derived.json", _RLWR, "derived",
        "multiple T-maze: 54-cell grid, 4 actions, transitions, allowed moves",
        ("massi2022-tmaze",),
        "d7473ccc4406d2896ca06cd35165bbc99557cae9c90a8c1a4e039aefecbc6f99",
    ),
    DataFile(
        "Massi2022/transitions.txt", _M22, "copied",
        "raw Gazebo transition counts (states 0-44, actions 0-7)",
        ("massi2022-circular", "massi2022-alpha-sweep"),
        "9d13d8394cbb923d543b1cbda2278b52b9b57117e25d882f038aec12233eb073",
    ),
    DataFile(
        "Massi2022/transitions_stochastic.txt", _M22, "copied",
        "counts cropped to 36 states, normalised per (s, a)",
        ("massi2022-circular", "massi2022-alpha-sweep"),
        "895e011a321a6dcf5dfdaf2c239ae665fad524064c5b7555502ed86a814db384",
    ),
    DataFile(
        "Massi2022/transitions_deterministic.txt", _M22, "copied",
        "argmax successor per (s, a) set to 1",
        ("massi2022-circular", "massi2022-alpha-sweep"),
        "b954fbc5c60f6802fad4be0bee7b8458e09c0d396ee1e1c12df055365178406e",
    ),
    DataFile(
        "Massi2022/state_coords_derived.csv", _M22, "derived",
        "Voronoi cell centres of the 36 states (metres)",
        ("massi2022-circular",),
        "13266e2c517e3a49170ddebfc2cea413550a9fd5b7bd670c156db26bc049a61e",
    ),
    DataFile(
        "Massi2022/map1.pgm", _M22, "copied",
        "occupancy image of the circular arena (figure background)",
        ("massi2022-circular",),
        "7c30105ee2f906869cb4e9a2d067202d3ef9a2f84bd5c6f28c0101d4fb3a485a",
    ),
    DataFile(
        "combining_MB_MF_replay/realisticWorld", _CMB, "copied",
        "transition counts of the real robot: 38 states x 8 actions",
        ("massi2022-hybrid",),
        "e26f8fd813b8d88e941328f0b869c80b97c4531581a1be2b8e0f5e323efe58d6",
    ),
    DataFile(
        "combining_MB_MF_replay/keyStates.txt", _CMB, "copied",
        "departure states and the goal",
        ("massi2022-hybrid",),
        "fb59c21c2c555dd6027defbd34f719efdeea5453a389044fc656e4caaaa30807",
    ),
    DataFile(
        "combining_MB_MF_replay/Goals.txt", _CMB, "copied",
        "the goal moves to state 34 at action 1601",
        ("massi2022-hybrid",),
        "a0c3128f20130fc927b78ce1719a60494d04b0f5320eae58360004dedecdb397",
    ),
    DataFile(
        "combining_MB_MF_replay/parameters.txt", _CMB, "copied",
        "the original expert parameters (documentation)",
        (),
        "cdad2ad473d6be4f8b3b74973c961f527216510a1860184e6e8d2b3ee2df7f44",
    ),
    DataFile(
        "combining_MB_MF_replay/mapDataPath/mymap.pgm", _CMB, "copied",
        "SLAM occupancy grid of the real arena",
        ("massi2022-hybrid",),
        "33a5e26253e126835121d7200c4133d2dcb35d4ed141292c0e6a5a1c9b61df7a",
    ),
    DataFile(
        "combining_MB_MF_replay/mapDataPath/mymap.yaml", _CMB, "copied",
        "ROS map_server georeferencing of mymap.pgm",
        ("massi2022-hybrid",),
        "89f975f775470629777da048289fc5354732de4defc8ce5a7c63a241af03ff7a",
    ),
    DataFile(
        "combining_MB_MF_replay/mapDataPath/voronoiCenters_exp.dat", _CMB, "copied",
        "centres of the 38 state cells (metres)",
        ("massi2022-hybrid",),
        "9f79fcbb8fc91a7014b484ecaa7214a28798c02a2f43995df331be07738cc1f7",
    ),
    DataFile(
        "combining_MB_MF_replay/mapDataPath/param_exp0.txt", _CMB, "copied",
        "state-cell radius used when discretising",
        (),
        "7ff7a4ff7f3057ba30423cc2aeeb119b13368a654d26af6f04b2e9616e006a8e",
    ),
    DataFile(
        "combining_MB_MF_replay/mapDataPath/poseCell_log20180615-112601.dat", _CMB, "copied",
        "pose log of the real robot's exploration (2018-06-15)",
        (),
        "e6406d430812ac52dd12a451d0103eda15df69f5e8080c34407ea97119fb9ebf",
    ),
)
# fmt: on

NOTES: tuple[str, ...] = (
    "README.md",
    "RLwithReplay/SOURCE.md",
    "Massi2022/SOURCE.md",
    "combining_MB_MF_replay/SOURCE.md",
)
"""Provenance and licence notes that travel with the data (and with every export)."""


class DataDirError(FileNotFoundError):
    """A data folder is missing, incomplete, or lacks a requested file."""


def bundled_root() -> Path:
    """The folder of the bundled data inside the installed package."""
    root = resources.files(__name__)
    if not isinstance(root, Path):  # a zipped install: resources are not plain files
        raise DataDirError(
            "neurorl is installed in a form whose data are not plain files (a zip); "
            f"install it unzipped, or set ${ENV_VAR} to a copy of the data"
        )
    return root


def missing_files(root: Path) -> list[str]:
    """The bundled files that ``root`` lacks (paths relative to the data folder)."""
    return [f.path for f in BUNDLED if not (root / f.path).is_file()]


def data_root() -> Path:
    """The data folder: ``$NEURORL_DATA`` when set (checked complete), else the bundled copy."""
    override = os.environ.get(ENV_VAR)
    if not override:
        return bundled_root()
    root = Path(override)
    if not root.is_dir():
        raise DataDirError(f"${ENV_VAR}={override!r} is not a directory")
    missing = missing_files(root)
    if missing:
        raise DataDirError(
            f"${ENV_VAR}={override!r} is incomplete: it lacks {', '.join(missing)} "
            "(start from `neurorl data export DIR`, which writes a complete copy)"
        )
    return root


def data_path(*parts: str) -> Path:
    """Path of a data file, e.g. ``data_path("Massi2022", "transitions.txt")``."""
    root = data_root()
    path = root.joinpath(*parts)
    if not path.exists():
        raise DataDirError(f"data file {path} not found (data folder: {root})")
    return path


def data_folder(name: str, data_dir: Path | str | None = None) -> Path:
    """The folder of data set ``name``: ``data_dir`` when given, else the data folder's own.

    ``data_dir`` is laid out like the bundled ``name`` folder (a user's own robot data); without
    it the folder comes from :func:`data_path` (bundled, or ``$NEURORL_DATA``).
    """
    return Path(data_dir) if data_dir is not None else data_path(name)


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def export_data(destination: Path, *, overwrite: bool = False) -> list[Path]:
    """Copy the bundled data and their provenance notes to ``destination``; return the files.

    The copy is a complete data folder: point ``$NEURORL_DATA`` at it after editing. An
    existing non-empty ``destination`` is refused unless ``overwrite`` is true. Each file is
    written under a temporary name and renamed, so an interrupted export leaves no partial file.
    """
    destination = Path(destination)
    if destination.exists() and any(destination.iterdir()) and not overwrite:
        raise FileExistsError(
            f"{destination} exists and is not empty; choose another folder or pass --overwrite"
        )
    source = bundled_root()
    written: list[Path] = []
    for relative in [f.path for f in BUNDLED] + list(NOTES):
        target = destination / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(target.name + ".partial")
        shutil.copyfile(source / relative, partial)
        partial.replace(target)
        written.append(target)
    return written
