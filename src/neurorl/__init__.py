"""neurorl: neuro-inspired reinforcement learning.

Tabular RL rules (``neurorl.rules``), data-defined tabular environments (``neurorl.envs``),
agents behind one protocol (``neurorl.agents``), a runner with a results store
(``neurorl.runner``) and registered experiments (``neurorl.experiments``) that reproduce the
source documents' figures.
"""

from importlib import metadata as _metadata

# The version has one source, the package metadata (``version`` in pyproject.toml).
__version__ = _metadata.version("neurorl")

__all__ = ["__version__"]
