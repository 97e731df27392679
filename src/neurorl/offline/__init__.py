"""Offline deep RL: episode datasets, TD3+BC, CQL-SAC and off-policy evaluation.

Only the numpy-only dataset API is imported here, so data builders (``neurorl.pool``) need no
torch. The deep parts are imported explicitly: ``neurorl.offline.td3_bc``, ``neurorl.offline.cql``,
``neurorl.offline.ope``, ``neurorl.offline.training`` (they need the ``deep`` extra).
"""

from neurorl.offline.dataset import (
    DatasetValidationError,
    Episode,
    Normalizer,
    OfflineDataset,
    Transitions,
    from_minari,
    normalized_transitions,
)

__all__ = [
    "DatasetValidationError",
    "Episode",
    "Normalizer",
    "OfflineDataset",
    "Transitions",
    "from_minari",
    "normalized_transitions",
]
