"""Pure tabular update rules and action-selection functions.

Everything here is a pure numpy function: inputs are never mutated, and every function
broadcasts over leading batch axes so that many agents (or many seeds) update at once.
Agents apply the returned errors themselves, e.g. ``q[s, a] += alpha * td``.
"""

from neurorl.rules.linear import linear_q_update, linear_q_values
from neurorl.rules.planning import (
    arrival_priority,
    bellman_residual,
    policy_evaluation,
    prioritized_sweeping_priority,
    q_value_backup,
    sample_weighted_priority,
    state_values,
    value_iteration,
)
from neurorl.rules.selection import (
    epsilon_greedy_probabilities,
    greedy_random_tiebreak,
    sample_categorical,
    sample_epsilon_greedy,
    sample_softmax,
    softmax_probabilities,
)
from neurorl.rules.td import (
    actor_critic_td,
    apply_actor_critic,
    expected_sarsa_td,
    q_learning_td,
    sarsa_td,
    td0_error,
    td0_update,
)

__all__ = [
    "actor_critic_td",
    "apply_actor_critic",
    "arrival_priority",
    "bellman_residual",
    "epsilon_greedy_probabilities",
    "expected_sarsa_td",
    "greedy_random_tiebreak",
    "linear_q_update",
    "linear_q_values",
    "policy_evaluation",
    "prioritized_sweeping_priority",
    "q_learning_td",
    "q_value_backup",
    "sample_categorical",
    "sample_epsilon_greedy",
    "sample_softmax",
    "sample_weighted_priority",
    "sarsa_td",
    "softmax_probabilities",
    "state_values",
    "td0_error",
    "td0_update",
    "value_iteration",
]
