"""Malformed or truncated robot files are refused with their name and line, anywhere in the file."""

import pytest

from neurorl.data import bundled_root, export_data
from neurorl.robot.data_check import check_experiment_data, check_file
from neurorl.robot.formats import RobotDataError, load_transition_counts

COUNTS = "Massi2022/transitions.txt"


@pytest.fixture
def data_copy(tmp_path):
    root = tmp_path / "data"
    export_data(root)
    return root


def _lines(root):
    return (root / COUNTS).read_text().splitlines(keepends=True)


def test_the_shipped_counts_pass_with_their_partial_last_line():
    counts = load_transition_counts(bundled_root() / COUNTS)
    assert counts.skipped_lines == (len(_lines(bundled_root())),)
    assert check_experiment_data("massi2022-circular", bundled_root()) == [
        COUNTS,
        "Massi2022/transitions_stochastic.txt",
        "Massi2022/transitions_deterministic.txt",
        "Massi2022/state_coords_derived.csv",
        "Massi2022/map1.pgm",
    ]


def test_a_letter_in_a_number_at_line_100_is_refused_with_file_and_line(data_copy):
    lines = _lines(data_copy)
    s0, a, s1, count = lines[99].split(",")
    lines[99] = f"{s0},{a},{s1}x1,{count}"
    (data_copy / COUNTS).write_text("".join(lines))
    with pytest.raises(RobotDataError) as info:
        check_experiment_data("massi2022-circular", data_copy)
    assert str(info.value) == f"{data_copy / COUNTS}:100: state s1 '{s1}x1' is not a number"


@pytest.mark.parametrize("partial", [True, False], ids=["mid-line", "line-boundary"])
def test_a_file_truncated_in_the_middle_is_refused_at_the_cut(data_copy, partial):
    lines = _lines(data_copy)
    kept = "".join(lines[:500]) + (lines[500][:4] if partial else "")
    (data_copy / COUNTS).write_text(kept)
    with pytest.raises(RobotDataError) as info:
        check_file(data_copy, COUNTS)
    message = str(info.value)
    cut = 501 if partial else 500
    assert message.startswith(f"{data_copy / COUNTS}:{cut}: ")
    assert "have no outgoing count: 25," in message and "looks truncated" in message
    if partial:
        assert f"partial line {lines[500][:4]!r}" in message
    # the loader alone refuses it too, not only the experiment's check
    with pytest.raises(RobotDataError, match=f":{cut}: .*looks truncated"):
        load_transition_counts(data_copy / COUNTS)


def test_a_partial_line_before_the_last_is_refused(data_copy):
    lines = _lines(data_copy)
    lines[300] = lines[300].split(",")[0] + "\n"
    (data_copy / COUNTS).write_text("".join(lines))
    with pytest.raises(RobotDataError, match=r"transitions\.txt:301: expected 4 comma-separated"):
        load_transition_counts(data_copy / COUNTS)


def test_an_invalid_mdp_built_from_a_file_names_the_file(data_copy):
    """Every line of the file parses, but state 25's exits all lead out of the 36-state maze."""
    lines = _lines(data_copy)
    moved, seen = [], set()
    for line in lines:
        fields = line.split(",")
        if len(fields) == 4 and fields[0] == "25":
            if fields[1] in seen:  # one line per action: (25, a, 40) must not repeat
                continue
            seen.add(fields[1])
            fields[2] = "40"
        moved.append(",".join(fields))
    (data_copy / COUNTS).write_text("".join(moved))
    load_transition_counts(data_copy / COUNTS)  # the format itself is fine
    with pytest.raises(RobotDataError) as info:
        check_file(data_copy, COUNTS)
    message = str(info.value)
    assert message.startswith(f"{data_copy / COUNTS}: the MDP built from this file is invalid: ")
    assert "25" in message


def test_experiments_without_data_check_nothing(tmp_path):
    assert check_experiment_data("td-chain", tmp_path / "absent") == []
