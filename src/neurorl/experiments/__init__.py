"""Registered experiments; each module registers itself with :func:`register` on import."""

from neurorl.experiments.registry import (
    EXPERIMENTS,
    Claim,
    Experiment,
    discover,
    get_experiment,
    register,
)

__all__ = ["EXPERIMENTS", "Claim", "Experiment", "discover", "get_experiment", "register"]
