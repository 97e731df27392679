"""Robot data to MDPs (Massi et al. 2022, sections 3.1.2 and 4.1).

Stable public API (other packages import from here):

Loaders (:mod:`neurorl.robot.formats`, :mod:`neurorl.robot.maps`), each raising
:class:`RobotDataError` (``file:line: problem``) on malformed input:
``load_transition_counts``, ``load_transition_table``, ``load_state_coords``,
``load_realistic_world``, ``load_key_states``, ``load_goal_changes``, ``load_voronoi_centres``,
``load_pose_log``, ``load_cell_radius``, ``read_pgm``, ``load_ros_map``, ``circular_arena_map``.

Model estimation (:mod:`neurorl.robot.model`, pure functions): ``transition_from_counts``,
``crop_counts``, ``allowed_actions_from_counts``, ``forbidden_pairs``,
``deterministic_transition`` (``tie_rule="first"|"second"``), ``most_likely_successor``,
``tied_pairs``, ``outcome_entropy``, ``state_entropy`` (Eq. 5).

Worlds (:mod:`neurorl.robot.worlds`), returning :class:`RobotMDP` (a ``TabularMDP`` with
``counts``, ``state_coords``, ``entropy``): ``circular_maze(world, goal=22, ...)``,
``realistic_world(goal=None, ...)``, ``circular_maze_transition``, ``circular_maze_counts``,
``circular_maze_map``, ``realistic_world_map``.
"""

from __future__ import annotations

from neurorl.robot.formats import (
    GoalChange,
    KeyStates,
    PoseLog,
    RobotDataError,
    TransitionCounts,
    load_cell_radius,
    load_goal_changes,
    load_key_states,
    load_pose_log,
    load_realistic_world,
    load_state_coords,
    load_transition_counts,
    load_transition_table,
    load_voronoi_centres,
)
from neurorl.robot.maps import OccupancyMap, circular_arena_map, load_ros_map, read_pgm
from neurorl.robot.model import (
    TieRule,
    allowed_actions_from_counts,
    crop_counts,
    deterministic_transition,
    forbidden_pairs,
    most_likely_successor,
    outcome_entropy,
    state_entropy,
    tied_pairs,
    transition_from_counts,
)
from neurorl.robot.worlds import (
    CIRCULAR_GOALS,
    CIRCULAR_N_STATES,
    CIRCULAR_START,
    CIRCULAR_SWITCH_TRIAL,
    REALISTIC_N_STATES,
    RobotMDP,
    circular_maze,
    circular_maze_counts,
    circular_maze_map,
    circular_maze_transition,
    realistic_world,
    realistic_world_map,
)

__all__ = [
    "CIRCULAR_GOALS",
    "CIRCULAR_N_STATES",
    "CIRCULAR_START",
    "CIRCULAR_SWITCH_TRIAL",
    "REALISTIC_N_STATES",
    "GoalChange",
    "KeyStates",
    "OccupancyMap",
    "PoseLog",
    "RobotDataError",
    "RobotMDP",
    "TieRule",
    "TransitionCounts",
    "allowed_actions_from_counts",
    "circular_arena_map",
    "circular_maze",
    "circular_maze_counts",
    "circular_maze_map",
    "circular_maze_transition",
    "crop_counts",
    "deterministic_transition",
    "forbidden_pairs",
    "load_cell_radius",
    "load_goal_changes",
    "load_key_states",
    "load_pose_log",
    "load_realistic_world",
    "load_ros_map",
    "load_state_coords",
    "load_transition_counts",
    "load_transition_table",
    "load_voronoi_centres",
    "most_likely_successor",
    "outcome_entropy",
    "read_pgm",
    "realistic_world",
    "realistic_world_map",
    "state_entropy",
    "tied_pairs",
    "transition_from_counts",
]
