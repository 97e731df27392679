"""``conditioning``: the three RPE findings, checked on hand-made ``rpe`` tables.

A short trial (5 steps, CS at step 1, US at step 3), 3 conditioning trials and one omission
probe: every delta not set by hand is 0.
"""

import numpy as np
import pandas as pd
import pytest
from claim_tables import claim_with, claims_of

NAME = "conditioning"
CONFIG = {"n_steps": 5, "t_cs": 1, "t_us": 3, "n_trials": 3, "n_omission_trials": 1}
LEARNED = 3  # the last conditioning trial
PROBE = 4  # the omission probe
CS, US = CONFIG["t_cs"], CONFIG["t_us"]

# the paper's picture: error at the US before learning, at the CS after it, a dip at omission
HOLDS = {(1, US): 1.0, (2, 2): 0.3, (2, US): 0.7, (LEARNED, CS): 0.96, (LEARNED, US): 0.01,
         (PROBE, CS): 0.96, (PROBE, US): -0.96}  # fmt: skip


def rpe(deltas: dict, n_trials: int = 4) -> pd.DataFrame:
    """An ``rpe`` table: delta 0 except at the (trial, time) keys of ``deltas``."""
    trials = np.repeat(np.arange(1, n_trials + 1), CONFIG["n_steps"])
    time = np.tile(np.arange(CONFIG["n_steps"]), n_trials)
    delta = [deltas.get((int(k), int(t)), 0.0) for k, t in zip(trials, time, strict=True)]
    return pd.DataFrame({
        "trial": trials, "time": time, "delta": delta, "value": 0.0,
        "reward_omitted": trials > CONFIG["n_trials"], "cs": time == CS, "us": time == US,
    })  # fmt: skip


def run(tmp_path, deltas, **config):
    n_trials = config.get("n_trials", CONFIG["n_trials"]) + config.get("n_omission_trials", 1)
    return claims_of(tmp_path, NAME, {"rpe": rpe(deltas, n_trials)}, **{**CONFIG, **config})


def test_all_three_hold(tmp_path):
    claims = run(tmp_path, HOLDS)
    assert len(claims) == 3
    assert all(c.holds is True for c in claims)
    before = claim_with(claims, "Before learning")
    assert before.measured == "trial 1: delta(US) = 1.000, delta(CS) = 0.000"
    after = claim_with(claims, "After learning")
    assert after.measured == "trial 3: delta(CS) = 0.960, delta(US) = 0.010"
    assert claim_with(claims, "Omitting").measured == "omission trial: delta(US) = -0.960"


@pytest.mark.parametrize(
    ("changes", "which"),
    [
        ({(1, US): 0.5}, "Before learning"),  # the peak must exceed 0.5
        ({(1, CS): 0.01}, "Before learning"),  # the CS is already predicted on trial 1
        ({(LEARNED, CS): 0.5}, "After learning"),  # the error has not moved to the CS
        ({(LEARNED, US): 0.05}, "After learning"),  # the error at the US is not gone
        ({(LEARNED, US): -0.06}, "After learning"),  # nor is a negative one
        ({(PROBE, US): -0.5}, "Omitting"),  # the dip must be below -0.5
        ({(PROBE, US): 0.0, (PROBE, 4): -0.96}, "Omitting"),  # a dip, but not at the US
    ],
)
def test_each_claim_fails_on_its_own(tmp_path, changes, which):
    claims = run(tmp_path, {**HOLDS, **changes})
    assert claim_with(claims, which).holds is False
    assert all(c.holds is True for c in claims if which not in c.claim)


def test_the_claims_read_the_configured_trials(tmp_path):
    # With 2 conditioning trials, trial 2 is the learned one and trial 3 the probe.
    deltas = {(1, US): 1.0, (2, CS): 0.9, (2, US): 0.0, (3, US): -0.9}
    claims = run(tmp_path, deltas, n_trials=2)
    assert all(c.holds is True for c in claims)
    assert "trial 2: delta(CS) = 0.900" in claim_with(claims, "After learning").measured


def test_no_omission_claim_without_probes(tmp_path):
    claims = run(tmp_path, HOLDS, n_omission_trials=0)
    assert [c.holds for c in claims] == [True, True]
    assert not any("Omitting" in c.claim for c in claims)
