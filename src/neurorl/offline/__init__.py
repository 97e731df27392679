"""Offline deep RL: episode datasets, TD3+BC, CQL-SAC and off-policy evaluation.

Only the numpy-only dataset API is imported here (``neurorl.offline.episodes``,
``neurorl.offline.dataset``, ``neurorl.offline.dataset_io`` and ``neurorl.offline.normalization``),
so data builders (``neurorl.pool``) need no torch. The deep parts are imported explicitly:
``neurorl.offline.td3_bc``, ``neurorl.offline.cql``, ``neurorl.offline.ope``,
``neurorl.offline.training`` (they need the ``deep`` extra).
"""

from neurorl.offline.dataset import OfflineDataset, from_minari
from neurorl.offline.episodes import DatasetValidationError, Episode, Transitions
from neurorl.offline.normalization import (
    ActionBoundsWarning,
    ActionClipReport,
    Normalizer,
    action_clip_report,
    normalized_transitions,
)

__all__ = [
    "ActionBoundsWarning",
    "ActionClipReport",
    "DatasetValidationError",
    "Episode",
    "Normalizer",
    "OfflineDataset",
    "Transitions",
    "action_clip_report",
    "from_minari",
    "normalized_transitions",
]
