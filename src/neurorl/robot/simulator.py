r"""A small simulated differential-drive robot in a circular arena, to make robot data of one's own.

Stands in for the Gazebo Turtlebot3 of Massi et al. (2022), section 3.1.2: the robot explores
by executing random *allocentric* actions, 8 directions of motion in the world frame. An
action ``a``

1. turns the robot in place towards heading :math:`\theta_a = \theta_0 + 2\pi a / 8`, with a
   Gaussian heading error (``heading_noise``);
2. drives it forward ``step_length`` metres with unicycle kinematics from two wheel speeds
   :math:`v_{r,l} = v (1 + \epsilon_{r,l})`, :math:`\epsilon \sim \mathcal{N}(0, \sigma_w^2)`
   drawn per action, so that the path curves (:math:`\omega = (v_r - v_l) / L`) and its length
   varies, plus a small isotropic slip at each integration step (friction);
3. stops early when the next step would bring its body into the wall (the obstacle-avoidance
   reflex that makes the real outcomes depend on where in a state an action starts).

A first exploration gives the positions from which :func:`~neurorl.robot.decomposition.decompose`
creates states; a second one (paper: 5,357 random actions) gives the transition counts.
:func:`simulate_robot_data` runs both. This is a didactic model, not a physics simulation: its
parameters are chosen so that, with r = 15 cm, an action usually leads to a neighbouring cell,
and it does not reproduce the shipped counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from neurorl.robot.decomposition import StateDecomposition, counts_from_positions, decompose

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class DiffDriveConfig:
    """Geometry and noise of the simulated robot and arena (SI units)."""

    arena_radius: float = 1.3
    """Radius of the circular arena (m); the cell centres of the Massi 2022 maze span ~1.3 m."""
    body_radius: float = 0.1
    """Radius of the robot's footprint (m); Turtlebot3 Burger: 13.8 x 17.8 cm."""
    wheel_base: float = 0.16
    """Distance between the wheels (m), Turtlebot3 Burger."""
    step_length: float = 0.3
    """Distance an action drives when nothing stops it (m), about two state radii."""
    speed: float = 0.2
    """Nominal forward speed (m/s)."""
    dt: float = 0.1
    """Integration step (s)."""
    heading_noise: float = 0.15
    """Standard deviation of the heading error after turning (rad)."""
    wheel_noise: float = 0.05
    """Relative standard deviation of each wheel's speed, drawn once per action."""
    slip_noise: float = 0.005
    """Standard deviation of the isotropic slip added at each integration step (m)."""
    direction_offset: float = 0.0
    """Heading of action 0 (rad); Massi 2022's circular maze data correspond to pi (action 0 = -x)."""
    n_directions: int = 8
    """Number of allocentric directions of motion."""

    def __post_init__(self) -> None:
        positive = ("arena_radius", "body_radius", "wheel_base", "step_length", "speed", "dt")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(
                    f"DiffDriveConfig.{name} must be positive, got {getattr(self, name)}"
                )
        for name in ("heading_noise", "wheel_noise", "slip_noise"):
            if getattr(self, name) < 0:
                raise ValueError(f"DiffDriveConfig.{name} must be >= 0, got {getattr(self, name)}")
        if self.body_radius >= self.arena_radius:
            raise ValueError("DiffDriveConfig.body_radius must be smaller than arena_radius")
        if self.n_directions < 1:
            raise ValueError(f"DiffDriveConfig.n_directions must be >= 1, got {self.n_directions}")

    @property
    def free_radius(self) -> float:
        """Largest distance of the robot's centre from the arena's centre."""
        return self.arena_radius - self.body_radius

    def direction(self, action: int) -> float:
        """Heading (rad) of action ``action``."""
        return self.direction_offset + 2.0 * math.pi * action / self.n_directions


@dataclass(frozen=True)
class Exploration:
    """What the robot did during an exploration.

    Attributes:
        starts: ``(T, 2)`` position where each action started.
        actions: ``(T,)`` the actions.
        ends: ``(T, 2)`` position where each action ended (``starts[t + 1] == ends[t]``).
        path: ``(M, 2)`` every integration step's position, from the first start on.
        stopped: ``(T,)`` whether the wall stopped the action early.
    """

    starts: FloatArray
    actions: IntArray
    ends: FloatArray
    path: FloatArray
    stopped: NDArray[np.bool_]


class DiffDriveRobot:
    """The simulated robot; all randomness comes from the generator given to :meth:`act`."""

    def __init__(
        self, config: DiffDriveConfig | None = None, start: ArrayLike = (0.0, 0.0)
    ) -> None:
        self.config = config or DiffDriveConfig()
        position = np.asarray(start, dtype=np.float64)
        if position.shape != (2,) or np.linalg.norm(position) > self.config.free_radius:
            raise ValueError(f"start {position.tolist()} is not a position inside the arena")
        self.position: FloatArray = position.copy()
        self.heading = 0.0

    def act(self, action: int, rng: np.random.Generator) -> tuple[FloatArray, bool]:
        """Execute one action; returns the sampled positions along the way and whether it stopped."""
        cfg = self.config
        if not 0 <= action < cfg.n_directions:
            raise ValueError(f"action {action} out of range [0, {cfg.n_directions})")
        self.heading = cfg.direction(action) + cfg.heading_noise * rng.standard_normal()
        right, left = cfg.speed * (1.0 + cfg.wheel_noise * rng.standard_normal(2))
        forward, turn_rate = (right + left) / 2.0, (right - left) / cfg.wheel_base
        n_steps = max(1, math.ceil(cfg.step_length / (cfg.speed * cfg.dt)))
        slips = cfg.slip_noise * rng.standard_normal((n_steps, 2))
        samples = np.empty((n_steps, 2))
        for k in range(n_steps):
            step = forward * cfg.dt * np.array([math.cos(self.heading), math.sin(self.heading)])
            candidate = self.position + step + slips[k]
            if np.linalg.norm(candidate) > cfg.free_radius:
                return samples[:k], True
            self.position = candidate
            self.heading += turn_rate * cfg.dt
            samples[k] = candidate
        return samples, False


def explore(
    n_actions: int,
    rng: np.random.Generator,
    *,
    config: DiffDriveConfig | None = None,
    start: ArrayLike = (0.0, 0.0),
    actions: ArrayLike | None = None,
) -> Exploration:
    """Random exploration: ``n_actions`` uniformly drawn actions (or the given sequence)."""
    robot = DiffDriveRobot(config, start)
    chosen = (
        rng.integers(0, robot.config.n_directions, size=n_actions)
        if actions is None
        else np.asarray(actions, dtype=np.int64)
    )
    if chosen.shape != (n_actions,):
        raise ValueError(f"actions has shape {chosen.shape}, expected ({n_actions},)")
    starts = np.empty((n_actions, 2))
    ends = np.empty((n_actions, 2))
    stopped = np.zeros(n_actions, dtype=bool)
    path = [robot.position[None, :].copy()]
    for t, action in enumerate(chosen):
        starts[t] = robot.position
        samples, stopped[t] = robot.act(int(action), rng)
        path.append(samples)
        ends[t] = robot.position
    return Exploration(starts, chosen.astype(np.int64), ends, np.concatenate(path), stopped)


@dataclass(frozen=True)
class SimulatedRobotData:
    """A decomposition and the transition counts measured on it.

    Attributes:
        decomposition: states created during the first exploration.
        counts: ``(K, A, K)`` transition counts of the second exploration.
        mapping: the first exploration.
        counting: the second exploration.
    """

    decomposition: StateDecomposition
    counts: FloatArray
    mapping: Exploration
    counting: Exploration


def simulate_robot_data(
    seed: int | np.random.SeedSequence,
    *,
    radius: float = 0.30,
    n_mapping_actions: int = 3000,
    n_counting_actions: int = 5357,
    config: DiffDriveConfig | None = None,
) -> SimulatedRobotData:
    """The paper's two-phase procedure on the simulated robot.

    Phase 1 (mapping): ``n_mapping_actions`` random actions; the positions along the way are
    decomposed with creation distance ``radius``. The paper says 15 cm, but the shipped centres
    of the circular maze are 0.30 m from their nearest neighbours, i.e. the reference test
    compared the distance with the cell *diameter*; the default 0.30 m reproduces that spacing
    (and gives about 45 states in the default arena, as many as the Gazebo robot found before
    the model was cropped to 36). Phase 2 (counting): the robot goes on
    with ``n_counting_actions`` random actions (paper: 5,357) and counts ``(s, a, s')`` on the
    Voronoi partition of phase 1's centres. The two phases use independent streams spawned from
    ``seed``.
    """
    sequence = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    mapping_rng, counting_rng = (np.random.default_rng(s) for s in sequence.spawn(2))
    cfg = config or DiffDriveConfig()
    mapping = explore(n_mapping_actions, mapping_rng, config=cfg)
    decomposition = decompose(mapping.path, radius)
    counting = explore(n_counting_actions, counting_rng, config=cfg, start=mapping.path[-1])
    counts = counts_from_positions(
        counting.starts, counting.actions, counting.ends, decomposition.centres, cfg.n_directions
    )
    return SimulatedRobotData(decomposition, counts, mapping, counting)
