"""``pool-offline-rl``: the report's findings, checked on hand-made ``summary``, alpha-selection
and ``adaptation`` tables.

The adaptation curves are 5 trials per block over blocks 1-10; the fits use blocks 4-9 (no agent
curve in the table), 30 trials. A linear curve is ``0.2 x`` and an exponential one
``5 (1 - exp(-0.2 x))`` (x: trials since the rotation), each with an alternating +-0.05 wobble so
that no fit is exact (a zero residual has no AIC): the line's AIC beats the exponential's on the
linear curve (same residual, one parameter fewer) and loses by far on the exponential curve.
"""

import numpy as np
import pandas as pd
import pytest
from claim_tables import claim_with, claims_of

NAME = "pool-offline-rl"
TRIALS_PER_BLOCK = 5


def summary(human: float | None, algorithms: dict) -> pd.DataFrame:
    """The ``summary`` table: the human rate once, then per algorithm its metrics."""
    rows = [] if human is None else [("human", "human_test_success_rate", human)]
    rows += [(algo, m, v) for algo, metrics in algorithms.items() for m, v in metrics.items()]
    return pd.DataFrame(rows, columns=["source", "metric", "value"])


def selection(rates: dict) -> pd.DataFrame:
    return pd.DataFrame({
        "alpha": list(rates), "validation_success_rate": list(rates.values()),
        "n_fit_shots": 100, "n_validation_shots": 25, "steps": 60,
    })  # fmt: skip


def linear(x):
    return 0.2 * x


def exponential(x):
    return 5.0 * (1.0 - np.exp(-0.2 * x))


def adaptation(shapes: dict) -> pd.DataFrame:
    """Human curves of each group: flat at 0 before block 4, ``shape(x)`` from it on."""
    frames = []
    trial = np.arange(1, 10 * TRIALS_PER_BLOCK + 1)
    block = (trial - 1) // TRIALS_PER_BLOCK + 1
    x = np.clip(trial - (3 * TRIALS_PER_BLOCK + 1), 0, None).astype(float)
    wobble = 0.05 * (-1.0) ** trial
    for group, shape in shapes.items():
        frames.append(pd.DataFrame({
            "group": group, "trial": trial, "mean": shape(x) + wobble, "sem": 0.1,
            "size": 10.0, "block": block, "source": "human", "step": np.nan,
            "simulator_success_rate": np.nan,
        }))  # fmt: skip
    return pd.concat(frames, ignore_index=True)


ALGOS = {
    "td3bc": {"test_success_rate": 0.38, "simulator_success_rate": 0.5, "alpha": 2.5},
    "cql": {"test_success_rate": 0.45, "simulator_success_rate": 0.6},
}


def run(tmp_path, human=0.4, algos=ALGOS, rates=None, shapes=None):
    tables = {"summary": summary(human, algos)}
    if rates is not None:
        tables["td3bc_alpha_selection"] = selection(rates)
    if shapes is not None:
        tables["adaptation"] = adaptation(shapes)
    return claims_of(tmp_path, NAME, tables)


def success(claims, algo):
    (claim,) = [c for c in claims if "test success" in c.claim and c.measured.startswith(algo)]
    return claim


def test_all_claims_hold(tmp_path):
    shapes = {"reward": linear, "error": exponential}
    claims = run(tmp_path, rates={0.2: 0.5, 2.5: 0.7, 10.0: 0.6}, shapes=shapes)
    assert len(claims) == 4
    assert all(c.holds is True for c in claims), [c for c in claims if c.holds is not True]
    assert success(claims, "td3bc").measured == (
        "td3bc: metric 0.380, simulator 0.500; humans (recorded) 0.400"
    )
    alpha = claim_with(claims, "arg-max of the validation success")
    assert alpha.measured == (
        "validation success by alpha 0.2: 0.500, 2.5: 0.700, 10: 0.600; selected 2.5, used 2.5"
    )
    assert claim_with(claims, "roughly linear").measured == "error: exponential, reward: linear"


def test_all_claims_fail(tmp_path):
    algos = {
        "td3bc": {**ALGOS["td3bc"], "test_success_rate": 0.34, "alpha": 0.2},
        "cql": {**ALGOS["cql"], "test_success_rate": 0.1},
    }
    shapes = {"reward": exponential, "error": linear}
    claims = run(tmp_path, algos=algos, rates={0.2: 0.5, 2.5: 0.7}, shapes=shapes)
    assert len(claims) == 4
    assert all(c.holds is False for c in claims), [c for c in claims if c.holds is not False]
    assert "metric 0.340" in success(claims, "td3bc").measured
    assert "selected 2.5, used 0.2" in claim_with(claims, "arg-max").measured
    assert claim_with(claims, "roughly linear").measured == "error: linear, reward: exponential"


@pytest.mark.parametrize(
    ("rate", "holds"),
    [(0.36, True), (0.4, True), (0.9, True), (0.34, False), (0.0, False)],
)
def test_success_is_compared_with_the_humans_minus_5_points(tmp_path, rate, holds):
    claims = run(tmp_path, algos={"td3bc": {"test_success_rate": rate}})
    (claim,) = claims
    assert claim.holds is holds
    assert f"metric {rate:.3f}" in claim.measured
    assert "simulator nan" in claim.measured


def test_success_without_a_human_rate_does_not_hold(tmp_path):
    (claim,) = run(tmp_path, human=None, algos={"td3bc": {"test_success_rate": 0.5}})
    assert claim.holds is not True
    assert "humans (recorded) nan" in claim.measured


def test_alpha_ties_select_the_first_in_grid_order(tmp_path):
    algos = {"td3bc": {**ALGOS["td3bc"], "alpha": 0.2}}
    claims = run(tmp_path, algos=algos, rates={0.2: 0.7, 2.5: 0.7})
    assert claim_with(claims, "arg-max").holds is True
    claims = run(tmp_path / "2.5", algos={"td3bc": {"alpha": 2.5}}, rates={0.2: 0.7, 2.5: 0.7})
    assert claim_with(claims, "arg-max").holds is False


@pytest.mark.parametrize(
    ("shapes", "shown"),
    [
        ({"reward": linear, "error": linear}, "error: linear, reward: linear"),
        ({"reward": exponential, "error": exponential}, "error: exponential, reward: exponential"),
    ],
)
def test_adaptation_needs_both_shapes(tmp_path, shapes, shown):
    claim = claim_with(run(tmp_path, shapes=shapes), "roughly linear")
    assert claim.holds is False
    assert claim.measured == shown


def test_adaptation_without_a_best_fit_is_undecided(tmp_path, monkeypatch):
    # fit_adaptation marks one best model per group, so real tables cannot reach this branch;
    # the fits are replaced by hand with a table in which no model is marked best.
    import neurorl.analysis.pool_offline_rl as analysis

    fits = pd.DataFrame({"group": ["reward", "reward"], "model": ["linear", "exponential"],
                         "aic": [1.0, 2.0], "best": [False, False]})  # fmt: skip
    monkeypatch.setattr(analysis, "adaptation_fits", lambda results: fits)
    claim = claim_with(run(tmp_path), "roughly linear")
    assert claim.holds is None
    assert claim.measured == ""


def test_no_optional_claims_without_their_tables(tmp_path):
    claims = run(tmp_path)
    assert [c.claim.split(" ")[1] for c in claims] == ["agent's", "agent's"]
