r"""Table geometry, ball constants and shot layouts of the billiards engine (numpy only).

Everything lives in the table plane, in the tracker's world coordinates ``(x, z)`` (metres; the
vertical axis ``y`` is added by the recorder). :class:`BallPhysics` holds the ball, cloth and
cushion constants (pooltool 0.6 / standard pool equipment), :class:`Table` the cushion-nose
rectangle and the pockets, :class:`Layout` a one-target-ball task (cue ball, target ball, target
pocket) on a table.

* **Pockets** (pooltool 0.6's default geometry, Kiefl 2024): the rails end at the jaw points;
  rounded jaws (circles) and straight facings lead into each pocket; a ball is pocketed when its
  centre enters the pocket's capture circle.
* **Cushions**: the cushion nose touches the ball at the height
  :attr:`BallPhysics.cushion_height` above the cloth, above the ball's centre (Han 2005, as in
  pooltool); the rebound itself is resolved by the engine.
* **Default table**: pooltool's 7-ft table, placed so that its ``(x_min, z_max)`` corner is the
  report's example corner (-0.31, 0.65); the default :class:`Layout` is the report's example state
  (§3.2).

The event-driven engine that moves balls on this geometry is :mod:`neurorl.pool.events`; the shot
API (strike, simulate, pot decision) is :mod:`neurorl.pool.shots`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class BallPhysics:
    """Ball, cloth and cushion constants (defaults: pooltool 0.6 / standard pool equipment)."""

    radius: float = 0.028575
    """Ball radius in metres (2.25 in pool balls)."""
    mass: float = 0.170
    """Ball mass in kg."""
    cue_mass: float = 0.567
    """Cue stick mass in kg (20 oz), used by the strike model."""
    mu_slide: float = 0.2
    """Sliding friction coefficient ball-cloth."""
    mu_roll: float = 0.01
    """Rolling resistance coefficient."""
    gravity: float = 9.81
    """Gravitational acceleration (m/s^2)."""
    e_ball: float = 0.95
    """Ball-ball coefficient of restitution (1 = elastic)."""
    e_cushion: float = 0.85
    """Cushion coefficient of restitution (normal component)."""
    ball_friction: tuple[float, float, float] = (9.951e-3, 0.108, 1.088)
    r"""Ball-ball friction :math:`\mu_b(s) = a + b\,e^{-c s}` of the contact slip speed s (m/s),
    as (a, b, c): Alciatore's fit to measured throw (TP A-14), as in pooltool; (0, 0, 0) makes
    the contact frictionless."""
    mu_cushion: float = 0.2
    """Ball-cushion friction coefficient (pooltool 0.6: 0.2; 0 = frictionless rebound)."""
    cushion_height: float = 0.64 * 2 * 0.028575
    """Height of the cushion nose above the cloth (m; pooltool 0.6: 0.64 ball diameters)."""

    def __post_init__(self) -> None:
        for name in ("radius", "mass", "cue_mass", "mu_slide", "mu_roll", "gravity"):
            if not getattr(self, name) > 0:
                raise ValueError(f"BallPhysics.{name} must be > 0, got {getattr(self, name)}")
        if self.mu_cushion < 0 or min(self.ball_friction) < 0:
            raise ValueError(
                f"BallPhysics: mu_cushion and ball_friction must be >= 0, got "
                f"{self.mu_cushion} and {self.ball_friction}"
            )
        if not self.radius <= self.cushion_height < 2 * self.radius:
            raise ValueError(
                f"BallPhysics.cushion_height must be in [radius, 2 radius), got {self.cushion_height}"
            )
        for name in ("e_ball", "e_cushion"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"BallPhysics.{name} must be in [0, 1], got {getattr(self, name)}")


@dataclass(frozen=True, slots=True)
class Table:
    """A pocket table: the cushion-nose rectangle in world ``(x, z)`` and the pocket mouths.

    The default is a 7-ft table (playing area 0.9906 x 1.9812 m, pooltool's default), long axis
    along ``z``, placed so that its ``(x_min, z_max)`` corner is the report's example corner
    position (-0.31, 0.65). The pocket geometry is pooltool 0.6's default (its corner pocket
    width 0.118 m between the jaw tips is the WPA 4.5-4.625 in corner mouth).
    """

    x_min: float = -0.31
    """Left cushion nose (m)."""
    x_max: float = -0.31 + 0.9906
    """Right cushion nose (m)."""
    z_min: float = 0.65 - 1.9812
    """Near (head) cushion nose (m)."""
    z_max: float = 0.65
    """Far (foot) cushion nose (m)."""
    corner_mouth: float = 0.1287
    """Corner mouth width between the cushion-nose ends (m): 0.091 m along each rail (pooltool)."""
    side_mouth: float = 0.1511
    """Side mouth width between the cushion-nose ends (m, pooltool); at the middle of the z rails."""
    side_pockets: bool = True
    """Whether the two side pockets exist."""
    corner_jaw_radius: float = 0.0419 / 2
    """Radius of the rounded corner jaws (m; pooltool 0.6 default)."""
    side_jaw_radius: float = 0.0159 / 2
    """Radius of the rounded side jaws (m; pooltool 0.6 default)."""
    corner_facing: tuple[float, float] = (5.3, 0.072)
    """Corner pocket facings: angle to the pocket axis (degrees, the throat narrows) and length (m)."""
    side_facing: tuple[float, float] = (7.0, 0.0441)
    """Side pocket facings: angle to the pocket axis (degrees) and length (m)."""
    corner_pocket: tuple[float, float] = (0.0417, 0.062)
    """Corner capture circle: offset of its centre outside the corner along the diagonal, radius (m)."""
    side_pocket: tuple[float, float] = (0.0685, 0.0645)
    """Side capture circle: offset of its centre behind the cushion nose, radius (m)."""

    def __post_init__(self) -> None:
        if not (self.x_max > self.x_min and self.z_max > self.z_min):
            raise ValueError(
                f"Table: empty playing area x=[{self.x_min}, {self.x_max}], z=[{self.z_min}, {self.z_max}]"
            )
        if not 0 < self.corner_mouth < min(self.width, self.length):
            raise ValueError(
                f"Table.corner_mouth must be in (0, {min(self.width, self.length)}), got {self.corner_mouth}"
            )

    @classmethod
    def nine_foot(cls, corner: tuple[float, float] = (-0.31, 0.65)) -> Table:
        """A WPA 9-ft table (2.54 x 1.27 m) with its (x_min, z_max) corner at ``corner``."""
        return cls(corner[0], corner[0] + 1.27, corner[1] - 2.54, corner[1])

    @property
    def width(self) -> float:
        """Playing width along x (m)."""
        return self.x_max - self.x_min

    @property
    def length(self) -> float:
        """Playing length along z (m)."""
        return self.z_max - self.z_min

    @property
    def jaw(self) -> float:
        """Distance from a corner along each rail to a corner jaw point (mouth / sqrt 2)."""
        return self.corner_mouth / math.sqrt(2.0)

    def pocket_centres(self) -> FloatArray:
        """Pocket reference points ``(n_pockets, 2)``: 4 corners (x_min z_max first), then sides."""
        pts = [
            (self.x_min, self.z_max),
            (self.x_max, self.z_max),
            (self.x_min, self.z_min),
            (self.x_max, self.z_min),
        ]
        if self.side_pockets:
            mid = 0.5 * (self.z_min + self.z_max)
            pts += [(self.x_min, mid), (self.x_max, mid)]
        return np.array(pts, dtype=np.float64)

    def mouth_intervals(self, axis: int) -> list[tuple[float, float]]:
        """Intervals of the other coordinate with no rail, on the rails normal to ``axis``.

        A rail's cushion nose ends at the jaw points; beyond them the rounded jaws
        (:meth:`jaws`) take over.
        """
        lo, hi = (self.z_min, self.z_max) if axis == 0 else (self.x_min, self.x_max)
        out = [(lo - 1.0, lo + self.jaw), (hi - self.jaw, hi + 1.0)]
        if axis == 0 and self.side_pockets:
            mid = 0.5 * (lo + hi)
            out.append((mid - 0.5 * self.side_mouth, mid + 0.5 * self.side_mouth))
        return out

    def jaws(self) -> tuple[tuple[float, float, float], ...]:
        """Rounded jaws as circles ``(x, z, radius)``, tangent to the rail at each jaw point.

        Each circle touches the cushion nose line at the jaw point and lies outside the playing
        area (pooltool 0.6's jaw geometry: corner jaw radius 0.0419/2 m, side 0.0159/2 m).
        """
        out = []
        r = self.corner_jaw_radius
        for cx, cz, sx, sz in (
            (self.x_min, self.z_max, 1.0, -1.0),
            (self.x_max, self.z_max, -1.0, -1.0),
            (self.x_min, self.z_min, 1.0, 1.0),
            (self.x_max, self.z_min, -1.0, 1.0),
        ):
            out.append((cx + sx * self.jaw, cz - sz * r, r))
            out.append((cx - sx * r, cz + sz * self.jaw, r))
        if self.side_pockets:
            r = self.side_jaw_radius
            mid = 0.5 * (self.z_min + self.z_max)
            for x, sx in ((self.x_min, 1.0), (self.x_max, -1.0)):
                for dz in (-0.5 * self.side_mouth, 0.5 * self.side_mouth):
                    out.append((x - sx * r, mid + dz, r))
        return tuple(out)

    def facings(self) -> tuple[tuple[FloatArray, FloatArray, FloatArray], ...]:
        """Pocket facings as ``(start, end, normal)``: straight from each jaw into the pocket.

        ``normal`` points into the throat (the side balls come from); the facing starts where it
        touches its jaw circle. Same order as :meth:`jaws`.
        """
        out = []
        for (x, z, r), axis in zip(self.jaws(), self._jaw_axes(), strict=True):
            # axis: unit vector from the jaw into the pocket, rotated towards the throat
            direction, normal = axis
            start = np.array([x, z]) + r * normal
            length = self.corner_facing[1] if r == self.corner_jaw_radius else self.side_facing[1]
            out.append((start, start + length * direction, normal))
        return tuple(out)

    def _jaw_axes(self) -> list[tuple[FloatArray, FloatArray]]:
        """Per jaw: (facing direction, throat normal)."""
        out = []
        corner = math.radians(self.corner_facing[0])
        for sx, sz in ((1.0, -1.0), (-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)):
            outward = -np.array([sx, sz]) / math.sqrt(2.0)
            for along in (np.array([sx, 0.0]), np.array([0.0, sz])):
                # the facings converge: the outward diagonal turned away from the jaw's side
                towards_jaw = along - (along @ outward) * outward
                towards_jaw /= float(np.hypot(*towards_jaw))
                direction = math.cos(corner) * outward - math.sin(corner) * towards_jaw
                normal = -math.cos(corner) * towards_jaw - math.sin(corner) * outward
                out.append((direction, normal))
        if self.side_pockets:
            side = math.radians(self.side_facing[0])
            for sx in (1.0, -1.0):
                for sz in (-1.0, 1.0):  # the jaw below, then above the middle
                    outward = np.array([-sx, 0.0])
                    to_mid = np.array([0.0, -sz])
                    direction = math.cos(side) * outward + math.sin(side) * to_mid
                    normal = -outward * math.sin(side) + to_mid * math.cos(side)
                    out.append((direction, normal))
        return out

    def pocket_circles(self) -> tuple[tuple[float, float, float], ...]:
        """Capture circles ``(x, z, radius)``: a ball whose centre enters one is pocketed."""
        offset, radius = self.corner_pocket
        d = offset / math.sqrt(2.0)
        out = [
            (self.x_min - d, self.z_max + d, radius),
            (self.x_max + d, self.z_max + d, radius),
            (self.x_min - d, self.z_min - d, radius),
            (self.x_max + d, self.z_min - d, radius),
        ]
        if self.side_pockets:
            offset, radius = self.side_pocket
            mid = 0.5 * (self.z_min + self.z_max)
            out += [(self.x_min - offset, mid, radius), (self.x_max + offset, mid, radius)]
        return tuple(out)


@dataclass(frozen=True, slots=True)
class Layout:
    """A one-target-ball task: cue ball, target ball and the target pocket (world x, z).

    The default is the report's example state (§3.2 table): cue ball (0.04, -0.32), target ball
    (-0.21, 0.54), corner (-0.31, 0.65), the ``(x_min, z_max)`` corner of the default table.
    """

    cue_ball: tuple[float, float] = (0.04, -0.32)
    """Cue-ball centre (m)."""
    target_ball: tuple[float, float] = (-0.21, 0.54)
    """Target-ball centre (m)."""
    pocket: int = 0
    """Index of the target pocket in ``Table.pocket_centres()`` (0: the x_min/z_max corner)."""
    table: Table = field(default_factory=Table)
    """The table."""
    physics: BallPhysics = field(default_factory=BallPhysics)
    """Ball and cloth constants."""

    def __post_init__(self) -> None:
        n_pockets = len(self.table.pocket_centres())
        if not 0 <= self.pocket < n_pockets:
            raise ValueError(f"Layout.pocket must be in [0, {n_pockets}), got {self.pocket}")
        r = self.physics.radius
        for name in ("cue_ball", "target_ball"):
            x, z = getattr(self, name)
            t = self.table
            if not (t.x_min + r <= x <= t.x_max - r and t.z_min + r <= z <= t.z_max - r):
                raise ValueError(f"Layout.{name}={getattr(self, name)} is not on the table")
        if math.dist(self.cue_ball, self.target_ball) < 2 * r:
            raise ValueError("Layout: cue ball and target ball overlap")

    @property
    def pocket_position(self) -> tuple[float, float]:
        """The target pocket's reference point (the corner of the cushion noses)."""
        x, z = self.table.pocket_centres()[self.pocket]
        return float(x), float(z)

    def ghost_ball_angle(self) -> float:
        """Aim angle (degrees from +x towards +z) at the ghost-ball point: target - 2R (pocket dir)."""
        target = np.array(self.target_ball)
        to_pocket = np.array(self.pocket_position) - target
        ghost = target - 2 * self.physics.radius * to_pocket / float(np.hypot(*to_pocket))
        d = ghost - np.array(self.cue_ball)
        return math.degrees(math.atan2(d[1], d[0]))
