r"""Stop criteria for replay and planning phases (Massi et al. 2022 §2.1, §3.1.1, §4.1).

Each criterion implements :class:`~neurorl.core.protocols.StopCriterion`; combine several with
:class:`AnyOf`; the *budget* (maximum number of backups) is a separate argument of
``ReplayStrategy.replay`` and is never exceeded.

* :class:`SumDeltaBelow` -- sum of Q-value variations over a window below :math:`\epsilon`:
  ``window="pass"`` (a sweep of the buffer, §3.1.1: "over the last replay repetition") or an
  integer ``N`` (blocks of ``N`` backups, §2.1: "over a window of N replay iterations").
  ``measure``: ``"abs"`` :math:`\sum|\Delta Q| < \epsilon` over the backups of the window;
  ``"table"`` :math:`\sum_{s,a}|Q_{end}-Q_{start}| < \epsilon` (the E1 reference: L1 change of
  the table over the window); ``"signed"`` :math:`\sum \Delta Q \le \epsilon` (the E2 reference,
  X11/X12: positive and negative changes cancel).
* :class:`ActivationDecay` -- Eqs. 9-11 (the E3 MF expert).
* :class:`BellmanResidualBelow` -- Eqs. 7-8 (the E3 MB expert).
* :class:`UntilExhausted` -- never stops by itself: the phase ends when the strategy has nothing
  left (an empty priority queue, §3.1.1) or at the budget.
* :class:`MaxPasses` -- at most ``n`` passes (E2's fixed 20 repetitions, or a safety cap that can
  warn or raise as the E2 reference does at 1000).
"""

from __future__ import annotations

import math
import warnings
from typing import Literal

import numpy as np

from neurorl.core.protocols import StopCriterion
from neurorl.core.types import ValueTable
from neurorl.models.world import WorldModel

Measure = Literal["abs", "signed", "table"]
Window = Literal["pass"] | int
OnReach = Literal["stop", "warn", "raise"]


class ReplayDidNotConverge(RuntimeError):
    """A replay phase hit a cap configured with ``on_reach="raise"``."""


class ReplayCapWarning(UserWarning):
    """A replay phase hit a cap configured with ``on_reach="warn"`` (it stopped there)."""


def check_epsilon(epsilon: float, where: str) -> float:
    """Return ``epsilon`` as float; raise ``ValueError`` unless it is finite and > 0."""
    if not (epsilon > 0 and math.isfinite(epsilon)):
        raise ValueError(f"{where}: epsilon must be a finite number > 0, got {epsilon}")
    return float(epsilon)


class SumDeltaBelow:
    r"""Stop when the Q-value variation over a window is below :math:`\epsilon`.

    Args:
        epsilon: threshold :math:`\epsilon > 0`.
        window: ``"pass"`` or a number of backups ``N >= 1`` (tumbling blocks).
        measure: ``"abs"``, ``"table"`` or ``"signed"`` (see the module docstring).

    >>> stop = SumDeltaBelow(0.1, window=2)
    >>> stop.begin(ValueTable(np.zeros((1, 1))))
    False
    >>> stop.after_backup(0, 0, 0.0, 0.05), stop.after_backup(0, 0, 0.05, 0.07)
    (False, True)
    """

    def __init__(self, epsilon: float, window: Window = "pass", measure: Measure = "abs") -> None:
        self.epsilon = check_epsilon(epsilon, "SumDeltaBelow")
        if window != "pass" and (not isinstance(window, int) or window < 1):
            raise ValueError(f"SumDeltaBelow: window must be 'pass' or an int >= 1, got {window!r}")
        if measure not in ("abs", "signed", "table"):
            raise ValueError(
                f"SumDeltaBelow: measure must be abs, signed or table, got {measure!r}"
            )
        self.window = window
        self.measure = measure
        self._block = 0 if window == "pass" else int(window)
        self._reset()

    def _reset(self) -> None:
        self._sum = 0.0
        self._count = 0
        self._start: dict[int, float] = {}

    def begin(self, values: ValueTable) -> bool:
        """Start a new phase (never stops before the first backup)."""
        self._reset()
        self._rows = values.rows
        self._n_actions = values.n_actions
        return False

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Accumulate one change; with an integer window, test at the end of each block."""
        if self.measure == "abs":
            self._sum += abs(new - old)
        elif self.measure == "signed":
            self._sum += new - old
        else:
            key = state * self._n_actions + action
            if key not in self._start:
                self._start[key] = old
        self._count += 1
        if self._block and self._count == self._block:
            return self._close_window()
        return False

    def after_pass(self) -> bool:
        """With ``window="pass"``, test the pass that just ended."""
        if self._block:
            return False
        return self._close_window()

    def variation(self) -> float:
        """The variation accumulated in the current (open) window."""
        if self.measure == "table":
            rows, n_actions = self._rows, self._n_actions
            total: float = sum(
                abs(rows[key // n_actions][key % n_actions] - start)
                for key, start in self._start.items()
            )
            return total
        return self._sum

    def _close_window(self) -> bool:
        value = self.variation()
        self._reset()
        if self.measure == "signed":
            return value <= self.epsilon
        return value < self.epsilon


def activation_tau(replay_constant: float, epsilon: float) -> float:
    r"""Eq. 11: :math:`\tau = \sqrt[RB]{\epsilon_{MF}/RB}`.

    >>> round(activation_tau(100, 0.1), 6)
    0.933254
    """
    return float((epsilon / replay_constant) ** (1.0 / replay_constant))


class ActivationDecay:
    r"""Eqs. 9-11 of Massi et al. (2022), the E3 model-free expert's convergence test.

    At replay iteration ``c`` the pair just replayed gets
    :math:`\delta^c_{s,a} = |Q^c(s,a) - Q^{c-1}(s,a)|` (Eq. 10); its activation is set to ``RB``
    the first time it is replayed in the phase; then every activation decays,
    :math:`act^c = \tau\, act^{c-1}` with :math:`\tau` from Eq. 11; the phase stops when

    .. math:: \sum_{s,a} \delta^c_{s,a}\, act^c_{s,a} < \epsilon_{MF}. \quad (9)

    Activations start at 0 in every phase (so pairs not replayed in this phase do not count).
    The sum is kept incrementally with a global decay factor, :math:`O(1)` per backup.

    Args:
        epsilon: :math:`\epsilon_{MF} > 0` (paper 0.1).
        replay_constant: ``RB > 0`` (paper 100).
    """

    _RENORMALISE_BELOW = 1e-200

    def __init__(self, epsilon: float, replay_constant: float = 100.0) -> None:
        self.epsilon = check_epsilon(epsilon, "ActivationDecay")
        if not replay_constant > 0:
            raise ValueError(
                f"ActivationDecay: replay_constant RB must be > 0, got {replay_constant}"
            )
        self.replay_constant = float(replay_constant)
        self.tau = activation_tau(self.replay_constant, self.epsilon)
        self.begin(None)

    def begin(self, values: ValueTable | None) -> bool:
        """Reset the activations (the phase always runs)."""
        # act_true = stored * scale; the sum is kept in stored units.
        self._stored: dict[tuple[int, int], float] = {}
        self._delta: dict[tuple[int, int], float] = {}
        self._scale = 1.0
        self._sum = 0.0
        return False

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Eqs. 10, then activation, decay and Eq. 9."""
        key = (state, action)
        delta = abs(new - old)
        stored = self._stored.get(key)
        if stored is None:
            stored = self.replay_constant / self._scale
            self._stored[key] = stored
            self._sum += delta * stored
        else:
            self._sum += (delta - self._delta[key]) * stored
        self._delta[key] = delta
        self._scale *= self.tau
        if self._scale < self._RENORMALISE_BELOW:
            self._renormalise()
        return self.criterion() < self.epsilon

    def criterion(self) -> float:
        r"""The current :math:`\sum_{s,a}\delta_{s,a}\,act_{s,a}` (Eq. 9)."""
        return self._sum * self._scale

    def _renormalise(self) -> None:
        self._stored = {key: value * self._scale for key, value in self._stored.items()}
        self._sum = sum(self._delta[key] * value for key, value in self._stored.items())
        self._scale = 1.0

    def after_pass(self) -> bool:
        """Passes play no role in Eq. 9."""
        return False


class BellmanResidualBelow:
    r"""Eqs. 7-8: stop when :math:`\sum_{s,a\ known}|\delta_{s,a}| < \epsilon_{MB}`.

    .. math:: \delta_{s,a} = \sum_{s'} \hat T(s,a,s')[\hat R_{s,a} + \gamma V(s')] - Q(s,a)

    Tested before the first backup and after every backup (the E3 ``while`` loop). The residual
    of every known pair is computed at :meth:`begin`; after a backup of ``(s, a)`` only
    :math:`\delta_{s,a}` and the pairs that lead to ``s`` change:
    :math:`\delta_{s'',a''} \mathrel{+}= \gamma\,\hat T(s'',a'',s)\,(V_{new}(s)-V_{old}(s))`.

    Args:
        epsilon: :math:`\epsilon_{MB} > 0` (paper 0.01).
        model: the world model whose known pairs are tested.
        gamma: discount factor.
    """

    def __init__(self, epsilon: float, model: WorldModel, gamma: float) -> None:
        self.epsilon = check_epsilon(epsilon, "BellmanResidualBelow")
        self.model = model
        self.gamma = float(gamma)
        self._values: ValueTable | None = None
        self._residual: list[list[float]] = []
        self._known: list[list[bool]] = []
        self._v: list[float] = []
        self._total = 0.0

    def begin(self, values: ValueTable) -> bool:
        """Compute every known pair's residual; stop at once if already converged."""
        model = self.model
        self._values = values
        self._v = list(values.v)
        known = model.transitions.known_pairs() & ~model.absorbing[:, None]
        target = model.rewards.expected + self.gamma * (
            model.transitions.probabilities @ values.values_array()
        )
        residual = np.where(known, target - values.to_array(), 0.0)
        self._known = known.tolist()
        self._residual = residual.tolist()
        self._total = float(np.abs(residual).sum())
        return self._total < self.epsilon

    def total(self) -> float:
        r""":math:`\sum_{known}|\delta_{s,a}|` (Eq. 7's left-hand side)."""
        return self._total

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Update the residuals touched by the backup and test Eq. 7."""
        assert self._values is not None, "BellmanResidualBelow.begin was not called"
        residual, known = self._residual, self._known
        if known[state][action]:
            self._shift(state, action, old - new)
        v_new = self._values.v[state]
        dv = v_new - self._v[state]
        if dv != 0.0:
            self._v[state] = v_new
            scale, total = self.gamma * dv, self._total
            for (s2, a2), p in self.model.transitions.leading_to(state):
                if known[s2][a2]:
                    row = residual[s2]
                    before = row[a2]
                    row[a2] = after = before + scale * p
                    total += abs(after) - abs(before)
            self._total = total
        if self._total < self.epsilon:
            # Confirm with an exact sum, so rounding in the running total cannot stop early.
            self._total = sum(abs(r) for row in residual for r in row)
        return self._total < self.epsilon

    def _shift(self, state: int, action: int, change: float) -> None:
        row = self._residual[state]
        before = row[action]
        row[action] = before + change
        self._total += abs(before + change) - abs(before)

    def after_pass(self) -> bool:
        """Passes play no role in Eq. 7."""
        return False


class UntilExhausted:
    """Never stops by itself: the phase runs until the strategy is exhausted or the budget ends."""

    def begin(self, values: ValueTable) -> bool:
        """Never stops before the first backup."""
        return False

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Never stops."""
        return False

    def after_pass(self) -> bool:
        """Never stops."""
        return False


class MaxPasses:
    """Stop after ``n`` passes.

    ``on_reach``: ``"stop"``, ``"warn"`` (stop and warn with :class:`ReplayCapWarning`) or
    ``"raise"`` (:class:`ReplayDidNotConverge`).
    """

    def __init__(self, n: int, on_reach: OnReach = "stop") -> None:
        if n < 1:
            raise ValueError(f"MaxPasses: n must be >= 1, got {n}")
        if on_reach not in ("stop", "warn", "raise"):
            raise ValueError(f"MaxPasses: on_reach must be stop, warn or raise, got {on_reach!r}")
        self.n = int(n)
        self.on_reach = on_reach
        self._passes = 0

    def begin(self, values: ValueTable) -> bool:
        """Reset the pass count."""
        self._passes = 0
        return False

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Backups do not count."""
        return False

    def after_pass(self) -> bool:
        """Count the pass; stop (warn, raise) at ``n``."""
        self._passes += 1
        if self._passes < self.n:
            return False
        message = f"replay phase reached {self.n} passes without converging"
        if self.on_reach == "raise":
            raise ReplayDidNotConverge(message)
        if self.on_reach == "warn":
            warnings.warn(message, ReplayCapWarning, stacklevel=3)
        return True


class AnyOf:
    """Stop as soon as any of the criteria says so (every criterion sees every event)."""

    def __init__(self, *criteria: StopCriterion) -> None:
        if not criteria:
            raise ValueError("AnyOf needs at least one criterion")
        self.criteria = criteria

    def begin(self, values: ValueTable) -> bool:
        """Begin every criterion."""
        return any([criterion.begin(values) for criterion in self.criteria])

    def after_backup(self, state: int, action: int, old: float, new: float) -> bool:
        """Forward the backup to every criterion."""
        return any([c.after_backup(state, action, old, new) for c in self.criteria])

    def after_pass(self) -> bool:
        """Forward the end of the pass to every criterion."""
        return any([criterion.after_pass() for criterion in self.criteria])
