"""Arbitration rules (Eqs. 12-13), the low-pass filter and the meta-controller's lifecycle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from neurorl.agents.meta_controller import (
    EntropyAndCost,
    EntropyOnly,
    ExpertStats,
    FixedExpert,
    MetaController,
    RandomArbitration,
)
from neurorl.rules.arbitration import (
    ENTROPY_FLOOR,
    activation_decay,
    entropy_and_cost_expertise,
    entropy_bits,
    low_pass,
    normalised_entropy,
    select_expert,
)

# --- pure functions -----------------------------------------------------------------------


def test_low_pass_hand_values() -> None:
    assert low_pass(0.0, 1.0, 0.6) == pytest.approx(0.6)
    assert low_pass(0.6, 1.0, 0.6) == pytest.approx(0.84)
    # Repeated application converges geometrically: 1 - (1 - w)^n.
    f = 0.0
    for _ in range(5):
        f = float(low_pass(f, 1.0, 0.67))
    assert f == pytest.approx(1 - 0.33**5)
    np.testing.assert_allclose(low_pass([0.5, 0.5], [1.0, 0.0], 0.5), [0.75, 0.25])
    with pytest.raises(ValueError, match="filter weight"):
        low_pass(0.0, 1.0, 1.5)


def test_entropy_hand_values() -> None:
    assert entropy_bits(np.full(8, 1 / 8)) == pytest.approx(3.0)
    assert normalised_entropy(np.full(8, 1 / 8)) == pytest.approx(1.0)
    # One-hot: the seven zeros count as 1e-7 each (Eq. 12, reference code).
    expected = -7 * ENTROPY_FLOOR * math.log2(ENTROPY_FLOOR)
    assert entropy_bits(np.eye(8)[3]) == pytest.approx(expected)
    # Rows are renormalised first.
    assert entropy_bits([2.0, 2.0]) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        entropy_bits([0.0, 0.0])


def test_eq13_certain_mf_lets_the_cheap_expert_win() -> None:
    # H_MF ~ 0 bits: coeff = exp(-0) = 1, cost counts fully.
    ex = entropy_and_cost_expertise([0.5, 0.0], [100.0, 1.0], 8, mf_entropy=0.0, kappa=1.0)
    np.testing.assert_allclose(ex, [-(0.5 / 3 + 1.0), -(0.0 + 0.01)])
    assert int(np.argmax(ex)) == 1


def test_eq13_uncertain_mf_lets_entropy_decide() -> None:
    # H_MF = 3 bits: coeff = e^-3, entropy dominates and the certain MB wins despite its cost.
    ex = entropy_and_cost_expertise([0.3, 3.0], [100.0, 1.0], 8, mf_entropy=3.0, kappa=1.0)
    coeff = math.exp(-3.0)
    np.testing.assert_allclose(ex, [-(0.1 + coeff * 1.0), -(1.0 + coeff * 0.01)])
    assert int(np.argmax(ex)) == 0


def test_eq13_zero_costs_and_literal_form() -> None:
    ex = entropy_and_cost_expertise([1.5, 3.0], [0.0, 0.0], 8, mf_entropy=3.0)
    np.testing.assert_allclose(ex, [-0.5, -1.0])
    literal = entropy_and_cost_expertise([1.5, 3.0], [2.0, 0.5], 8, 3.0, 0.5, "literal_eq13")
    np.testing.assert_allclose(literal, [-(1.5 + 1.0), -(3.0 + 0.25)])
    with pytest.raises(ValueError, match="costs"):
        entropy_and_cost_expertise([1.0, 1.0], [-1.0, 0.0], 8, 1.0)


def test_selection_ties_and_softmax_frequencies() -> None:
    rng = np.random.default_rng(0)
    wins = [select_expert([-0.5, -0.5], rng, "argmax") for _ in range(4000)]
    assert 0.46 < np.mean(wins) < 0.54
    assert select_expert([-0.1, -0.9], rng, "argmax") == 0
    # softmax(50 * [0, -0.02]) gives expert 0 with probability 1/(1+e^-1) = 0.731.
    wins = [select_expert([0.0, -0.02], rng, "softmax", 50.0) for _ in range(4000)]
    assert abs((1 - np.mean(wins)) - 1 / (1 + math.exp(-1))) < 0.03


def test_activation_decay_eq11() -> None:
    assert activation_decay(100, 0.1) == pytest.approx(0.933254, abs=1e-6)
    assert activation_decay(100, 0.1) ** 100 * 100 == pytest.approx(0.1)


def test_arbitration_objects() -> None:
    rng = np.random.default_rng(1)
    stats = ExpertStats(np.array([0.3, 3.0]), np.array([100.0, 1.0]), 8, mf_index=1)
    assert EntropyAndCost(selection="argmax")(stats, rng) == 0
    certain_mf = ExpertStats(np.array([0.5, 0.0]), np.array([100.0, 1.0]), 8, mf_index=1)
    assert EntropyAndCost(selection="argmax")(certain_mf, rng) == 1
    assert EntropyOnly(selection="argmax")(stats, rng) == 0
    assert FixedExpert(1)(stats, rng) == 1
    with pytest.raises(IndexError):
        FixedExpert(2)(stats, rng)
    draws = [RandomArbitration()(stats, rng) for _ in range(2000)]
    assert 0.45 < np.mean(draws) < 0.55


# --- the meta-controller with mock experts --------------------------------------------------


class MockExpert:
    """Records every call; plans cost ``plan_cost`` backups; fixed decision distribution."""

    def __init__(
        self, name: str, log: list[tuple[object, ...]], probs: np.ndarray, plan_cost: int
    ) -> None:
        self.name = name
        self.q_values = np.zeros((4, 2))
        self.log = log
        self.probs = probs
        self.plan_cost = plan_cost

    def learn(self, state: int, action: int, reward: float, next_state: int) -> None:
        self.log.append((self.name, "learn", state, action, reward, next_state))

    def reward_received(self, state: int) -> None:
        self.log.append((self.name, "reward", state))

    def plan(self, budget: int | None = None) -> dict[str, float]:
        self.log.append((self.name, "plan", budget))
        return {"plan/backups": float(self.plan_cost), "plan/passes": 0.0, "plan/seconds": 0.0}

    def action_probabilities(self, state: int) -> np.ndarray:
        self.log.append((self.name, "decide", state))
        return self.probs


def _mocks(winner: int) -> tuple[MetaController, list[tuple[object, ...]]]:
    log: list[tuple[object, ...]] = []
    mb = MockExpert("mb", log, np.array([1.0, 0.0]), plan_cost=9)  # always action 0
    mf = MockExpert("mf", log, np.array([0.0, 1.0]), plan_cost=0)  # always action 1
    mc = MetaController([mb, mf], FixedExpert(winner), 4, 2, np.random.default_rng(0), 0.5)
    return mc, log


def test_lifecycle_exact_sequence_of_transitions() -> None:
    mc, log = _mocks(winner=1)  # MF chooses; MB must still learn every executed transition
    assert mc.begin_episode(0, {}) == 1
    assert mc.step(0.0, 1, {}) == 1
    assert mc.step(1.0, 2, {}) == 1  # reward on entering the goal 2
    assert mc.step(0.0, 0, {}) == 1  # the teleport back: not learned
    assert mc.step(0.0, 1, {}) == 1
    mc.end_episode(0.0, 3, terminated=False)
    learned = [e for e in log if e[1] in ("learn", "reward")]
    assert learned == [
        ("mb", "learn", 0, 1, 0.0, 1),
        ("mf", "learn", 0, 1, 0.0, 1),
        ("mb", "reward", 2),
        ("mf", "reward", 2),
        ("mb", "learn", 1, 1, 1.0, 2),
        ("mf", "learn", 1, 1, 1.0, 2),
        ("mb", "learn", 0, 1, 0.0, 1),
        ("mf", "learn", 0, 1, 0.0, 1),
        ("mb", "learn", 1, 1, 0.0, 3),
        ("mf", "learn", 1, 1, 0.0, 3),
    ]


def test_first_visit_everyone_plans_then_only_the_winner() -> None:
    mc, log = _mocks(winner=1)
    mc.begin_episode(0, {})
    assert [e for e in log if e[1] == "plan"] == [("mb", "plan", None), ("mf", "plan", None)]
    # Both costs filtered on the first visit: 0.5 * (9 + 1) and 0.5 * (0 + 1).
    np.testing.assert_allclose(mc.filtered_costs[:, 0], [5.0, 0.5])
    assert mc.last_cost == pytest.approx(11.0)
    log.clear()
    mc.step(0.0, 0, {})  # second visit of state 0: only MF plans
    assert [e for e in log if e[1] == "plan"] == [("mf", "plan", None)]
    np.testing.assert_allclose(mc.filtered_costs[:, 0], [5.0, 0.75])  # MB's cost unchanged
    assert mc.last_cost == pytest.approx(1.0)
    # Both decision distributions are filtered every step.
    np.testing.assert_allclose(mc.filtered_probabilities[0, 0], [0.875, 0.125])
    np.testing.assert_allclose(mc.filtered_probabilities[1, 0], [0.125, 0.875])
    assert mc.metrics() == {
        "mb/backups": 9.0,
        "mb/decisions": 0.0,
        "mf/backups": 0.0,
        "mf/decisions": 2.0,
    }


def test_reference_cost_accounting_reads_the_stored_filter() -> None:
    log: list[tuple[object, ...]] = []
    mb = MockExpert("mb", log, np.array([1.0, 0.0]), plan_cost=9)
    mc = MetaController(
        [mb], FixedExpert(0), 4, 2, np.random.default_rng(0), 0.5, cost_accounting="reference"
    )
    mc.begin_episode(0, {})
    assert mc.last_cost == 0.0  # stored value before the first plan
    mc.step(0.0, 0, {})
    assert mc.last_cost == pytest.approx(5.0)


def test_constructor_errors() -> None:
    log: list[tuple[object, ...]] = []
    a = MockExpert("mf", log, np.array([1.0, 0.0]), 0)
    with pytest.raises(ValueError, match="unique"):
        MetaController([a, a], FixedExpert(0), 4, 2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="cost"):
        MetaController([a], FixedExpert(0), 4, 2, np.random.default_rng(0), cost="joules")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one"):
        MetaController([], FixedExpert(0), 4, 2, np.random.default_rng(0))
