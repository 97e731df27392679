r"""The shared types of replay and planning: a transition, the value table, the cost of a phase.

Hot path: replay strategies update a :class:`ValueTable`, which holds Q as Python lists plus the
state values :math:`V(s) = \max_{a \in A(s)} Q(s,a)` kept current incrementally, so that one
backup costs a few list reads and float operations (no numpy scalar indexing, no allocation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class Transition(NamedTuple):
    """One experienced step ``(s, a, r, s', done)``; ``done`` = no bootstrapping from ``s'``."""

    state: int
    action: int
    reward: float
    next_state: int
    done: bool = False


@dataclass(frozen=True, slots=True)
class ReplayCost:
    """What one replay/planning phase cost.

    ``backups`` (value updates actually applied) is the machine-independent cost; ``seconds`` is
    wall-clock time (``time.perf_counter``), machine dependent.
    """

    backups: int
    """Value backups applied in the phase (Eq. 1 updates for MF, Eq. 4 backups for MB)."""
    passes: int
    """Completed passes (a sweep of the buffer, a cycle/block, a sweep of the known pairs)."""
    seconds: float
    """Wall-clock duration of the phase."""
    stopped_by: str
    """``"criterion"``, ``"budget"``, ``"exhausted"`` (nothing left to replay) or ``"none"``."""

    def as_metrics(self, prefix: str = "replay") -> dict[str, float]:
        """``{"replay/backups": ..., "replay/passes": ..., "replay/seconds": ...}``."""
        return {
            f"{prefix}/backups": float(self.backups),
            f"{prefix}/passes": float(self.passes),
            f"{prefix}/seconds": self.seconds,
        }


NO_REPLAY = ReplayCost(0, 0, 0.0, "none")


def check_state(state: int, n_states: int, where: str) -> int:
    """``int(state)``, or ``ValueError`` naming ``where`` unless ``0 <= state < n_states``.

    A negative index would silently read the last row of a numpy table or a list.

    >>> check_state(-1, 4, "Agent.step")
    Traceback (most recent call last):
    ...
    ValueError: Agent.step: state -1 lies outside 0..3
    """
    s = int(state)
    if not 0 <= s < n_states:
        raise ValueError(f"{where}: state {state} lies outside 0..{n_states - 1}")
    return s


class ValueTable:
    r"""Q-values as Python lists with :math:`V(s)=\max_{a\in A(s)}Q(s,a)` maintained incrementally.

    Args:
        q: initial ``(S, A)`` values (copied).
        allowed: ``(S, A)`` boolean mask of allowed actions (``None``: all); the max defining
            ``V`` runs over allowed actions only.
        zero_value: ``(S,)`` states whose ``V`` is forced to 0 (terminal or absorbing states).

    Attributes:
        rows: ``rows[s][a]`` = Q(s, a). Write through :meth:`set` so that ``v`` stays current.
        v: ``v[s]`` = V(s).

    >>> table = ValueTable(np.zeros((2, 2)))
    >>> table.set(0, 1, 3.0)
    0.0
    >>> table.v
    [3.0, 0.0]
    """

    __slots__ = (
        "allowed_index",
        "allowed_rows",
        "n_actions",
        "n_states",
        "rows",
        "single",
        "tracked",
        "v",
        "zero_value",
    )

    def __init__(
        self,
        q: ArrayLike,
        allowed: ArrayLike | None = None,
        zero_value: ArrayLike | None = None,
    ) -> None:
        array = np.array(q, dtype=np.float64)
        if array.ndim != 2:
            raise ValueError(f"ValueTable: q must have shape (S, A), got {array.shape}")
        self.n_states, self.n_actions = array.shape
        mask = np.ones(array.shape, dtype=bool) if allowed is None else np.asarray(allowed, bool)
        if mask.shape != array.shape:
            raise ValueError(f"ValueTable: allowed has shape {mask.shape}, need {array.shape}")
        self.allowed_index: list[list[int]] = [np.flatnonzero(row).tolist() for row in mask]
        self.allowed_rows: list[list[bool]] = mask.tolist()
        forced = (
            np.zeros(self.n_states, bool) if zero_value is None else np.asarray(zero_value, bool)
        )
        if forced.shape != (self.n_states,):
            raise ValueError(
                f"ValueTable: zero_value has shape {forced.shape}, need ({self.n_states},)"
            )
        # A state without allowed actions (a terminal state, E3's emptied goal) has value 0.
        self.zero_value: list[bool] = (forced | ~mask.any(axis=1)).tolist()
        # tracked[s][a]: the pair enters V(s) (allowed, and V(s) not forced to 0).
        self.tracked: list[list[bool]] = (mask & ~forced[:, None]).tolist()
        self.single: list[bool] = [len(index) == 1 for index in self.allowed_index]
        self.rows: list[list[float]] = array.tolist()
        self.v: list[float] = [self._max(s) for s in range(self.n_states)]

    def _max(self, state: int) -> float:
        if self.zero_value[state]:
            return 0.0
        row, allowed = self.rows[state], self.allowed_index[state]
        if len(allowed) == 1:
            return row[allowed[0]]
        return max([row[a] for a in allowed])

    def set(self, state: int, action: int, value: float) -> float:
        """Set Q(state, action) = value, keep V current, return the old value.

        A disallowed action's value is stored but never enters V (a model learned with more
        moves than the task allows, as after E1's pre-training, can back such pairs up).
        """
        row = self.rows[state]
        old = row[action]
        row[action] = value
        if self.tracked[state][action]:
            v = self.v
            if value >= v[state] or self.single[state]:
                v[state] = value
            elif old == v[state]:
                v[state] = max([row[a] for a in self.allowed_index[state]])
        return old

    def set_zero_value(self, state: int, zero: bool = True) -> None:
        """Force (or stop forcing) V(state) = 0, e.g. when a goal becomes absorbing."""
        self.zero_value[state] = zero or not self.allowed_index[state]
        self.tracked[state] = [
            allowed and not self.zero_value[state] for allowed in self.allowed_rows[state]
        ]
        self.v[state] = self._max(state)

    def fill_state(self, state: int, value: float) -> None:
        """Set every action's Q in ``state`` to ``value`` (E3 resets Q(goal, .) to 0)."""
        self.rows[state] = [float(value)] * self.n_actions
        self.v[state] = self._max(state)

    def to_array(self) -> FloatArray:
        """A fresh ``(S, A)`` numpy copy of Q."""
        return np.array(self.rows, dtype=np.float64)

    def values_array(self) -> FloatArray:
        """A fresh ``(S,)`` numpy copy of V."""
        return np.array(self.v, dtype=np.float64)
