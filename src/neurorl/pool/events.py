r"""The event-driven billiards engine: ball motion, event times and event resolution (numpy only).

:func:`simulate` moves balls on a :class:`~neurorl.pool.table.Table` from one event to the next
and gives every ball's trajectory, fast enough to simulate a whole 40 x 250 shot study in seconds.
It works in the table plane, in the tracker's world coordinates ``(x, z)``.

Physics (the standard cue-sport model, e.g. Leckie & Greenspan 2005, also used by pooltool; the
cue strike that starts a shot is in :mod:`neurorl.pool.shots`):

* **Spin**: :math:`q = R\,(\omega_y, -\omega_x)` (table-plane axes x, y; z up) is the *rolling
  velocity* of the spin (the contact point moves at :math:`u = v - q`; rolling without slipping
  is :math:`q = v`).
* **Sliding** (:math:`u \ne 0`): :math:`\dot v = -\mu_s g \hat u`,
  :math:`\dot q = \tfrac52 \mu_s g \hat u`, hence :math:`\dot u = -\tfrac72\mu_s g\hat u`: the
  direction :math:`\hat u` is constant and sliding ends after :math:`\tau_s = 2|u|/(7\mu_s g)`.
* **Rolling** (:math:`u = 0`): :math:`\dot v = -\mu_r g \hat v` until rest after
  :math:`\tau_r = |v|/(\mu_r g)`.
* **Ball-ball** (equal masses, restitution :math:`e_b`): the normal velocity components become
  :math:`v_{1n}' = \tfrac{1-e_b}2 v_{1n} + \tfrac{1+e_b}2 v_{2n}` and symmetrically. With a
  frictionless contact (:math:`\mu_b = 0`), tangential components and spins are kept, and with
  :math:`e_b = 1` a resting target and the cue ball leave at 90 degrees (the equal-mass rule).
  The default ball friction (speed-dependent, Alciatore's fit) adds cut-induced throw (see
  :func:`_collide`), which turns the object ball by up to about 2 degrees; it reproduces
  pooltool's object-ball directions within 0.05 degrees on the report layout.
* **Cushions** (Han 2005, as in pooltool): the nose touches the ball above its centre; the
  normal impulse with restitution :math:`e_c` and Coulomb friction :math:`\mu_c` at that
  contact change the velocity and the spin (see :func:`_bounce`).
* **Pockets** (pooltool 0.6's default geometry, :class:`~neurorl.pool.table.Table`): a ball
  bounces off the rails and the rounded jaws and facings, and is pocketed when its centre enters
  the pocket's capture circle.

Every segment of motion has constant acceleration, so each event time is a root of a polynomial:
degree 2 for lines, degree 4 for a ball pair or a circle (closed form on straight paths). The energy
:math:`E = \sum_i \tfrac12 m |v_i|^2 + \tfrac15 m |q_i|^2` can only decrease.

Deviations from pooltool (Kiefl 2024): no side spin (vertical-axis spin is neither tracked nor
created; its effect on throw and cushion rebounds is lost), and the vertical velocity from a
cushion impulse is dropped. On a 505-shot grid concentrated on the pot boundaries of the report
layout the pot / no-pot decision agrees with pooltool 0.6 on 95.8 % of the shots
(``benchmarks/pool.py``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from neurorl.pool.table import BallPhysics, FloatArray, Table

_EPS_TIME = 1e-9
_EPS_SPEED = 1e-9
_CIRCLE = 1000  # event indices >= this refer to jaw / pocket circles

# event kinds
STRIKE, SLIDE_ROLL, ROLL_STOP, BALL_BALL, CUSHION, JAW, POCKET = (
    "strike",
    "slide_roll",
    "roll_stop",
    "ball_ball",
    "cushion",
    "jaw",
    "pocket",
)


@dataclass(frozen=True, slots=True)
class _Line:
    """A line ``normal . r = offset``; the event fires when ``normal . r`` falls below ``offset``."""

    normal: tuple[float, float]
    offset: float
    kind: str  # CUSHION or POCKET
    axis: int  # for rails: the coordinate the normal points along (-1 otherwise)
    tangent: tuple[float, float] = (0.0, 0.0)
    span: tuple[float, float] | None = None  # for facings: valid range of tangent . r
    centre: tuple[float, float] = (0.0, 0.0)  # for facings: the segment's middle
    half_length: float = math.inf  # for facings: half the segment's length


def _lines(table: Table, radius: float) -> tuple[_Line, ...]:
    """Rails and pocket facings for ball centres, then far drop lines (a ball past them fell in)."""
    t = table
    rails = (
        _Line((1.0, 0.0), t.x_min + radius, CUSHION, 0),
        _Line((-1.0, 0.0), -(t.x_max - radius), CUSHION, 0),
        _Line((0.0, 1.0), t.z_min + radius, CUSHION, 1),
        _Line((0.0, -1.0), -(t.z_max - radius), CUSHION, 1),
    )
    facings = []
    for start, end, normal in t.facings():
        direction = (end - start) / float(np.hypot(*(end - start)))
        facings.append(
            _Line(
                (float(normal[0]), float(normal[1])),
                float(normal @ start) + radius,
                CUSHION,
                -1,
                (float(direction[0]), float(direction[1])),
                (float(direction @ start), float(direction @ end)),
                (float(start[0] + end[0]) / 2, float(start[1] + end[1]) / 2),
                float(np.hypot(*(end - start))) / 2,
            )
        )
    margin = 0.2  # beyond every pocket's capture circle
    drops = tuple(_Line(r.normal, r.offset - radius - margin, POCKET, -1) for r in rails)
    return rails + tuple(facings) + drops


@dataclass(frozen=True, slots=True)
class _Geometry:
    """Everything a ball centre can meet on a table, computed once per (table, radius)."""

    lines: tuple[_Line, ...]
    circles: FloatArray  # (n_jaws + n_pockets, 3): x, z, contact distance of the centre
    n_jaws: int


@functools.lru_cache(maxsize=32)
def _geometry(table: Table, radius: float) -> _Geometry:
    jaws = [(x, z, radius + r) for x, z, r in table.jaws()]
    pockets = list(table.pocket_circles())
    return _Geometry(_lines(table, radius), np.array(jaws + pockets, dtype=np.float64), len(jaws))


def _circle_time(
    ball: _Ball, acc: FloatArray, circles: FloatArray, horizon: float
) -> tuple[float, int]:
    """First time the centre reaches one of ``circles`` (x, z, contact) from outside, and which.

    Straight segments (acceleration parallel to the velocity: rolling, and sliding without a
    curve) use closed forms along the path; curved ones solve the quartic per circle.
    """
    offset = circles[:, :2] - ball.pos
    contact = circles[:, 2]
    dist = np.hypot(offset[:, 0], offset[:, 1])
    speed = math.hypot(ball.vel[0], ball.vel[1])
    accel = math.hypot(acc[0], acc[1])
    reach = speed * horizon + 0.5 * accel * horizon * horizon
    near = np.flatnonzero((dist > contact) & (dist - contact <= reach))
    if near.size == 0 or speed < _EPS_SPEED:
        return math.inf, -1
    curl = abs(ball.vel[0] * acc[1] - ball.vel[1] * acc[0])
    if curl > 1e-9 * speed * max(accel, 1e-12):
        curved = [_contact_time(offset[k], -ball.vel, -acc, horizon, contact[k]) for k in near]
        first = int(np.argmin(curved))
        return curved[first], int(near[first])
    unit = ball.vel / speed
    along = offset[near] @ unit
    miss2 = dist[near] ** 2 - along**2
    inside = contact[near] ** 2 - miss2
    arc = along - np.sqrt(np.clip(inside, 0.0, None))
    accel_along = float(acc @ unit)
    with np.errstate(invalid="ignore", divide="ignore"):
        if abs(accel_along) < 1e-12:
            times = arc / speed
        else:
            # s(t) = speed t + a t^2 / 2 reaches arc at the smaller positive root
            disc = speed * speed + 2.0 * accel_along * arc
            times = (-speed + np.sqrt(disc)) / accel_along
    valid = (inside > 0) & (arc > 0) & np.isfinite(times) & (times > _EPS_TIME) & (times <= horizon)
    if not valid.any():
        return math.inf, -1
    best = int(np.argmin(np.where(valid, times, np.inf)))
    return float(times[best]), int(near[best])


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
            at_x, at_z = x + vx * t + 0.5 * ax * t * t, z + vz * t + 0.5 * az * t * t
            if line.span is not None:
                where = line.tangent[0] * at_x + line.tangent[1] * at_z
                if not line.span[0] <= where <= line.span[1]:
                    continue
            elif any(
                lo <= where <= hi
                for where in ((at_z if line.axis == 0 else at_x),)
                for lo, hi in table.mouth_intervals(line.axis)
            ):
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


def _contact_time(
    d: FloatArray, w: FloatArray, a: FloatArray, horizon: float, contact: float
) -> float:
    """First time ``|d + w t + a t^2 / 2|`` falls to ``contact`` while closing (inf if none)."""
    speed, accel = math.hypot(w[0], w[1]), math.hypot(a[0], a[1])
    reach = speed * horizon + 0.5 * accel * horizon * horizon
    gap = math.hypot(d[0], d[1]) - contact
    if gap > reach or (gap <= 0 and float(d @ w) >= 0):
        return math.inf
    if speed > _EPS_SPEED and abs(w[0] * a[1] - w[1] * a[0]) <= 1e-9 * speed * max(accel, 1e-12):
        return _straight_contact_time(d, w, a, horizon, contact, speed)
    coeffs = [
        0.25 * float(a @ a),
        float(w @ a),
        float(w @ w) + float(d @ a),
        2.0 * float(d @ w),
        float(d @ d) - contact * contact,
    ]
    return _first_root(coeffs, horizon)


def _straight_contact_time(
    d: FloatArray, w: FloatArray, a: FloatArray, horizon: float, contact: float, speed: float
) -> float:
    """:func:`_contact_time` when ``a`` is parallel to ``w``: a straight path, closed form.

    With ``d(t) = d + u s(t)``, ``s = |w| t + (a.u) t^2 / 2``: first solve ``|d + u s| = contact``
    for the arc ``s``, then ``s(t) = s`` for ``t``.
    """
    unit = w / speed
    along = -float(d @ unit)  # arc length at the closest approach
    inside = contact * contact - (float(d @ d) - along * along)
    if inside <= 0:
        return math.inf
    arc = along - math.sqrt(inside)
    if arc <= 0:
        return math.inf
    accel_along = float(a @ unit)
    if abs(accel_along) < 1e-12:
        t = arc / speed
    else:
        disc = speed * speed + 2.0 * accel_along * arc
        if disc < 0:
            return math.inf
        t = (-speed + math.sqrt(disc)) / accel_along
    return t if _EPS_TIME < t <= horizon else math.inf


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
    geometry = _geometry(table, physics.radius)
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
        dt, kind, i, j = _next_event(balls, motions, geometry, table, physics, t_max - now)
        if kind == "":
            break
        now += dt
        for k, b in enumerate(balls):
            _advance(b, motions[k], dt, physics)
            acc, remaining, ending = motions[k]
            motions[k] = (acc, remaining - dt, ending)
        if kind == BALL_BALL:
            contact = contact or (now, *((balls[i].pos + balls[j].pos) * 0.5))
        changed = _apply_event(balls, kind, i, j, geometry, physics)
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
    geometry: _Geometry,
    table: Table,
    physics: BallPhysics,
    horizon: float,
) -> tuple[float, str, int, int]:
    """The earliest event: (time from now, kind, ball, other ball / line / circle index)."""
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
        horizon_i = min(best[0], duration)
        reach = (
            math.hypot(kin[2], kin[3]) * horizon_i + 0.5 * math.hypot(kin[4], kin[5]) * horizon_i**2
        )
        for k, line in enumerate(geometry.lines):
            if (
                line.span is not None
                and math.hypot(kin[0] - line.centre[0], kin[1] - line.centre[1])
                > line.half_length + physics.radius + reach
            ):
                continue  # a pocket facing out of reach
            t = _line_time(kin, line, min(best[0], duration), table, physics.radius)
            if t < best[0]:
                best = (t, line.kind, i, k)
        t, k = _circle_time(b, acc, geometry.circles, min(best[0], duration))
        if t < best[0]:
            # circle index k: a jaw, or the capture circle of pocket k - n_jaws
            best = (t, JAW if k < geometry.n_jaws else POCKET, i, _CIRCLE + k)
    for i in range(len(balls)):
        for j in range(i + 1, len(balls)):
            bi, bj = balls[i], balls[j]
            if bi.pocket >= 0 or bj.pocket >= 0:
                continue
            if motions[i][1] == math.inf and motions[j][1] == math.inf:
                continue
            horizon_ij = min(best[0], motions[i][1], motions[j][1])
            t = _contact_time(
                bj.pos - bi.pos,
                bj.vel - bi.vel,
                motions[j][0] - motions[i][0],
                horizon_ij,
                2.0 * physics.radius,
            )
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
    geometry: _Geometry,
    physics: BallPhysics,
) -> list[int]:
    """Change the state at an event; returns the balls whose motion changed."""
    ball = balls[i]
    if kind == SLIDE_ROLL:
        ball.spin = ball.vel.copy()
    elif kind == ROLL_STOP:
        ball.vel, ball.spin = np.zeros(2), np.zeros(2)
    elif kind == CUSHION:
        _bounce(ball, np.array(geometry.lines[j].normal), physics)
    elif kind == JAW:
        normal = ball.pos - geometry.circles[j - _CIRCLE, :2]
        _bounce(ball, normal / float(np.hypot(*normal)), physics)
    elif kind == POCKET:
        if j >= _CIRCLE:
            ball.pocket = j - _CIRCLE - geometry.n_jaws
        else:  # past a far drop line (cannot happen on a closed table): the nearest pocket
            centres = geometry.circles[geometry.n_jaws :, :2]
            ball.pocket = int(np.argmin(np.hypot(*(centres - ball.pos).T)))
        ball.vel, ball.spin = np.zeros(2), np.zeros(2)
    elif kind == BALL_BALL:
        _collide(ball, balls[j], physics)
        return [i, j]
    return [i]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """3-D cross product (numpy's is slow on single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _bounce(ball: _Ball, normal: FloatArray, physics: BallPhysics) -> None:
    r"""Cushion (or jaw) rebound with the contact above the centre (Han 2005, as in pooltool).

    The cushion nose at height :math:`h` touches the ball at :math:`c = R(n\cos\theta +
    \hat z\sin\theta)`, :math:`\sin\theta = h/R - 1` (``n``: horizontal, into the cushion).
    The normal impulse is :math:`P = (1 + e_c)\, m\, v\cdot\hat c`; friction opposes the
    contact slip :math:`s = v + \omega \times c` with
    :math:`J = \min(\mu_c P, \tfrac27 m |s_t|)`. Velocity and horizontal spin are updated
    from both impulses; the vertical velocity (absorbed by the cloth) and the side spin are
    dropped, so the energy can only decrease.
    """
    radius = physics.radius
    sin_t = physics.cushion_height / radius - 1.0
    cos_t = math.sqrt(1.0 - sin_t * sin_t)
    contact_dir = np.array([-normal[0] * cos_t, -normal[1] * cos_t, sin_t])
    contact = radius * contact_dir
    vel = np.array([ball.vel[0], ball.vel[1], 0.0])
    omega = np.array([-ball.spin[1] / radius, ball.spin[0] / radius, 0.0])
    approach = float(vel @ contact_dir)
    if approach <= 0.0:
        return
    impulse = -(1.0 + physics.e_cushion) * approach * contact_dir  # per unit mass
    slip = vel + _cross(omega, contact)
    slip_t = slip - float(slip @ contact_dir) * contact_dir
    slip_speed = float(np.linalg.norm(slip_t))
    if slip_speed > _EPS_SPEED and physics.mu_cushion > 0:
        friction = min(physics.mu_cushion * (1.0 + physics.e_cushion) * approach, slip_speed / 3.5)
        impulse = impulse - friction * slip_t / slip_speed
    vel = vel + impulse
    omega = omega + _cross(contact, impulse) / (0.4 * radius * radius)
    ball.vel = vel[:2].copy()
    ball.spin = np.array([radius * omega[1], -radius * omega[0]])


def _collide(ball: _Ball, other: _Ball, physics: BallPhysics) -> None:
    r"""Equal-mass collision: restitution along the line of centres, then cut-induced throw.

    The contact slips at :math:`s = v_t - \hat z\,(q_1 + q_2)\cdot n` (tangential relative
    velocity plus the vertical slip of the top/back spins). Friction :math:`\mu_b` gives the
    tangential impulse :math:`J = \min(\mu_b J_n, m|s|/7)` against :math:`s` (7/m: the
    slip change per unit impulse of two solid spheres); only its horizontal part is applied, the
    side spin it creates and the vertical impulse are neglected (energy can only decrease).
    """
    normal = other.pos - ball.pos
    normal /= float(np.hypot(*normal))
    v1n, v2n = float(ball.vel @ normal), float(other.vel @ normal)
    e = physics.e_ball
    relative = ball.vel - other.vel
    tangential = relative - float(relative @ normal) * normal
    ball.vel = ball.vel + (0.5 * (1 - e) * v1n + 0.5 * (1 + e) * v2n - v1n) * normal
    other.vel = other.vel + (0.5 * (1 + e) * v1n + 0.5 * (1 - e) * v2n - v2n) * normal
    other.moved = True
    vertical_slip = -float((ball.spin + other.spin) @ normal)
    slip = math.sqrt(float(tangential @ tangential) + vertical_slip**2)
    a, b, c = physics.ball_friction
    mu = a + b * math.exp(-c * slip)
    if mu == 0.0 or slip < _EPS_SPEED:
        return
    normal_impulse_per_mass = 0.5 * (1 + e) * (v1n - v2n)
    friction = min(mu * normal_impulse_per_mass, slip / 7.0)
    change = friction * tangential / slip
    ball.vel = ball.vel - change
    other.vel = other.vel + change
