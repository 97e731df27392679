"""Work units, executors, the results store and the agent-environment loop."""

from neurorl.runner.loop import EpisodeStats, run_episode
from neurorl.runner.results import ResultsDir
from neurorl.runner.units import Unit, unit_seed_sequence

__all__ = ["EpisodeStats", "ResultsDir", "Unit", "run_episode", "unit_seed_sequence"]
