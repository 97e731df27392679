r"""World models learned from experience, for model-based replay and planning.

Public API (stable):

* :class:`TransitionModel` (Eq. 3 of Massi et al. 2022): counts / visits or running frequency,
  zero or uniform prior, optional sliding window of the last ``K`` outcomes per ``(s, a)``,
  sparse ``successors(s, a)`` and a predecessor index ``predecessors(s, threshold=None)``.
* Reward models: :class:`LastReward`, :class:`LastTransitionReward`,
  :class:`MeanTransitionReward`, :class:`GoalReward`, built by name with
  :func:`make_reward_model`.
* :class:`WorldModel`: both together, with terminal/absorbing states and the Eq. 4 backup.
"""

from neurorl.models.reward import (
    GoalReward,
    LastReward,
    LastTransitionReward,
    MeanTransitionReward,
    RewardKind,
    RewardModel,
    make_reward_model,
)
from neurorl.models.transition import Estimate, Prior, TransitionModel, WindowMode
from neurorl.models.world import WorldModel

__all__ = [
    "Estimate",
    "GoalReward",
    "LastReward",
    "LastTransitionReward",
    "MeanTransitionReward",
    "Prior",
    "RewardKind",
    "RewardModel",
    "TransitionModel",
    "WindowMode",
    "WorldModel",
    "make_reward_model",
]
