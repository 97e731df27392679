"""``massi2022-hybrid``: the section 4.2 findings, checked on hand-made ``summary``/``steps``.

``summary`` holds three runs per agent whose cumulative reward and cost are the agent's median
-1, +0 and +1, so the medians (the numbers every Fig. 9C claim compares) are the values below.
``steps`` holds only the actions the claims read: some rewarded actions in the 200 before the
goal switch (action 1601), in the 200 after it, and from action 2500 on.
"""

import pandas as pd
import pytest
from claim_tables import claim_with, claims_of

NAME = "massi2022-hybrid"
HYBRID = "mbmf-mb100-mf100"
RUNS = (0, 1, 2)

# (median reward, median cost). Normalised by the medians' min and max (reward 10-40, cost
# 0-1000), as (cost, reward): mf (0, 0), mf-replay (0.1, 0.167), mf-replay-200 (0.15, 0.667),
# mb (1, 1), hybrid (0.2, 0.867); Chebyshev distances to (0, 1): 1, 0.833, 0.333, 1 and 0.2.
# Sorted by cost, the rewards only increase: every agent is on the Pareto front.
HOLDS = {
    "mf": (10, 0),
    "mf-replay": (15, 100),  # 1.5 x the MF reward
    "mf-replay-200": (30, 150),  # 3.0 x the MF reward
    "mb": (40, 1000),
    HYBRID: (36, 200),
}
# Normalised (reward 10-45, cost 50-1000), as (cost, reward): mf (0.053, 0), mf-replay
# (0, 0.286), mf-replay-200 (0.263, 0.714), mb (0.368, 0.857), hybrid (1, 1). mf-replay has a
# lower cost and a higher reward than mf, which falls off the Pareto front; the hybrid collects
# the most reward at the highest cost; mf-replay-200 (3.5 x MF) is the closest to (0, 1)
# (Chebyshev max(0.263, 1 - 0.714) = 0.286).
FAILS = {
    "mf": (10, 100),
    "mf-replay": (20, 50),
    "mf-replay-200": (35, 300),
    "mb": (40, 400),
    HYBRID: (45, 1000),
}


def summary(medians: dict) -> pd.DataFrame:
    rows = [
        {"agent": agent, "run": run, "cumulative_reward": float(reward + run - 1),
         "cumulative_cost": float(cost + (run - 1) * (cost > 0)),
         "cumulative_backups": 0, "cumulative_seconds": 0.0}
        for agent, (reward, cost) in medians.items()
        for run in RUNS
    ]  # fmt: skip
    return pd.DataFrame(rows)


def steps(counts: dict) -> pd.DataFrame:
    """Per agent and run, ``counts[agent] = (before, after, late)`` rewarded actions in the 200
    actions before the switch, the 200 after it and from action 2500, and one unrewarded action
    in each of these spans (so that every agent appears in all three)."""
    rows = []
    for agent, spans in counts.items():
        for run in RUNS:
            for start, count in zip((1401, 1601, 2500), spans, strict=True):
                for k in range(count + 1):
                    rows.append({
                        "agent": agent, "run": run, "iteration": start + k,
                        "reward": float(k < count), "expert": "mb", "cost": 1.0,
                        "backups": 0, "seconds": 0.0,
                    })  # fmt: skip
    return pd.DataFrame(rows)


SLOWING = {agent: (4, 1, 3) for agent in HOLDS} | {HYBRID: (4, 1, 5)}


def run(tmp_path, medians, counts):
    tables = {"summary": summary(medians), "steps": steps(counts)}
    return claims_of(tmp_path, NAME, tables)


def test_all_claims_hold(tmp_path):
    claims = run(tmp_path, HOLDS, SLOWING)
    assert len(claims) == 7
    assert all(c.holds is True for c in claims), [c for c in claims if c.holds is not True]
    most = claim_with(claims, "MB only")
    assert most.measured == "median reward 40 (max 40, mb), median cost 1000 (max 1000, mb)"
    least = claim_with(claims, "MF without replay")
    assert least.measured == "median reward 10 (min 10, mf), median cost 0 (min 0, mf)"
    replay = claim_with(claims, "roughly doubles")
    assert replay.measured == "mf-replay/mf = 1.50, mf-replay-200/mf = 3.00"
    closest = claim_with(claims, "closest to the optimal point")
    assert closest.measured.startswith("Chebyshev distances: mbmf-mb100-mf100 0.20, ")
    assert closest.measured.endswith("mb 1.00, mf 1.00") or closest.measured.endswith(
        "mf 1.00, mb 1.00"
    )
    slows = claim_with(claims, "slows down")
    assert "mb 4.0/1.0" in slows.measured
    late = claim_with(claims, "From about action 2500")
    assert late.measured.endswith("mbmf-mb100-mf100 5.0")
    front = claim_with(claims, "Pareto front")
    assert front.measured == (
        "Pareto front: ['mb', 'mbmf-mb100-mf100', 'mf', 'mf-replay', 'mf-replay-200']"
    )


def test_all_claims_fail(tmp_path):
    # mb does not slow down (4 rewards per run before and after); mb is faster after action 2500
    counts = SLOWING | {"mb": (4, 4, 6)}
    claims = run(tmp_path, FAILS, counts)
    assert len(claims) == 7
    assert all(c.holds is False for c in claims), [c for c in claims if c.holds is not False]
    most = claim_with(claims, "MB only")
    assert most.measured == (
        "median reward 40 (max 45, mbmf-mb100-mf100), median cost 400 (max 1000, mbmf-mb100-mf100)"
    )
    least = claim_with(claims, "MF without replay")
    assert least.measured == "median reward 10 (min 10, mf), median cost 100 (min 50, mf-replay)"
    assert claim_with(claims, "roughly doubles").measured == (
        "mf-replay/mf = 2.00, mf-replay-200/mf = 3.50"
    )
    closest = claim_with(claims, "closest to the optimal point")
    assert closest.measured.startswith("Chebyshev distances: mf-replay-200 0.29, mb 0.37, ")
    assert "mb 4.0/4.0" in claim_with(claims, "slows down").measured
    assert claim_with(claims, "From about action 2500").measured.endswith("mb 6.0")
    front = claim_with(claims, "Pareto front")
    assert front.measured == (
        "Pareto front: ['mb', 'mbmf-mb100-mf100', 'mf-replay', 'mf-replay-200']"
    )


@pytest.mark.parametrize(
    ("changes", "which"),
    [
        ({"mb": (40, 999), "mf-replay": (15, 1000)}, "MB only"),  # most reward, not most cost
        ({"mf": (16, 0)}, "MF without replay"),  # cheapest but not the least reward
        ({"mf-replay": (14, 100)}, "roughly doubles"),  # 1.4 x is not about twice
        ({"mf-replay-200": (31, 150)}, "roughly doubles"),  # nor 3.1 x
    ],
)
def test_each_comparison_fails_on_its_own(tmp_path, changes, which):
    claims = run(tmp_path, HOLDS | changes, SLOWING)
    assert claim_with(claims, which).holds is False


def test_an_agent_without_reward_after_the_switch_has_slowed(tmp_path):
    table = steps(SLOWING)
    table = table[~((table["agent"] == "mf") & table["iteration"].between(1601, 1800))]
    claims = claims_of(tmp_path, NAME, {"summary": summary(HOLDS), "steps": table})
    slows = claim_with(claims, "slows down")
    assert slows.holds is True
    assert "mf 4.0/0.0" in slows.measured


def test_claims_of_absent_agents_are_skipped(tmp_path):
    # only the two pure agents: no replay ratio, no Chebyshev ranking, no late-reward claim
    claims = run(tmp_path, {"mf": (10, 0), "mb": (40, 1000)}, {"mf": (2, 1, 1), "mb": (4, 1, 3)})
    assert [c.holds for c in claims] == [True, True, True, True]
    assert [c.claim.split(" ")[0] for c in claims] == ["MB", "MF", "Every", "Pure"]
