"""Registered experiments; each module registers itself with :func:`~neurorl.runner.registry.register` on import.

The registry (:class:`~neurorl.runner.registry.Experiment`, :class:`~neurorl.runner.registry.Claim`,
:func:`~neurorl.runner.registry.discover`) lives beside the runner, in :mod:`neurorl.runner.registry`;
its names are re-exported here for convenience.
"""

from neurorl.runner.registry import (
    EXPERIMENTS,
    Claim,
    Experiment,
    discover,
    get_experiment,
    register,
)

__all__ = ["EXPERIMENTS", "Claim", "Experiment", "discover", "get_experiment", "register"]
