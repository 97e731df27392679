"""Stop criteria stop exactly when their definitions say, on hand-built sequences."""

import numpy as np
import pytest

from neurorl.models import WorldModel
from neurorl.replay import (
    ActivationDecay,
    AnyOf,
    BellmanResidualBelow,
    MaxPasses,
    ReplayCapWarning,
    ReplayDidNotConverge,
    StopConfig,
    SumDeltaBelow,
    UntilExhausted,
    ValueTable,
    activation_tau,
    build_stop,
)
from neurorl.rules.planning import bellman_residual

TABLE = ValueTable(np.zeros((3, 2)))


def feed_passes(criterion, passes):
    """Apply passes of (state, action, old, new) to a table; return where the criterion stopped."""
    table = ValueTable(np.zeros((3, 2)))
    criterion.begin(table)
    for p, changes in enumerate(passes, start=1):
        for b, (s, a, old, new) in enumerate(changes, start=1):
            table.rows[s][a] = old  # the hand-built sequence defines the value before the backup
            table.set(s, a, new)
            if criterion.after_backup(s, a, old, new):
                return ("backup", p, b)
        if criterion.after_pass():
            return ("pass", p, len(changes))
    return None


def test_sum_abs_over_a_pass_stops_at_the_first_quiet_pass():
    passes = [
        [(0, 0, 0.0, 0.3), (1, 0, 0.0, 0.3)],  # 0.6
        [(0, 0, 0.3, 0.25), (1, 0, 0.3, 0.32)],  # 0.07 >= 0.05
        [(0, 0, 0.25, 0.26), (1, 0, 0.32, 0.33)],  # 0.02 < 0.05
        [(0, 0, 0.26, 0.26)],
    ]
    assert feed_passes(SumDeltaBelow(0.05), passes) == ("pass", 3, 2)


def test_signed_sum_cancels_where_the_absolute_sum_does_not():
    passes = [[(0, 0, 0.0, 0.5), (1, 0, 0.5, 0.0)], [(0, 0, 0.5, 0.5)]]
    assert feed_passes(SumDeltaBelow(0.01, measure="signed"), passes) == ("pass", 1, 2)
    assert feed_passes(SumDeltaBelow(0.01, measure="abs"), passes) == ("pass", 2, 1)


def test_signed_uses_less_or_equal_and_abs_strictly_less():
    passes = [[(0, 0, 0.0, 0.25), (1, 0, 0.0, 0.25)], [(0, 0, 0.25, 0.25)]]
    assert feed_passes(SumDeltaBelow(0.5, measure="signed"), passes) == ("pass", 1, 2)
    assert feed_passes(SumDeltaBelow(0.5, measure="abs"), passes) == ("pass", 2, 1)


def test_table_measure_is_the_l1_change_of_the_table():
    same_pair = [[(0, 0, 0.0, 0.5), (0, 0, 0.5, 0.0)], [(0, 0, 0.0, 0.0)]]
    assert feed_passes(SumDeltaBelow(0.01, measure="table"), same_pair) == ("pass", 1, 2)
    assert feed_passes(SumDeltaBelow(0.01, measure="abs"), same_pair) == ("pass", 2, 1)
    two_pairs = [[(0, 0, 0.0, 0.5), (1, 0, 0.5, 0.0)], [(0, 0, 0.5, 0.5)]]
    assert feed_passes(SumDeltaBelow(0.01, measure="table"), two_pairs) == ("pass", 2, 1)


def test_window_of_n_backups_ignores_pass_boundaries():
    changes = [0.5, 0.01, 0.01, 0.01, 0.01, 0.01, 0.5]
    criterion = SumDeltaBelow(0.1, window=3)
    criterion.begin(TABLE)
    stops = [criterion.after_backup(0, 0, 0.0, d) or criterion.after_pass() for d in changes]
    assert stops == [False, False, False, False, False, True, False]


def test_activation_decay_on_a_hand_computed_sequence():
    # RB = 2, eps = 0.5 -> tau = 0.5. Iteration 1: act(0,0)=2*0.5=1, crit=1*1=1.
    # 2: act(0,1)=1, act(0,0)=0.5, crit=0.5+0.2=0.7. 3: act(0,1)=0.5, act(0,0)=0.25,
    # crit=0.25+0.1*0.5=0.3 < 0.5: stop.
    criterion = ActivationDecay(0.5, replay_constant=2)
    assert criterion.tau == pytest.approx(0.5)
    criterion.begin(TABLE)
    assert not criterion.after_backup(0, 0, 0.0, 1.0)
    assert criterion.criterion() == pytest.approx(1.0)
    assert not criterion.after_backup(0, 1, 0.0, 0.2)
    assert criterion.criterion() == pytest.approx(0.7)
    assert criterion.after_backup(0, 1, 0.2, 0.3)
    assert criterion.criterion() == pytest.approx(0.3)


def brute_force_activation_stop(sequence, epsilon, rb, shape):
    tau = (epsilon / rb) ** (1 / rb)
    act, delta = np.zeros(shape), np.zeros(shape)
    for c, (s, a, change) in enumerate(sequence, start=1):
        delta[s, a] = abs(change)
        if act[s, a] == 0:
            act[s, a] = rb
        act *= tau
        if (delta * act).sum() < epsilon:
            return c
    return None


@pytest.mark.parametrize("seed", range(6))
def test_activation_decay_matches_the_brute_force_definition(seed):
    rng = np.random.default_rng(seed)
    sequence = [
        (int(rng.integers(3)), int(rng.integers(2)), float(rng.exponential(0.02) * (0.97**c)))
        for c in range(3000)
    ]
    expected = brute_force_activation_stop(sequence, 0.1, 100.0, (3, 2))
    criterion = ActivationDecay(0.1, 100.0)
    criterion.begin(TABLE)
    got = next(
        (c for c, (s, a, d) in enumerate(sequence, 1) if criterion.after_backup(s, a, 0.0, d)), None
    )
    assert expected is not None and got == expected


def test_activation_tau_eq_11():
    assert activation_tau(100, 0.1) == pytest.approx(0.933254300796991)


def random_world(rng, n_states=5, n_actions=2, n=150):
    model = WorldModel(n_states, n_actions)
    for _ in range(n):
        s, a, s2 = (
            int(rng.integers(n_states)),
            int(rng.integers(n_actions)),
            int(rng.integers(n_states)),
        )
        model.observe(s, a, float(rng.random() < 0.3), s2)
    return model


@pytest.mark.parametrize("seed", range(4))
def test_bellman_residual_tracks_eqs_7_8_and_stops_exactly(seed):
    rng = np.random.default_rng(seed)
    model = random_world(rng)
    gamma, epsilon = 0.9, 0.05
    values = ValueTable(rng.random((5, 2)))
    criterion = BellmanResidualBelow(epsilon, model, gamma)
    known = model.transitions.known_pairs()

    def brute_total():
        q = values.to_array()
        residual = bellman_residual(
            q, model.transitions.probabilities, model.rewards.expected, gamma
        )
        return np.abs(residual[known]).sum()

    assert criterion.begin(values) == (brute_total() < epsilon)
    pairs = model.known_pairs()
    for step in range(400):
        s, a = pairs[step % len(pairs)]
        new = model.backup(values.v, s, a, gamma)
        old = values.set(s, a, new)
        stopped = criterion.after_backup(s, a, old, new)
        assert criterion.total() == pytest.approx(brute_total(), abs=1e-9)
        assert stopped == (brute_total() < epsilon)
        if stopped:
            break
    assert stopped


def test_max_passes_stop_warn_raise():
    for on_reach in ("stop", "warn"):
        criterion = MaxPasses(2, on_reach=on_reach)
        criterion.begin(TABLE)
        assert not criterion.after_pass()
        if on_reach == "warn":
            with pytest.warns(ReplayCapWarning, match="2 passes"):
                assert criterion.after_pass()
        else:
            assert criterion.after_pass()
    criterion = MaxPasses(1, on_reach="raise")
    criterion.begin(TABLE)
    with pytest.raises(ReplayDidNotConverge, match="1 passes"):
        criterion.after_pass()


def test_any_of_forwards_every_event_and_stops_on_the_first():
    inner = SumDeltaBelow(0.01, window=2)
    combined = AnyOf(UntilExhausted(), inner, MaxPasses(5))
    combined.begin(TABLE)
    assert not combined.after_backup(0, 0, 0.0, 1.0)
    assert not combined.after_backup(0, 0, 0.0, 1.0)
    assert not combined.after_backup(0, 0, 0.0, 0.001)
    assert combined.after_backup(0, 0, 0.0, 0.001)


def test_build_stop_from_config():
    assert isinstance(build_stop(StopConfig("exhausted")), UntilExhausted)
    assert isinstance(build_stop(StopConfig("none", max_passes=20)), MaxPasses)
    assert isinstance(build_stop(StopConfig("sum_delta", max_passes=3)), AnyOf)
    assert isinstance(build_stop(StopConfig("activation", 0.1)), ActivationDecay)
    with pytest.raises(ValueError, match="needs the world model"):
        build_stop(StopConfig("bellman_residual", 0.01))


@pytest.mark.parametrize("epsilon", [0.0, -0.001, float("nan"), float("inf")])
def test_non_positive_epsilon_raises(epsilon):
    model = WorldModel(2, 1)
    for make in (
        lambda: SumDeltaBelow(epsilon),
        lambda: ActivationDecay(epsilon),
        lambda: BellmanResidualBelow(epsilon, model, 0.9),
        lambda: StopConfig(epsilon=epsilon),
    ):
        with pytest.raises(ValueError, match="epsilon must be a finite number > 0"):
            make()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"window": 0}, "window must be"),
        ({"measure": "l2"}, "measure"),
        ({"kind": "none"}, "needs max_passes"),
        ({"max_passes": 0}, "max_passes must be >= 1"),
        ({"kind": "magic"}, "unknown kind"),
    ],
)
def test_stop_config_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        StopConfig(**kwargs)


def test_value_table_keeps_v_equal_to_the_masked_max():
    rng = np.random.default_rng(5)
    allowed = rng.random((6, 3)) < 0.7
    allowed[:, 0] = True
    table = ValueTable(rng.normal(size=(6, 3)), allowed, zero_value=[False] * 5 + [True])
    for _ in range(500):
        s, a = int(rng.integers(6)), int(rng.integers(3))  # disallowed actions included
        table.set(s, a, float(rng.normal()))
        q = table.to_array()
        expected = np.where(allowed, q, -np.inf).max(axis=1)
        expected[5] = 0.0
        assert table.v == pytest.approx(expected.tolist())


def test_value_table_gives_value_zero_to_states_without_actions():
    allowed = np.array([[True, True], [False, False]])
    table = ValueTable(np.full((2, 2), 5.0), allowed)
    assert table.v == [5.0, 0.0]
    table.set_zero_value(1, False)  # still no action: stays 0
    assert table.v[1] == 0.0
    with pytest.raises(ValueError, match="zero_value has shape"):
        ValueTable(np.zeros((2, 2)), zero_value=[True])
