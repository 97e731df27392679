"""Test configuration: one thread for numerical libraries, headless matplotlib."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:  # torch is in the `deep` extra; tests that need it import it themselves
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

# The tests use the bundled data; a user's own data folder must not change their outcome.
os.environ.pop("NEURORL_DATA", None)
