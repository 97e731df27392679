"""When a replay phase runs (Massi et al. 2022 §2.1, §3.1.1, §4.1; spec X1).

* ``end_of_trial``: at the end of each episode/trial, before the next one starts (the paper);
* ``on_arrival``: after every step that arrives in one of ``states`` (E1 reference: state 23);
* ``every_step``: after every real step (Dyna-Q; the E3 experts plan at every decision);
* ``never``: no replay (the MF no-replay agent).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

TriggerKind = Literal["end_of_trial", "on_arrival", "every_step", "never"]


@dataclass(frozen=True, slots=True)
class Trigger:
    """When to replay.

    >>> Trigger("on_arrival", states=(23,)).fires(arrived_in=23, end_of_trial=False)
    True
    """

    kind: TriggerKind = "end_of_trial"
    """``end_of_trial``, ``on_arrival``, ``every_step`` or ``never``."""
    states: tuple[int, ...] = ()
    """Arrival states that trigger a phase (``on_arrival`` only)."""

    def __post_init__(self) -> None:
        if self.kind not in ("end_of_trial", "on_arrival", "every_step", "never"):
            raise ValueError(f"Trigger: unknown kind {self.kind!r}")
        if self.kind == "on_arrival" and not self.states:
            raise ValueError("Trigger: kind='on_arrival' needs at least one state")
        if self.kind != "on_arrival" and self.states:
            raise ValueError(
                f"Trigger: states are only used with kind='on_arrival', got {self.kind!r}"
            )

    def fires(self, arrived_in: int, end_of_trial: bool) -> bool:
        """Whether a phase runs after a step that arrived in ``arrived_in``."""
        if self.kind == "every_step":
            return True
        if self.kind == "end_of_trial":
            return end_of_trial
        if self.kind == "on_arrival":
            return arrived_in in self.states
        return False
