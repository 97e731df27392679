"""The bottom layer of neurorl: protocols, shared types, atomic I/O and the run manifest.

Every other subpackage may import :mod:`neurorl.core`; it imports nothing of neurorl above it
(``make test`` checks the direction of every import, see ``.importlinter``).

* :mod:`neurorl.core.protocols`: :class:`Agent`, :class:`Planner`, :class:`ReplayStrategy`,
  :class:`StopCriterion`.
* :mod:`neurorl.core.types`: :class:`Transition`, :class:`ValueTable`, :class:`ReplayCost`,
  :data:`NO_REPLAY`.
* :mod:`neurorl.core.io`: atomic writers (text, bytes, JSON, Parquet, JSON lines) and
  :func:`update_manifest`.
"""

from neurorl.core.protocols import Agent, Planner, ReplayStrategy, StopCriterion
from neurorl.core.types import NO_REPLAY, ReplayCost, Transition, ValueTable

__all__ = [
    "NO_REPLAY",
    "Agent",
    "Planner",
    "ReplayCost",
    "ReplayStrategy",
    "StopCriterion",
    "Transition",
    "ValueTable",
]
