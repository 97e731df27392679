"""neurorl: neuro-inspired reinforcement learning.

Tabular RL rules (``neurorl.rules``), data-defined tabular environments (``neurorl.envs``),
agents behind one protocol (``neurorl.agents``), a runner with a results store
(``neurorl.runner``) and registered experiments (``neurorl.experiments``) that reproduce the
source documents' figures.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
