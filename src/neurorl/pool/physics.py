r"""A compact event-driven billiards shot engine (numpy only).

The engine decides whether a shot pockets the target ball and gives every ball's trajectory, fast
enough to simulate a whole 40 x 250 shot study in seconds. It works in the table plane, in the
tracker's world coordinates ``(x, z)`` (metres; the vertical axis ``y`` is added by the recorder).

Physics (the standard cue-sport model, e.g. Leckie & Greenspan 2005, also used by pooltool):

* **Cue strike** (tip on the ball's vertical axis at height :math:`bR` above the centre, cue mass
  :math:`M`, ball mass :math:`m`, cue speed :math:`V_0`): the ball leaves with

  .. math:: v_0 = \frac{2 V_0}{1 + m/M + \tfrac52 b^2}, \qquad q_0 = \tfrac52 b\, v_0,

  where :math:`q = R\,(\omega_z', -\omega_x')` is the *rolling velocity* of the spin (the contact
  point moves at :math:`u = v - q`; rolling without slipping is :math:`q = v`).
* **Sliding** (:math:`u \ne 0`): :math:`\dot v = -\mu_s g \hat u`,
  :math:`\dot q = \tfrac52 \mu_s g \hat u`, hence :math:`\dot u = -\tfrac72\mu_s g\hat u`: the
  direction :math:`\hat u` is constant and sliding ends after :math:`\tau_s = 2|u|/(7\mu_s g)`.
* **Rolling** (:math:`u = 0`): :math:`\dot v = -\mu_r g \hat v` until rest after
  :math:`\tau_r = |v|/(\mu_r g)`.
* **Ball-ball** (equal masses, frictionless contact, restitution :math:`e_b`): the normal
  velocity components become :math:`v_{1n}' = \tfrac{1-e_b}2 v_{1n} + \tfrac{1+e_b}2 v_{2n}` and
  symmetrically; tangential components and spins are kept. With :math:`e_b = 1` and a resting
  target the two balls leave at 90 degrees (the equal-mass rule).
* **Cushions**: the normal velocity is reversed and scaled by :math:`e_c`; the tangential velocity
  and the spin are kept.
* **Pockets**: a cushion is absent over each pocket mouth. A ball is pocketed when its centre
  crosses a corner pocket's mouth line (45 degrees across the corner, through the jaw points) or a
  cushion-nose line (only reachable through a mouth).

Every segment of motion has constant acceleration, so each event time is a root of a polynomial:
degree 2 for lines, degree 4 for a ball pair. The energy
:math:`E = \sum_i \tfrac12 m |v_i|^2 + \tfrac15 m |q_i|^2` can only decrease.

Deviations from pooltool: no vertical (side) spin, no cushion-spin interaction, no throw, jaws are
straight cut lines rather than modelled cushion segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
_EPS_TIME = 1e-9
_EPS_SPEED = 1e-9

# event kinds
STRIKE, SLIDE_ROLL, ROLL_STOP, BALL_BALL, CUSHION, POCKET = (
    "strike",
    "slide_roll",
    "roll_stop",
    "ball_ball",
    "cushion",
    "pocket",
)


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

    def __post_init__(self) -> None:
        for name in ("radius", "mass", "cue_mass", "mu_slide", "mu_roll", "gravity"):
            if not getattr(self, name) > 0:
                raise ValueError(f"BallPhysics.{name} must be > 0, got {getattr(self, name)}")
        for name in ("e_ball", "e_cushion"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"BallPhysics.{name} must be in [0, 1], got {getattr(self, name)}")


@dataclass(frozen=True, slots=True)
class Table:
    """A pocket table: the cushion-nose rectangle in world ``(x, z)`` and the pocket mouths.

    The default is a 7-ft table (playing area 0.9906 x 1.9812 m, pooltool's default), long axis
    along ``z``, placed so that its ``(x_min, z_max)`` corner is the report's example corner
    position (-0.31, 0.65). Mouth widths follow WPA specifications (corner 4.5-4.625 in, side
    5-5.125 in).
    """

    x_min: float = -0.31
    """Left cushion nose (m)."""
    x_max: float = -0.31 + 0.9906
    """Right cushion nose (m)."""
    z_min: float = 0.65 - 1.9812
    """Near (head) cushion nose (m)."""
    z_max: float = 0.65
    """Far (foot) cushion nose (m)."""
    corner_mouth: float = 0.116
    """Corner pocket mouth width between the jaw points (m)."""
    side_mouth: float = 0.130
    """Side pocket mouth width (m); side pockets sit at the middle of the long (z) rails."""
    side_pockets: bool = True
    """Whether the two side pockets exist."""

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

    def mouth_intervals(self, axis: int, radius: float) -> list[tuple[float, float]]:
        """Intervals of the other coordinate where a ball centre meets no cushion (rails normal to ``axis``).

        A ball entering a corner mouth at 45 degrees clears the jaw points when its centre passes
        the mouth line at least ``radius`` from each point, i.e. within ``jaw - radius / sqrt 2``
        of the corner along each rail (free width ``corner_mouth - 2 radius``); a side pocket is
        entered straight on, with free width ``side_mouth - 2 radius``. A ball meeting a jaw
        bounces as off the rail (straight cut jaws).
        """
        lo, hi = (self.z_min, self.z_max) if axis == 0 else (self.x_min, self.x_max)
        free = self.jaw - radius / math.sqrt(2.0)
        out = [(lo - 1.0, lo + free), (hi - free, hi + 1.0)]
        if axis == 0 and self.side_pockets:
            mid = 0.5 * (lo + hi)
            half = 0.5 * self.side_mouth - radius
            out.append((mid - half, mid + half))
        return out


@dataclass(frozen=True, slots=True)
class _Line:
    """A line ``normal . r = offset``; the event fires when ``normal . r`` falls below ``offset``."""

    normal: tuple[float, float]
    offset: float
    kind: str  # CUSHION or POCKET
    axis: int  # for cushions: the coordinate the normal points along (-1 for diagonal lines)


def _lines(table: Table, radius: float) -> tuple[_Line, ...]:
    """Cushion lines for ball centres, then pocket (drop) lines."""
    t = table
    cushions = (
        _Line((1.0, 0.0), t.x_min + radius, CUSHION, 0),
        _Line((-1.0, 0.0), -(t.x_max - radius), CUSHION, 0),
        _Line((0.0, 1.0), t.z_min + radius, CUSHION, 1),
        _Line((0.0, -1.0), -(t.z_max - radius), CUSHION, 1),
    )
    noses = tuple(_Line(c.normal, c.offset - radius, POCKET, -1) for c in cushions)
    s = 1.0 / math.sqrt(2.0)
    corners = []
    for cx, cz, sx, sz in (
        (t.x_min, t.z_max, 1.0, -1.0),
        (t.x_max, t.z_max, -1.0, -1.0),
        (t.x_min, t.z_min, 1.0, 1.0),
        (t.x_max, t.z_min, -1.0, 1.0),
    ):
        normal = (sx * s, sz * s)
        corners.append(_Line(normal, normal[0] * cx + normal[1] * cz + t.jaw * s, POCKET, -1))
    return cushions + noses + tuple(corners)


@dataclass(slots=True)
class _Ball:
    """Mutable state of one ball during a simulation."""

    pos: FloatArray  # (2,)
    vel: FloatArray  # (2,)
    spin: FloatArray  # (2,) rolling velocity q of the spin
    pocket: int = -1  # pocket index once pocketed
    moved: bool = False


@dataclass(frozen=True, slots=True)
class Segment:
    """Constant-acceleration motion of one ball from ``t0``: ``r = r0 + v0 (t-t0) + a (t-t0)^2 / 2``."""

    t0: float
    """Start time (s)."""
    r0: tuple[float, float]
    """Position at t0."""
    v0: tuple[float, float]
    """Velocity at t0."""
    acc: tuple[float, float]
    """Acceleration during the segment."""
    duration: float
    """Length of the segment (s); the ball is at rest after it when it ends by stopping."""


@dataclass(frozen=True, slots=True)
class ShotResult:
    """Outcome and trajectories of one simulated shot."""

    segments: tuple[tuple[Segment, ...], ...]
    """Per ball, its motion segments in time order."""
    pocket: tuple[int, ...]
    """Per ball, the index of the pocket it fell in (``Table.pocket_centres`` order) or -1."""
    events: tuple[tuple[float, str, int, int], ...]
    """(time, kind, ball, other ball or pocket/cushion index) for every event."""
    energies: tuple[float, ...]
    """Total kinetic energy (J) just after each event (strike first)."""
    first_contact: tuple[float, float, float] | None
    """(time, x, z) of the first ball-ball contact point, or ``None``."""

    def positions(self, ball: int, times: FloatArray) -> FloatArray:
        """Positions ``(len(times), 2)`` of ``ball``; a pocketed ball stays at its drop point."""
        return self._evaluate(ball, np.asarray(times, dtype=np.float64), derivative=False)

    def velocities(self, ball: int, times: FloatArray) -> FloatArray:
        """Velocities ``(len(times), 2)`` of ``ball`` (zero before the first and after the last segment)."""
        return self._evaluate(ball, np.asarray(times, dtype=np.float64), derivative=True)

    def _evaluate(self, ball: int, times: FloatArray, derivative: bool) -> FloatArray:
        segs = self.segments[ball]
        starts = np.array([s.t0 for s in segs])
        index = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(segs) - 1)
        r0 = np.array([s.r0 for s in segs])[index]
        v0 = np.array([s.v0 for s in segs])[index]
        acc = np.array([s.acc for s in segs])[index]
        dur = np.array([s.duration for s in segs])[index]
        dt = np.clip(times - starts[index], 0.0, dur)[:, None]
        if derivative:
            vel = v0 + acc * dt
            moving = (times >= starts[0]) & (times - starts[index] < dur)
            out: FloatArray = np.where(moving[:, None], vel, 0.0)
            return out
        position: FloatArray = r0 + v0 * dt + 0.5 * acc * dt * dt
        return position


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


def energy(balls: list[_Ball], physics: BallPhysics) -> float:
    r"""Kinetic energy :math:`\sum \tfrac12 m v^2 + \tfrac12 I \omega^2`, with :math:`I\omega^2 = \tfrac25 m q^2`."""
    return sum(
        0.5 * physics.mass * float(b.vel @ b.vel) + 0.2 * physics.mass * float(b.spin @ b.spin)
        for b in balls
        if b.pocket < 0
    )


def _motion(ball: _Ball, physics: BallPhysics) -> tuple[FloatArray, float, str]:
    """Acceleration, duration and ending event of the ball's current motion segment."""
    slip = ball.vel - ball.spin
    slip_speed = math.hypot(slip[0], slip[1])
    if slip_speed > _EPS_SPEED:
        direction = slip / slip_speed
        return (
            -physics.mu_slide * physics.gravity * direction,
            2.0 * slip_speed / (7.0 * physics.mu_slide * physics.gravity),
            SLIDE_ROLL,
        )
    speed = math.hypot(ball.vel[0], ball.vel[1])
    if speed > _EPS_SPEED:
        return (
            -physics.mu_roll * physics.gravity * ball.vel / speed,
            speed / (physics.mu_roll * physics.gravity),
            ROLL_STOP,
        )
    return np.zeros(2), math.inf, ""


def _first_root(coeffs: list[float], horizon: float) -> float:
    """Smallest real root of the polynomial (highest degree first) in (eps, horizon], or inf."""
    scale = max(abs(c) for c in coeffs) or 1.0
    while coeffs and abs(coeffs[0]) <= 1e-14 * scale:
        coeffs = coeffs[1:]
    if len(coeffs) < 2:
        return math.inf
    if len(coeffs) == 2:
        roots: list[float] = [-coeffs[1] / coeffs[0]]
    elif len(coeffs) == 3:
        a, b, c = coeffs
        disc = b * b - 4 * a * c
        if disc < 0:
            return math.inf
        sq = math.sqrt(disc)
        # numerically stable pair of roots
        q = -0.5 * (b + math.copysign(sq, b))
        roots = [q / a] + ([c / q] if q != 0 else [])
    else:
        found = np.roots(coeffs)
        roots = [float(r.real) for r in found if abs(r.imag) <= 1e-7 * max(1.0, abs(r.real))]
    valid = [r for r in roots if _EPS_TIME < r <= horizon]
    return min(valid) if valid else math.inf


def _line_time(
    kin: tuple[float, float, float, float, float, float],
    line: _Line,
    horizon: float,
    table: Table,
    radius: float,
) -> float:
    """Time at which a centre with kinematics ``kin = (x, z, vx, vz, ax, az)`` crosses ``line`` outwards."""
    x, z, vx, vz, ax, az = kin
    nx, nz = line.normal
    speed = nx * vx + nz * vz
    accel = nx * ax + nz * az
    if speed >= 0 and accel >= 0:
        return math.inf
    gap = nx * x + nz * z - line.offset
    for t in _quadratic_roots(0.5 * accel, speed, gap):
        if not _EPS_TIME < t <= horizon or speed + accel * t >= 0:
            continue
        if line.kind == CUSHION:
            where = (
                (z + vz * t + 0.5 * az * t * t)
                if line.axis == 0
                else (x + vx * t + 0.5 * ax * t * t)
            )
            if any(lo <= where <= hi for lo, hi in table.mouth_intervals(line.axis, radius)):
                continue
        return t
    return math.inf


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of ``a t^2 + b t + c`` in increasing order."""
    if abs(a) < 1e-14:
        return [-c / b] if b != 0 else []
    disc = b * b - 4 * a * c
    if disc < 0:
        return []
    sq = math.sqrt(disc)
    return sorted(((-b - sq) / (2 * a), (-b + sq) / (2 * a)))


def _pair_time(
    b1: _Ball, a1: FloatArray, b2: _Ball, a2: FloatArray, horizon: float, radius: float
) -> float:
    """First time the two balls touch while approaching (inf if not within ``horizon``)."""
    d = b2.pos - b1.pos
    w = b2.vel - b1.vel
    a = a2 - a1
    reach = float(np.hypot(*w)) * horizon + 0.5 * float(np.hypot(*a)) * horizon * horizon
    gap = float(np.hypot(*d)) - 2 * radius
    if gap > reach or (gap <= 0 and float(d @ w) >= 0):
        return math.inf
    coeffs = [
        0.25 * float(a @ a),
        float(w @ a),
        float(w @ w) + float(d @ a),
        2.0 * float(d @ w),
        float(d @ d) - 4.0 * radius * radius,
    ]
    return _first_root(coeffs, horizon)


@dataclass(slots=True)
class _Recorder:
    segments: list[list[Segment]] = field(default_factory=list)
    events: list[tuple[float, str, int, int]] = field(default_factory=list)
    energies: list[float] = field(default_factory=list)

    def start(self, index: int, time: float, ball: _Ball, acc: FloatArray, duration: float) -> None:
        seg = Segment(
            time,
            (float(ball.pos[0]), float(ball.pos[1])),
            (float(ball.vel[0]), float(ball.vel[1])),
            (float(acc[0]), float(acc[1])),
            duration,
        )
        self.segments[index].append(seg)


def simulate(
    positions: FloatArray,
    velocities: FloatArray,
    spins: FloatArray | None = None,
    *,
    table: Table | None = None,
    physics: BallPhysics | None = None,
    t_max: float = 10.0,
    watch_ball: int | None = None,
    t_min: float = 0.0,
    max_events: int = 200,
) -> ShotResult:
    """Simulate balls from time 0 until all rest (or ``t_max``) and return the trajectories.

    Args:
        positions: initial centres ``(n_balls, 2)`` in world ``(x, z)``.
        velocities: initial velocities ``(n_balls, 2)``.
        spins: initial rolling velocities ``q`` of the spins (default zero: a stun/sliding start).
        table: the table (default :class:`Table`).
        physics: the constants (default :class:`BallPhysics`).
        t_max: stop at this time (s).
        watch_ball: if given, stop (after ``t_min``) once this ball is pocketed, or has moved and
            come to rest; the pot decision of a shot needs nothing more.
        t_min: never stop before this time (the recorder needs trajectories up to it).
        max_events: safety bound on the number of events.
    """
    table = table or Table()
    physics = physics or BallPhysics()
    pos = np.asarray(positions, dtype=np.float64)
    vel = np.asarray(velocities, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2 or vel.shape != pos.shape:
        raise ValueError(
            f"positions and velocities must both be (n_balls, 2), got {pos.shape} and {vel.shape}"
        )
    spin = np.zeros_like(pos) if spins is None else np.asarray(spins, dtype=np.float64)
    balls = [_Ball(pos[i].copy(), vel[i].copy(), spin[i].copy()) for i in range(len(pos))]
    for b in balls:
        b.moved = bool(np.any(b.vel != 0))
    lines = _lines(table, physics.radius)
    rec = _Recorder(segments=[[] for _ in balls])
    motions = [_motion(b, physics) for b in balls]
    for i, b in enumerate(balls):
        rec.start(i, 0.0, b, motions[i][0], motions[i][1])
    rec.events.append((0.0, STRIKE, -1, -1))
    rec.energies.append(energy(balls, physics))
    now, contact = 0.0, None
    for _ in range(max_events):
        if watch_ball is not None and now >= t_min:
            wb = balls[watch_ball]
            if wb.pocket >= 0 or (wb.moved and motions[watch_ball][1] == math.inf):
                break
        dt, kind, i, j = _next_event(balls, motions, lines, table, physics, t_max - now)
        if kind == "":
            break
        now += dt
        for k, b in enumerate(balls):
            _advance(b, motions[k], dt, physics)
            acc, remaining, ending = motions[k]
            motions[k] = (acc, remaining - dt, ending)
        if kind == BALL_BALL:
            contact = contact or (now, *((balls[i].pos + balls[j].pos) * 0.5))
        changed = _apply_event(balls, kind, i, j, lines, table, physics)
        for k in changed:
            motions[k] = (
                _motion(balls[k], physics) if balls[k].pocket < 0 else (np.zeros(2), math.inf, "")
            )
            rec.start(k, now, balls[k], motions[k][0], motions[k][1])
        rec.events.append((now, kind, i, j))
        rec.energies.append(energy(balls, physics))
    return ShotResult(
        tuple(tuple(s) for s in rec.segments),
        tuple(b.pocket for b in balls),
        tuple(rec.events),
        tuple(rec.energies),
        contact,
    )


def _next_event(
    balls: list[_Ball],
    motions: list[tuple[FloatArray, float, str]],
    lines: tuple[_Line, ...],
    table: Table,
    physics: BallPhysics,
    horizon: float,
) -> tuple[float, str, int, int]:
    """The earliest event: (time from now, kind, ball, other ball or line index)."""
    best: tuple[float, str, int, int] = (horizon, "", -1, -1)
    for i, (b, (acc, duration, ending)) in enumerate(zip(balls, motions, strict=True)):
        if b.pocket >= 0 or duration == math.inf:
            continue
        if duration < best[0]:
            best = (duration, ending, i, -1)
        kin = (
            float(b.pos[0]),
            float(b.pos[1]),
            float(b.vel[0]),
            float(b.vel[1]),
            float(acc[0]),
            float(acc[1]),
        )
        for k, line in enumerate(lines):
            t = _line_time(kin, line, min(best[0], duration), table, physics.radius)
            if t < best[0]:
                best = (t, line.kind, i, k)
    for i in range(len(balls)):
        for j in range(i + 1, len(balls)):
            bi, bj = balls[i], balls[j]
            if bi.pocket >= 0 or bj.pocket >= 0:
                continue
            if motions[i][1] == math.inf and motions[j][1] == math.inf:
                continue
            horizon_ij = min(best[0], motions[i][1], motions[j][1])
            t = _pair_time(bi, motions[i][0], bj, motions[j][0], horizon_ij, physics.radius)
            if t < best[0]:
                best = (t, BALL_BALL, i, j)
    return best


def _advance(
    ball: _Ball, motion: tuple[FloatArray, float, str], dt: float, physics: BallPhysics
) -> None:
    """Move a ball along its current segment by ``dt`` (closed form)."""
    acc, duration, ending = motion
    if ball.pocket >= 0 or duration == math.inf:
        return
    ball.pos = ball.pos + ball.vel * dt + 0.5 * acc * dt * dt
    ball.vel = ball.vel + acc * dt
    if ending == SLIDE_ROLL:
        # dq/dt = -(5/2) dv/dt during sliding
        ball.spin = ball.spin - 2.5 * acc * dt
    else:
        ball.spin = ball.vel.copy()


def _apply_event(
    balls: list[_Ball],
    kind: str,
    i: int,
    j: int,
    lines: tuple[_Line, ...],
    table: Table,
    physics: BallPhysics,
) -> list[int]:
    """Change the state at an event; returns the balls whose motion changed."""
    ball = balls[i]
    if kind == SLIDE_ROLL:
        ball.spin = ball.vel.copy()
    elif kind == ROLL_STOP:
        ball.vel, ball.spin = np.zeros(2), np.zeros(2)
    elif kind == CUSHION:
        normal = np.array(lines[j].normal)
        ball.vel = ball.vel - (1.0 + physics.e_cushion) * float(ball.vel @ normal) * normal
    elif kind == POCKET:
        centres = table.pocket_centres()
        ball.pocket = int(np.argmin(np.hypot(*(centres - ball.pos).T)))
        ball.vel, ball.spin = np.zeros(2), np.zeros(2)
    elif kind == BALL_BALL:
        other = balls[j]
        normal = other.pos - ball.pos
        normal /= float(np.hypot(*normal))
        v1n, v2n = float(ball.vel @ normal), float(other.vel @ normal)
        e = physics.e_ball
        ball.vel = ball.vel + (0.5 * (1 - e) * v1n + 0.5 * (1 + e) * v2n - v1n) * normal
        other.vel = other.vel + (0.5 * (1 + e) * v1n + 0.5 * (1 - e) * v2n - v2n) * normal
        other.moved = True
        return [i, j]
    return [i]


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
