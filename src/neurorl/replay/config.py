"""Frozen configuration of a stop criterion, and the factory that builds it.

Examples (the Massi et al. 2022 agents; see ``docs/replay.md``):

* E1 MF replay, paper: ``StopConfig("sum_delta", epsilon=0.001, window="pass", measure="table")``
* E2 MF replay, reference (X11): ``StopConfig("sum_delta", 0.001, measure="signed",
  max_passes=1000, on_max_passes="raise")``
* E2 PS, paper: ``StopConfig("exhausted", max_passes=1000)``; reference (X12):
  ``StopConfig("sum_delta", 0.001, window=90, measure="signed")``
* E3 MF expert: ``StopConfig("activation", epsilon=0.1, replay_constant=100)``
* E3 MB expert: ``StopConfig("bellman_residual", epsilon=0.01)``
* E2 fixed repetitions (X20): ``StopConfig("none", max_passes=20)``
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from neurorl.core.protocols import StopCriterion
from neurorl.models.world import WorldModel
from neurorl.replay.stopping import (
    ActivationDecay,
    AnyOf,
    BellmanResidualBelow,
    MaxPasses,
    Measure,
    OnReach,
    SumDeltaBelow,
    UntilExhausted,
    Window,
    check_epsilon,
)

StopKind = Literal["sum_delta", "activation", "bellman_residual", "exhausted", "none"]


@dataclass(frozen=True, slots=True)
class StopConfig:
    """Which stop criterion ends a replay phase (the budget is set separately)."""

    kind: StopKind = "sum_delta"
    """``sum_delta`` (SumDeltaBelow), ``activation`` (Eqs. 9-11), ``bellman_residual`` (Eqs. 7-8),
    ``exhausted`` (run until nothing is left, e.g. an empty priority queue) or ``none`` (only
    ``max_passes``/the budget stop the phase)."""
    epsilon: float = 0.001
    """Threshold epsilon (> 0; paper Table 1: 0.001)."""
    window: Window = "pass"
    """``sum_delta`` only: ``"pass"`` or a block of N backups."""
    measure: Measure = "abs"
    """``sum_delta`` only: ``abs``, ``table`` (L1 change of the table) or ``signed`` (reference)."""
    replay_constant: float = 100.0
    """``activation`` only: RB of Eqs. 9-11 (paper Table 3: 100)."""
    max_passes: int | None = None
    """Also stop after this many passes (``None``: no cap)."""
    on_max_passes: OnReach = "stop"
    """At ``max_passes``: ``stop``, ``warn`` (stop with a ReplayCapWarning) or ``raise``."""

    def __post_init__(self) -> None:
        if self.kind not in ("sum_delta", "activation", "bellman_residual", "exhausted", "none"):
            raise ValueError(f"StopConfig: unknown kind {self.kind!r}")
        check_epsilon(self.epsilon, "StopConfig")
        if self.window != "pass" and (not isinstance(self.window, int) or self.window < 1):
            raise ValueError(
                f"StopConfig: window must be 'pass' or an int >= 1, got {self.window!r}"
            )
        if self.measure not in ("abs", "signed", "table"):
            raise ValueError(f"StopConfig: unknown measure {self.measure!r}")
        if not self.replay_constant > 0:
            raise ValueError(f"StopConfig: replay_constant must be > 0, got {self.replay_constant}")
        if self.max_passes is not None and self.max_passes < 1:
            raise ValueError(f"StopConfig: max_passes must be >= 1 or None, got {self.max_passes}")
        if self.on_max_passes not in ("stop", "warn", "raise"):
            raise ValueError(f"StopConfig: unknown on_max_passes {self.on_max_passes!r}")
        if self.kind == "none" and self.max_passes is None:
            raise ValueError("StopConfig: kind='none' needs max_passes (or use a budget-only kind)")

    @property
    def can_stop_by_itself(self) -> bool:
        """Whether the criterion alone can end a phase that always has something to replay."""
        return self.kind in ("sum_delta", "activation", "bellman_residual") or (
            self.max_passes is not None
        )


def build_stop(
    config: StopConfig, model: WorldModel | None = None, gamma: float | None = None
) -> StopCriterion:
    """The :class:`StopCriterion` described by ``config`` (``bellman_residual`` needs the model)."""
    criterion: StopCriterion
    if config.kind == "sum_delta":
        criterion = SumDeltaBelow(config.epsilon, config.window, config.measure)
    elif config.kind == "activation":
        criterion = ActivationDecay(config.epsilon, config.replay_constant)
    elif config.kind == "bellman_residual":
        if model is None or gamma is None:
            raise ValueError("StopConfig(kind='bellman_residual') needs the world model and gamma")
        criterion = BellmanResidualBelow(config.epsilon, model, gamma)
    else:
        criterion = UntilExhausted()
    if config.max_passes is None:
        return criterion
    cap = MaxPasses(config.max_passes, config.on_max_passes)
    return cap if config.kind in ("exhausted", "none") else AnyOf(criterion, cap)
