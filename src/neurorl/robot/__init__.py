"""Robot data to MDPs (Massi et al. 2022, sections 3.1.2 and 4.1).

Stable public API (other packages import from here):

Loaders (:mod:`neurorl.robot.formats`, :mod:`neurorl.robot.real_arena`,
:mod:`neurorl.robot.maps`), each raising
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
``circular_maze_map``, ``realistic_world_map``, and ``mdp_from_counts`` for one's own data.

Decomposition (:mod:`neurorl.robot.decomposition`): ``decompose(points, radius)`` ->
:class:`StateDecomposition`, ``voronoi_assign``, ``counts_from_states``,
``counts_from_positions``. Simulated robot (:mod:`neurorl.robot.simulator`):
:class:`DiffDriveConfig`, :class:`DiffDriveRobot`, ``explore``, ``simulate_robot_data``.
Figures (:mod:`neurorl.robot.drawing`, imported on demand since it loads matplotlib):
``draw_voronoi_map``, ``draw_state_path``.
"""

from __future__ import annotations

from neurorl.robot.decomposition import (
    CIRCULAR_CREATION_DISTANCE,
    REALISTIC_CREATION_DISTANCE,
    StateDecomposition,
    counts_from_positions,
    counts_from_states,
    decompose,
    voronoi_assign,
)
from neurorl.robot.formats import (
    RobotDataError,
    TransitionCounts,
    load_state_coords,
    load_transition_counts,
    load_transition_table,
    load_voronoi_centres,
)
from neurorl.robot.maps import (
    OccupancyMap,
    circular_arena_map,
    circular_maze_map,
    load_ros_map,
    read_pgm,
    realistic_world_map,
)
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
from neurorl.robot.real_arena import (
    GoalChange,
    KeyStates,
    PoseLog,
    load_cell_radius,
    load_goal_changes,
    load_key_states,
    load_pose_log,
    load_realistic_world,
)
from neurorl.robot.simulator import (
    DiffDriveConfig,
    DiffDriveRobot,
    Exploration,
    SimulatedRobotData,
    explore,
    simulate_robot_data,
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
    circular_maze_transition,
    mdp_from_counts,
    realistic_world,
)

__all__ = [
    "CIRCULAR_CREATION_DISTANCE",
    "CIRCULAR_GOALS",
    "CIRCULAR_N_STATES",
    "CIRCULAR_START",
    "CIRCULAR_SWITCH_TRIAL",
    "REALISTIC_CREATION_DISTANCE",
    "REALISTIC_N_STATES",
    "DiffDriveConfig",
    "DiffDriveRobot",
    "Exploration",
    "GoalChange",
    "KeyStates",
    "OccupancyMap",
    "PoseLog",
    "RobotDataError",
    "RobotMDP",
    "SimulatedRobotData",
    "StateDecomposition",
    "TieRule",
    "TransitionCounts",
    "allowed_actions_from_counts",
    "circular_arena_map",
    "circular_maze",
    "circular_maze_counts",
    "circular_maze_map",
    "circular_maze_transition",
    "counts_from_positions",
    "counts_from_states",
    "crop_counts",
    "decompose",
    "deterministic_transition",
    "explore",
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
    "mdp_from_counts",
    "most_likely_successor",
    "outcome_entropy",
    "read_pgm",
    "realistic_world",
    "realistic_world_map",
    "simulate_robot_data",
    "state_entropy",
    "tied_pairs",
    "transition_from_counts",
    "voronoi_assign",
]
