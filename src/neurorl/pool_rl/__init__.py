"""Offline RL on the billiards task: evaluation as in the billiards report (ch. 5).

:mod:`~neurorl.pool_rl.evaluation` holds the report's success metric on the cue angle at the
hitting time, the rollout of a policy with the cue's equations of motion up to the hit, the
execution of the agent's action in the shot simulator, and a shot-level weighted importance
sampling estimate. :mod:`~neurorl.pool_rl.training` drives an offline algorithm
(``neurorl.offline``) with periodic evaluations. The experiment is
``neurorl run pool-offline-rl`` (:mod:`neurorl.experiments.pool_offline_rl`).
"""

from neurorl.pool_rl.evaluation import (
    CueColumns,
    RolloutResult,
    SuccessCriterion,
    fit_success_criterion,
    initial_cue_speed,
    rollout_policy,
)

__all__ = [
    "CueColumns",
    "RolloutResult",
    "SuccessCriterion",
    "fit_success_criterion",
    "initial_cue_speed",
    "rollout_policy",
]
