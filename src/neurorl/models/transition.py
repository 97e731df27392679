r"""Transition model learned from experience: counts, sliding windows, predecessor index.

The model is Eq. 3 of Massi et al. (2022) (§2.1):

.. math:: \hat T(s, a, s') = \frac{V_N(s, a, s')}{V_N(s, a)}

where :math:`V_N(s,a)` counts the visits of ``(s, a)`` and :math:`V_N(s,a,s')` the outcomes
``s'``. Two estimates are offered:

* ``"counts"``: counts / visits (exact ratio of integers);
* ``"running"``: the running-frequency form of the E1/E2 references,
  :math:`\hat T(s,a,\cdot) \leftarrow (1 - 1/N)\,\hat T(s,a,\cdot) + \mathrm{onehot}(s')/N` after
  ``N(s,a) += 1``; equal to ``counts`` up to rounding.

Unvisited pairs keep the prior: ``"zero"`` (E2) or ``"uniform"`` ``1/|S|`` (E1); the first visit
erases it. With ``window=K`` only the last ``K`` outcomes of each ``(s, a)`` count (E3's
:math:`T_{tw} = 30`): ``window_mode="exact"`` is the paper's reading (X30 of the spec);
``"reference"`` reproduces the E3 reference, which keeps one ``K``-slot binary window per
``(s, a, s')``: observing a known successor shifts every known successor's window (1 for the
observed one, 0 for the others), while a successor seen for the first time gets a fresh window
``[1]`` and shifts nothing; :math:`\hat T(s,a,s')` = ones in its window / ones in all windows.

The model keeps two synchronised forms: dense numpy arrays (``counts``, ``visits``,
``probabilities``) for vectorised planners, and per-pair sparse successor lists
(``successors(s, a)``) plus a predecessor index for the lean per-backup loops of
:mod:`neurorl.replay`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from typing import Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

Estimate = Literal["counts", "running"]
Prior = Literal["zero", "uniform"]
WindowMode = Literal["exact", "reference"]


def check_index(value: int, size: int, what: str, where: str) -> int:
    """Return ``int(value)`` or raise ``ValueError`` naming the bad index and where it came from."""
    index = int(value)
    if not 0 <= index < size:
        raise ValueError(f"{where}: {what} {value} outside [0, {size})")
    return index


class TransitionModel:
    r"""Empirical transition model :math:`\hat T(s,a,s')` (Massi et al. 2022, Eq. 3).

    Args:
        n_states: number of states ``S``.
        n_actions: number of actions ``A``.
        window: keep only the last ``window`` outcomes per ``(s, a)``; ``None`` keeps all.
        estimate: ``"counts"`` (counts / visits) or ``"running"`` (running frequency).
        prior: value of unvisited rows, ``"zero"`` or ``"uniform"`` (``1/S``).
        window_mode: ``"exact"`` (last ``window`` outcomes) or ``"reference"`` (E3 reference).

    Attributes:
        counts: ``(S, A, S)`` outcome counts (within the window, if any).
        visits: ``(S, A)`` visit counts (within the window, if any).
        probabilities: ``(S, A, S)`` the current estimate :math:`\hat T`.

    >>> model = TransitionModel(3, 1)
    >>> model.observe(0, 0, 1); model.observe(0, 0, 2); model.observe(0, 0, 2)
    >>> model.probabilities[0, 0].round(3).tolist()
    [0.0, 0.333, 0.667]
    >>> model.predecessors(2)
    [(0, 0)]
    """

    def __init__(
        self,
        n_states: int,
        n_actions: int,
        window: int | None = None,
        estimate: Estimate = "counts",
        prior: Prior = "zero",
        window_mode: WindowMode = "exact",
    ) -> None:
        if window_mode not in ("exact", "reference"):
            raise ValueError(
                f"TransitionModel: window_mode must be exact or reference, got {window_mode!r}"
            )
        if window_mode == "reference" and window is None:
            raise ValueError("TransitionModel: window_mode='reference' needs a window size")
        if n_states < 1 or n_actions < 1:
            raise ValueError(
                f"TransitionModel: need n_states, n_actions >= 1, got {n_states}, {n_actions}"
            )
        if window is not None and window < 1:
            raise ValueError(
                f"TransitionModel: window must be >= 1 outcome (or None), got {window}"
            )
        if estimate not in ("counts", "running"):
            raise ValueError(
                f"TransitionModel: estimate must be 'counts' or 'running', got {estimate!r}"
            )
        if prior not in ("zero", "uniform"):
            raise ValueError(f"TransitionModel: prior must be 'zero' or 'uniform', got {prior!r}")
        if window is not None and estimate == "running":
            raise ValueError("TransitionModel: a sliding window needs estimate='counts'")
        self.n_states = n_states
        self.n_actions = n_actions
        self.window = window
        self.window_mode = window_mode
        self.estimate = estimate
        self.prior = prior
        self.prior_value = 0.0 if prior == "zero" else 1.0 / n_states
        self.counts: IntArray = np.zeros((n_states, n_actions, n_states), dtype=np.int64)
        self.visits: IntArray = np.zeros((n_states, n_actions), dtype=np.int64)
        self.probabilities: FloatArray = np.full((n_states, n_actions, n_states), self.prior_value)
        self._outcomes: list[list[deque[int]]] = [
            [deque() for _ in range(n_actions)] for _ in range(n_states)
        ]
        # Sparse forms for the per-backup loops: [(s', p), ...] per (s, a), and, per arrival
        # state s', the insertion-ordered pairs (s'', a'') whose window holds s', with T(s'',a'',s').
        self._successors: list[list[list[tuple[int, float]]]] = [
            [[] for _ in range(n_actions)] for _ in range(n_states)
        ]
        self._outcome_counts: list[list[dict[int, int]]] = [
            [{} for _ in range(n_actions)] for _ in range(n_states)
        ]
        self._predecessors: list[dict[tuple[int, int], float]] = [{} for _ in range(n_states)]
        self._binary: list[list[dict[int, deque[int]]]] = [
            [{} for _ in range(n_actions)] for _ in range(n_states)
        ]

    # -- learning ------------------------------------------------------------------------------
    def observe(self, state: int, action: int, next_state: int) -> None:
        """Count one outcome ``next_state`` of ``(state, action)`` (and forget the oldest)."""
        s = check_index(state, self.n_states, "state", "TransitionModel.observe")
        a = check_index(action, self.n_actions, "action", "TransitionModel.observe")
        s2 = check_index(next_state, self.n_states, "next_state", "TransitionModel.observe")
        first_visit = self.visits[s, a] == 0
        if self.window_mode == "reference":
            self._observe_reference(s, a, s2, first_visit)
            return
        self._add(s, a, s2)
        forgotten = -1
        if self.window is not None:
            window = self._outcomes[s][a]
            window.append(s2)
            if len(window) > self.window:
                forgotten = window.popleft()
                self._remove(s, a, forgotten)
        self._refresh_row(s, a, s2, first_visit, forgotten)

    def _observe_reference(self, s: int, a: int, s2: int, first_visit: bool) -> None:
        windows = self._binary[s][a]
        assert self.window is not None
        if s2 in windows:
            for j, bits in windows.items():
                bits.append(1 if j == s2 else 0)
        else:
            windows[s2] = deque([1], maxlen=self.window)
        counts = self._outcome_counts[s][a]
        row = self.probabilities[s, a]
        if first_visit and self.prior_value != 0.0:
            row[:] = 0.0
        for j, bits in windows.items():
            ones = sum(bits)
            if ones and j not in counts:
                self._predecessors[j][(s, a)] = 0.0
            elif not ones and j in counts:
                del self._predecessors[j][(s, a)]
            if ones:
                counts[j] = ones
            else:
                counts.pop(j, None)
            self.counts[s, a, j] = ones
        total = sum(counts.values())
        self.visits[s, a] = total
        for j in windows:
            row[j] = counts.get(j, 0) / total
        self._publish(s, a, [(j, counts[j] / total) for j in sorted(counts)])

    def _add(self, s: int, a: int, s2: int) -> None:
        counts = self._outcome_counts[s][a]
        if s2 not in counts:
            counts[s2] = 0
            self._predecessors[s2][(s, a)] = 0.0
        counts[s2] += 1
        self.counts[s, a, s2] += 1
        self.visits[s, a] += 1

    def _remove(self, s: int, a: int, s2: int) -> None:
        counts = self._outcome_counts[s][a]
        counts[s2] -= 1
        self.counts[s, a, s2] -= 1
        self.visits[s, a] -= 1
        if counts[s2] == 0:
            del counts[s2]
            del self._predecessors[s2][(s, a)]

    def _refresh_row(self, s: int, a: int, s2: int, first_visit: bool, forgotten: int) -> None:
        # Only the observed outcomes' entries change (plus a forgotten one, and the prior that
        # the first visit erases), so the row is updated entry by entry, not with row-wide numpy.
        row = self.probabilities[s, a]
        counts = self._outcome_counts[s][a]
        if first_visit and self.prior_value != 0.0:
            row[:] = 0.0
        if self.estimate == "running":
            n = int(self.visits[s, a])
            for j in counts:
                row[j] = row[j] * (1.0 - 1.0 / n)
            row[s2] += 1.0 / n
            self._publish(s, a, [(j, float(row[j])) for j in sorted(counts)])
            return
        if forgotten >= 0 and forgotten not in counts:
            row[forgotten] = 0.0
        visits = float(self.visits[s, a])
        successors = [(j, counts[j] / visits) for j in sorted(counts)]
        for j, p in successors:
            row[j] = p
        self._publish(s, a, successors)

    def _publish(self, s: int, a: int, successors: list[tuple[int, float]]) -> None:
        self._successors[s][a] = successors
        for j, p in successors:
            self._predecessors[j][(s, a)] = p

    # -- queries -------------------------------------------------------------------------------
    def successors(self, state: int, action: int) -> list[tuple[int, float]]:
        """Observed outcomes ``[(s', T(s,a,s')), ...]`` of ``(state, action)`` (empty if unvisited).

        The list is the model's own (not a copy), for speed: do not modify it.
        """
        return self._successors[state][action]

    def predecessors(self, state: int, threshold: float | None = None) -> list[tuple[int, int]]:
        r"""Pairs ``(s'', a'')`` that lead to ``state``.

        Args:
            state: the arrival state ``s``.
            threshold: ``None`` (Moore & Atkeson 1993, the paper): every pair with
                :math:`N(s'', a'', s) \geq 1` (within the window); a number ``x``: only pairs with
                :math:`\hat T(s'', a'', s) > x` (the references use ``x = 1/|S|``, X6).

        Returns:
            The pairs in the order they were first seen to lead to ``state``.
        """
        s = check_index(state, self.n_states, "state", "TransitionModel.predecessors")
        pairs = list(self._predecessors[s])
        if threshold is None:
            return pairs
        p = self.probabilities
        return [(s2, a2) for s2, a2 in pairs if p[s2, a2, s] > threshold]

    def leading_to(self, state: int) -> Iterable[tuple[tuple[int, int], float]]:
        """Live ``((s'', a''), T(s'', a'', state))`` items of the predecessor index.

        No copy and no checks (hot path): do not modify the model while iterating over it.
        """
        return self._predecessors[state].items()

    def known_pairs(self) -> NDArray[np.bool_]:
        """``(S, A)`` mask of the pairs with at least one outcome in the model."""
        known: NDArray[np.bool_] = self.visits > 0
        return known
