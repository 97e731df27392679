r"""Autonomous state decomposition and transition counting (Massi et al. 2022, section 3.1.2).

While the robot explores, its position :math:`x_t` is compared with the centres
:math:`c_1, \dots, c_K` of the states created so far; whenever
:math:`\min_k \lVert x_t - c_k \rVert > r` a new state is created with centre :math:`x_t`
(paper: r = 15 cm in the circular maze, 35 cm in the real arena). A position then belongs to
the state of its nearest centre, a Voronoi partition of the plane. By construction

* two centres are more than ``r`` apart (a centre is only created farther than ``r`` from all
  the earlier ones), and
* every visited position is within ``r`` of some centre (else it would have become one).

Note on the radius: the shipped centres are 0.30 m (circular maze) and 0.58-0.78 m (real
arena) from their nearest neighbours, about twice the stated radii; the reference robots
evidently created a state when farther than the cell *diameter* 2r from every centre. To
reproduce that spacing pass ``radius=2 * cell_radius`` (:data:`CIRCULAR_CREATION_DISTANCE`,
:data:`REALISTIC_CREATION_DISTANCE`).

Transition counts :math:`C(s, a, s')` come from a second exploration: the state of the
position where action ``a`` starts and the state where it ends
(:func:`counts_from_positions`, :func:`counts_from_states`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

CIRCULAR_CREATION_DISTANCE = 0.30
"""Creation distance (m) matching the circular maze's centres (2 x the paper's 15 cm)."""

REALISTIC_CREATION_DISTANCE = 0.70
"""Creation distance (m) matching the real arena's centres (2 x ``cellradius`` 0.35 m)."""

_ASSIGN_CHUNK = 4096
"""Points per block in :func:`voronoi_assign` (bounds the (points x centres) distance matrix)."""


@dataclass(frozen=True)
class StateDecomposition:
    """The states created along a trajectory.

    Attributes:
        centres: ``(K, 2)`` state centres in creation order (state ``k`` = row ``k``).
        radius: the creation radius ``r`` (same unit as the positions).
        labels: ``(T,)`` the state of each trajectory point, its nearest centre among those
            existing once the point was processed (the online assignment of the robot).
        created_at: ``(K,)`` index of the trajectory point that created each state (-1 for
            initial centres given to :func:`decompose`).
    """

    centres: FloatArray
    radius: float
    labels: IntArray
    created_at: IntArray

    @property
    def n_states(self) -> int:
        """Number of states K."""
        return int(self.centres.shape[0])

    def assign(self, points: ArrayLike) -> IntArray:
        """The Voronoi cell (nearest centre) of each point, with the final set of centres."""
        return voronoi_assign(points, self.centres)


def _as_points(points: ArrayLike, what: str = "points") -> FloatArray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{what} must have shape (N, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what} row {int(np.argwhere(~np.isfinite(p))[0, 0])} is not finite")
    return p


def decompose(
    points: ArrayLike, radius: float, *, initial_centres: ArrayLike | None = None
) -> StateDecomposition:
    """Create states along a trajectory: a new centre when farther than ``radius`` from all.

    Args:
        points: ``(T, 2)`` positions in visiting order (a trajectory or a pose log's ``xy``).
        radius: the creation radius ``r`` (> 0).
        initial_centres: ``(K0, 2)`` centres that exist before the trajectory starts (to extend
            an earlier map); they keep ids ``0..K0-1``.

    Returns:
        The decomposition; the final partition is the Voronoi diagram of its centres.
    """
    if not radius > 0:
        raise ValueError(f"radius must be positive, got {radius}")
    xy = _as_points(points)
    initial = (
        np.empty((0, 2)) if initial_centres is None else _as_points(initial_centres, "centres")
    )
    capacity = max(16, initial.shape[0] * 2)
    centres = np.empty((capacity, 2))
    centres[: initial.shape[0]] = initial
    n_centres = initial.shape[0]
    created_at = [-1] * n_centres
    labels = np.empty(xy.shape[0], dtype=np.int64)
    squared_radius = radius * radius
    for t, point in enumerate(xy):
        if n_centres:
            squared = np.sum((centres[:n_centres] - point) ** 2, axis=1)
            nearest = int(np.argmin(squared))
            if squared[nearest] <= squared_radius:
                labels[t] = nearest
                continue
        if n_centres == centres.shape[0]:
            centres = np.concatenate([centres, np.empty_like(centres)])
        centres[n_centres] = point
        created_at.append(t)
        labels[t] = n_centres
        n_centres += 1
    return StateDecomposition(
        centres=centres[:n_centres].copy(),
        radius=float(radius),
        labels=labels,
        created_at=np.asarray(created_at, dtype=np.int64),
    )


def voronoi_assign(points: ArrayLike, centres: ArrayLike) -> IntArray:
    """Index of the nearest centre of each point (ties: the lowest index)."""
    xy = _as_points(points)
    c = _as_points(centres, "centres")
    if c.shape[0] == 0:
        raise ValueError("no centres to assign points to")
    labels = np.empty(xy.shape[0], dtype=np.int64)
    for start in range(0, xy.shape[0], _ASSIGN_CHUNK):
        block = xy[start : start + _ASSIGN_CHUNK]
        squared = ((block[:, None, :] - c[None, :, :]) ** 2).sum(axis=-1)
        labels[start : start + block.shape[0]] = np.argmin(squared, axis=1)
    return labels


def counts_from_states(
    states: ArrayLike, actions: ArrayLike, next_states: ArrayLike, n_states: int, n_actions: int
) -> FloatArray:
    """``C[s, a, s']``: how often each ``(s, a, s')`` occurs in three aligned sequences."""
    s = np.asarray(states, dtype=np.int64)
    a = np.asarray(actions, dtype=np.int64)
    s2 = np.asarray(next_states, dtype=np.int64)
    if not s.shape == a.shape == s2.shape or s.ndim != 1:
        raise ValueError(
            f"states, actions, next_states must be 1-D of equal length: "
            f"{s.shape}, {a.shape}, {s2.shape}"
        )
    for name, values, size in (
        ("state", s, n_states),
        ("action", a, n_actions),
        ("next state", s2, n_states),
    ):
        bad = np.flatnonzero((values < 0) | (values >= size))
        if bad.size:
            raise ValueError(f"{name} {values[bad[0]]} at step {bad[0]} out of range [0, {size})")
    counts = np.zeros((n_states, n_actions, n_states))
    np.add.at(counts, (s, a, s2), 1.0)
    return counts


def counts_from_positions(
    start_positions: ArrayLike,
    actions: ArrayLike,
    end_positions: ArrayLike,
    centres: ArrayLike,
    n_actions: int = 8,
) -> FloatArray:
    """Counts from the positions where each action started and ended, on a Voronoi partition."""
    c = _as_points(centres, "centres")
    return counts_from_states(
        voronoi_assign(start_positions, c),
        actions,
        voronoi_assign(end_positions, c),
        c.shape[0],
        n_actions,
    )
