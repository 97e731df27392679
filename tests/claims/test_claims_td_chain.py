"""``td-chain``: the lecture's TD(0) numbers, checked on hand-made ``updates`` tables."""

import pandas as pd
import pytest
from claim_tables import claims_of

NAME = "td-chain"

# (trial, state, delta, value_after) of the lecture's first two trials on a 3-state chain
LECTURE = [
    (1, 0, 0.0, 0.0),
    (1, 1, 0.0, 0.0),
    (1, 2, 1.0, 0.9),
    (2, 0, 0.0, 0.0),
    (2, 1, 0.81, 0.729),
    (2, 2, 0.1, 0.99),
]


def updates(rows, offset: int = 0) -> pd.DataFrame:
    """An ``updates`` table; ``offset`` shifts the states (a longer chain, same last states)."""
    frame = pd.DataFrame(rows, columns=["trial", "state", "delta", "value_after"])
    frame["state"] += offset
    frame["step"] = frame["state"]
    frame["next_state"] = frame["state"] + 1
    frame["reward"] = (frame["state"] == frame["state"].max()).astype(float)
    frame["value_before"] = frame["value_after"] - 0.9 * frame["delta"]
    return frame


def test_lecture_numbers_hold(tmp_path):
    (claim,) = claims_of(tmp_path, NAME, {"updates": updates(LECTURE)})
    assert claim.holds is True
    assert claim.figure == "td_chain.png"
    assert claim.measured == (
        "trial 1: delta 1, V 0.9; trial 2: delta 0.81, V 0.729, then delta 0.1, V 0.99"
    )


def test_claim_reads_the_last_two_states_of_a_longer_chain(tmp_path):
    # States 0 and 1 of a 5-state chain stay at 0; the lecture's numbers sit on states 2 and 3.
    early = [(t, s, 0.0, 0.0) for t in (1, 2) for s in (0, 1)]
    rows = [*early, *((t, s + 2, d, v) for t, s, d, v in LECTURE if s > 0)]
    (claim,) = claims_of(tmp_path, NAME, {"updates": updates(rows)}, n_states=5)
    assert claim.holds is True


@pytest.mark.parametrize(
    ("index", "delta", "value", "shown"),
    [
        (2, 1.0, 0.8, "V 0.8;"),  # trial 1's value is not 0.9
        (4, 0.81, 0.72, "V 0.72,"),  # the slide's rounded 0.72 instead of 0.729
        (5, 0.101, 0.99, "delta 0.101,"),  # an error off by 1e-3
        (5, 0.0, 0.9, "delta 0, V 0.9"),  # trial 2 did not update the last state
    ],
)
def test_other_numbers_fail(tmp_path, index, delta, value, shown):
    rows = list(LECTURE)
    rows[index] = (*rows[index][:2], delta, value)
    (claim,) = claims_of(tmp_path, NAME, {"updates": updates(rows)})
    assert claim.holds is False
    assert shown in claim.measured
