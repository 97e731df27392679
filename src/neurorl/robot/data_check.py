"""Check a whole data folder with the loaders the experiments use, before any work starts.

:func:`check_data_folder` reads every file of :data:`neurorl.data.BUNDLED` with the loader that
the experiments use for it, so a malformed file is refused with the loader's error
(``file:line: problem``) and a missing one with the list of what is missing. ``neurorl data
check [DIR]`` calls it on ``$NEURORL_DATA``, the bundled copy or a given folder.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from neurorl.data import BUNDLED, DataDirError, data_root, missing_files
from neurorl.envs.tabular import MDPValidationError
from neurorl.envs.tmaze import load_tmaze
from neurorl.robot.formats import (
    RobotDataError,
    load_state_coords,
    load_transition_counts,
    load_transition_table,
    load_voronoi_centres,
)
from neurorl.robot.maps import load_ros_map, read_pgm
from neurorl.robot.real_arena import (
    load_cell_radius,
    load_goal_changes,
    load_key_states,
    load_pose_log,
    load_realistic_world,
)
from neurorl.robot.worlds import CIRCULAR_N_STATES, circular_maze, realistic_world

_REAL = "combining_MB_MF_replay"
_REAL_N_STATES = 38
"""States of the real arena (``realisticWorld``): the key states and goals must lie below it."""

LOADERS: dict[str, Callable[[Path], object]] = {
    "RLwithReplay/tmaze_mdp_derived.json": load_tmaze,
    "Massi2022/transitions.txt": load_transition_counts,
    "Massi2022/transitions_stochastic.txt": lambda p: load_transition_table(
        p, n_states=CIRCULAR_N_STATES
    ),
    "Massi2022/transitions_deterministic.txt": lambda p: load_transition_table(
        p, n_states=CIRCULAR_N_STATES
    ),
    "Massi2022/state_coords_derived.csv": load_state_coords,
    "Massi2022/map1.pgm": read_pgm,
    f"{_REAL}/realisticWorld": load_realistic_world,
    f"{_REAL}/keyStates.txt": lambda p: load_key_states(p, n_states=_REAL_N_STATES),
    f"{_REAL}/Goals.txt": lambda p: load_goal_changes(p, n_states=_REAL_N_STATES),
    f"{_REAL}/mapDataPath/mymap.yaml": load_ros_map,
    f"{_REAL}/mapDataPath/voronoiCenters_exp.dat": load_voronoi_centres,
    f"{_REAL}/mapDataPath/param_exp0.txt": load_cell_radius,
    f"{_REAL}/mapDataPath/poseCell_log20180615-112601.dat": load_pose_log,
}
"""Bundled file -> the loader that checks it. Files without a loader here (``parameters.txt``:
documentation only; ``mymap.pgm``: read through ``mymap.yaml``) are checked for presence."""


def _circular_worlds(path: Path) -> None:
    for world in ("deterministic", "stochastic"):
        circular_maze(world, data_dir=path.parent)


def _real_arena_world(path: Path) -> None:
    realistic_world(data_dir=path.parent)


WORLD_CHECKS: dict[str, Callable[[Path], None]] = {
    "Massi2022/transitions.txt": _circular_worlds,
    f"{_REAL}/realisticWorld": _real_arena_world,
}
"""File -> the build of the MDPs the experiments make from it. A file that every loader accepts
can still make an invalid MDP (a state left without allowed actions); the build's error then
names that file."""


def check_file(root: Path, relative: str) -> None:
    """Load one bundled file of ``root`` with its loader, then build the MDPs made from it.

    Raises:
        RobotDataError / ValueError: the loader's error (``file:line: problem``), or an
            :class:`~neurorl.envs.tabular.MDPValidationError` of the build, re-raised as a
            RobotDataError naming the file.
    """
    path = Path(root) / relative
    loader = LOADERS.get(relative)
    if loader is not None:
        loader(path)
    build = WORLD_CHECKS.get(relative)
    if build is not None:
        try:
            build(path)
        except RobotDataError:
            raise
        except (MDPValidationError, ValueError) as exc:
            raise RobotDataError(
                path, None, f"the MDP built from this file is invalid: {exc}"
            ) from exc


def check_experiment_data(experiment: str, root: Path | None = None) -> list[str]:
    """Check the data files that ``experiment`` reads (``used_by`` in :data:`~neurorl.data.BUNDLED`).

    ``neurorl run`` calls it before the first unit starts, so that a malformed file is refused
    once, with its name and line, rather than by every unit after the work was spread out.

    Args:
        experiment: a registered experiment's name.
        root: the data folder (default: :func:`neurorl.data.data_root`, i.e. ``$NEURORL_DATA``
            or the bundled copy).

    Returns:
        The checked paths (empty for an experiment that reads no bundled data).
    """
    used = [entry.path for entry in BUNDLED if experiment in entry.used_by]
    if not used:
        return []
    folder = data_root() if root is None else Path(root)
    for relative in used:
        check_file(folder, relative)
    return used


def check_data_folder(root: Path) -> list[str]:
    """Load every data file of ``root``; return the checked paths, or raise on the first problem.

    Raises:
        DataDirError: a bundled file is missing from ``root`` (all missing files are named).
        RobotDataError / ValueError: a file is malformed (the loader names the file and line).
    """
    root = Path(root)
    if not root.is_dir():
        raise DataDirError(f"data folder {root} is not a directory")
    missing = missing_files(root)
    if missing:
        raise DataDirError(f"data folder {root} is incomplete: it lacks {', '.join(missing)}")
    checked = []
    for entry in BUNDLED:
        check_file(root, entry.path)
        checked.append(entry.path)
    return checked
