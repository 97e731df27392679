"""A one-shot Gymnasium environment over the pool shot engine (spec §7.3).

## Description
One episode is one shot at the target ball and pocket of a :class:`~neurorl.pool.table.Layout`
(default: the report's example state). The agent chooses the cue angle and the cue speed at
impact; the engine decides whether the target ball is pocketed. An optional visuomotor rotation
turns the cue-ball trajectory counter-clockwise, as in the study's perturbation blocks.

## Action Space
``Box([theta_low, speed_low], [theta_high, speed_high])``: the cue angle
``theta = atan2(cuedir_z, cuedir_x)`` in degrees (the MDP convention of :mod:`neurorl.pool.mdp`)
and the cue speed in m/s. Defaults: the ghost-ball aim +- 20 degrees, 0.2 to 4 m/s.

## Observation Space
``Box(6)``: cue-ball (x, z), target-ball (x, z) and target-pocket (x, z) positions in metres.

## Starting State
The layout, optionally with the balls jittered uniformly by ``position_jitter`` metres.

## Rewards
``"binary"``: 1 if the target ball is pocketed, else 0 (the report's sparse reward).
``"graded"``: additionally ``-|error| / 90`` on a miss, where ``error`` is the target-ball launch
direction minus the direction to the pocket in degrees (-1 when the target is not hit); spec §7.1
recommends it because a binary reward is almost always 0 for a learner.

## Episode End
After the one shot (``terminated=True``).

## Arguments
``layout``, ``rotation_deg`` (0; the study: 5), ``reward`` (binary or graded), ``position_jitter``
(0 m), ``theta_range`` (20 degrees around the ghost-ball aim), ``speed_range`` ((0.2, 4.0) m/s).

## Version History
* v0: first version.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from neurorl.pool.shots import shoot
from neurorl.pool.table import Layout

ObsType = NDArray[np.float32]


class PoolShotEnv(gym.Env[ObsType, NDArray[np.float32]]):
    """One pool shot per episode; see the module docstring for the spaces and rewards."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012  (gymnasium's convention)

    def __init__(
        self,
        layout: Layout | None = None,
        *,
        rotation_deg: float = 0.0,
        reward: Literal["binary", "graded"] = "binary",
        position_jitter: float = 0.0,
        theta_range: float = 20.0,
        speed_range: tuple[float, float] = (0.2, 4.0),
    ) -> None:
        if reward not in ("binary", "graded"):
            raise ValueError(f"reward must be 'binary' or 'graded', got {reward!r}")
        if position_jitter < 0 or theta_range <= 0 or not 0 <= speed_range[0] < speed_range[1]:
            raise ValueError(
                f"need position_jitter >= 0, theta_range > 0 and 0 <= speed low < high, got "
                f"{position_jitter}, {theta_range}, {speed_range}"
            )
        self.base_layout = layout or Layout()
        self.rotation_deg = rotation_deg
        self.reward_kind = reward
        self.position_jitter = position_jitter
        aim = self.base_layout.ghost_ball_angle()
        self._actions = gym.spaces.Box(
            low=np.array([aim - theta_range, speed_range[0]], dtype=np.float32),
            high=np.array([aim + theta_range, speed_range[1]], dtype=np.float32),
        )
        self.action_space = self._actions
        self.observation_space = gym.spaces.Box(-10.0, 10.0, shape=(6,), dtype=np.float32)
        self.layout = self.base_layout

    def _observation(self) -> ObsType:
        values = (*self.layout.cue_ball, *self.layout.target_ball, *self.layout.pocket_position)
        return np.array(values, dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsType, dict[str, Any]]:
        """Start a shot (jittering the balls when ``position_jitter > 0``)."""
        super().reset(seed=seed)
        self.layout = self.base_layout
        if self.position_jitter > 0:
            shift = self.np_random.uniform(-1.0, 1.0, 4) * self.position_jitter
            cue = (self.base_layout.cue_ball[0] + shift[0], self.base_layout.cue_ball[1] + shift[1])
            target = (
                self.base_layout.target_ball[0] + shift[2],
                self.base_layout.target_ball[1] + shift[3],
            )
            self.layout = replace(
                self.base_layout,
                cue_ball=(float(cue[0]), float(cue[1])),
                target_ball=(float(target[0]), float(target[1])),
            )
        return self._observation(), {"ghost_ball_angle": self.layout.ghost_ball_angle()}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[ObsType, float, bool, bool, dict[str, Any]]:
        """Shoot with ``action = (theta_deg, cue_speed)``; the episode then terminates."""
        theta, speed = (float(v) for v in np.clip(action, self._actions.low, self._actions.high))
        outcome = shoot(self.layout, theta, speed, rotation_deg=self.rotation_deg)
        reward = 1.0 if outcome.pocketed else 0.0
        if self.reward_kind == "graded" and not outcome.pocketed:
            error = outcome.target_direction_error
            reward = -1.0 if math.isnan(error) else -abs(error) / 90.0
        info = {
            "pocketed": outcome.pocketed,
            "target_hit": outcome.target_hit,
            # None when the target was not hit (nan would break equality checks of infos)
            "target_direction_error": None
            if math.isnan(outcome.target_direction_error)
            else outcome.target_direction_error,
        }
        return self._observation(), reward, True, False, info
