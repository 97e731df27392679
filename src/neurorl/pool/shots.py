r"""The shot API: a cue strike, its simulation and the pot decision (numpy only).

:func:`shoot` strikes the cue ball of a :class:`~neurorl.pool.table.Layout`, runs the event-driven
engine (:func:`neurorl.pool.events.simulate`) and reports a :class:`ShotOutcome`;
:func:`execute_action` is the agents' entry point (issue 10).

* **Cue strike** (the standard cue-sport model, e.g. Leckie & Greenspan 2005, also used by
  pooltool; tip on the ball's vertical axis at height :math:`bR` above the centre, cue mass
  :math:`M`, ball mass :math:`m`, cue speed :math:`V_0`): the ball leaves with

  .. math:: v_0 = \frac{2 V_0}{1 + m/M + \tfrac52 b^2}, \qquad q_0 = \tfrac52 b\, v_0,

  where :math:`q = R\,(\omega_y, -\omega_x)` (table-plane axes x, y; z up) is the *rolling
  velocity* of the spin (the contact point moves at :math:`u = v - q`; rolling without slipping
  is :math:`q = v`).
* **Perturbation**: the study's visuomotor rotation turns the virtual cue-ball trajectory
  relative to the cue direction (``rotation_deg``).
* **Outcome** (spec §7.1): the pot decision plus a graded error, the target ball's launch
  direction minus the direction to the pocket.

On a 505-shot grid concentrated on the pot boundaries of the report layout the pot / no-pot
decision agrees with pooltool 0.6 (Kiefl 2024) on 95.8 % of the shots (``benchmarks/pool.py``;
the engine's deviations from pooltool are listed in :mod:`neurorl.pool.events`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from neurorl.pool.events import ShotResult, simulate
from neurorl.pool.table import BallPhysics, FloatArray, Layout


def strike(
    cue_speed: float, angle_deg: float, physics: BallPhysics, follow: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """Ball velocity and spin after a cue strike (see the module docstring).

    Args:
        cue_speed: cue stick speed at impact, :math:`V_0` (m/s).
        angle_deg: direction of the ball in the table plane, degrees from +x towards +z.
        physics: the constants.
        follow: tip height above the centre in ball radii (:math:`b`, + top spin, - draw).
    """
    if cue_speed < 0:
        raise ValueError(f"cue_speed must be >= 0, got {cue_speed}")
    if abs(follow) >= 1.0:
        raise ValueError(f"follow must be in (-1, 1), got {follow}")
    mass_ratio = physics.mass / physics.cue_mass
    speed = 2.0 * cue_speed / (1.0 + mass_ratio + 2.5 * follow * follow)
    direction = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    return speed * direction, 2.5 * follow * speed * direction


@dataclass(frozen=True, slots=True)
class ShotOutcome:
    """What a shot did: the pot decision plus a graded error (spec §7.1)."""

    pocketed: bool
    """The target ball fell into the target pocket."""
    target_hit: bool
    """The cue ball touched the target ball."""
    target_direction_error: float
    """Target-ball launch direction minus the direction to the pocket (degrees; nan if not hit)."""
    result: ShotResult
    """The full trajectories."""


def shoot(
    layout: Layout,
    angle_deg: float,
    cue_speed: float,
    *,
    rotation_deg: float = 0.0,
    follow: float = 0.0,
    t_min: float = 0.0,
    t_max: float = 10.0,
) -> ShotOutcome:
    """Strike the cue ball along ``angle_deg + rotation_deg`` and simulate the shot.

    ``rotation_deg`` is the visuomotor perturbation of the study: the virtual cue-ball trajectory
    is rotated counter-clockwise (positive, towards +z from +x) relative to the cue direction.
    """
    vel, spin = strike(cue_speed, angle_deg + rotation_deg, layout.physics, follow)
    result = simulate(
        np.array([layout.cue_ball, layout.target_ball]),
        np.array([vel, [0.0, 0.0]]),
        np.array([spin, [0.0, 0.0]]),
        table=layout.table,
        physics=layout.physics,
        watch_ball=1,
        t_min=t_min,
        t_max=t_max,
    )
    hit = result.first_contact is not None
    error = math.nan
    if hit:
        launch = next(s for s in result.segments[1] if s.v0 != (0.0, 0.0))
        to_pocket = np.array(layout.pocket_position) - np.array(launch.r0)
        error = math.degrees(
            math.atan2(launch.v0[1], launch.v0[0]) - math.atan2(to_pocket[1], to_pocket[0])
        )
        error = (error + 180.0) % 360.0 - 180.0
    return ShotOutcome(result.pocket[1] == layout.pocket, hit, error, result)


def execute_action(
    layout: Layout, theta_deg: float, cue_speed: float, rotation_deg: float = 0.0
) -> bool:
    """Whether the action (cue angle ``theta_deg``, cue speed) pockets the target ball.

    The entry point for agents (issue 10): ``theta_deg`` is the MDP's cue angle
    (``atan2(cuedir_z, cuedir_x)``, see :mod:`neurorl.pool.mdp`) and ``cue_speed`` the cue's
    speed at impact in m/s.
    """
    return shoot(layout, theta_deg, cue_speed, rotation_deg=rotation_deg).pocketed
