"""The errors of `neurorl run` as a researcher meets them: the data are checked before any unit
starts, and the message names the file and line, printed verbatim (no markup, no traceback)."""

import pytest
from typer.testing import CliRunner

from neurorl.cli.main import app
from neurorl.data import export_data

runner = CliRunner()
COUNTS = "Massi2022/transitions.txt"


@pytest.fixture
def data_copy(tmp_path, monkeypatch):
    root = tmp_path / "data"
    export_data(root)
    monkeypatch.setenv("NEURORL_DATA", str(root))
    monkeypatch.delenv("NEURORL_DEBUG", raising=False)
    return root


def _run(tmp_path, *extra):
    out = tmp_path / "run"
    args = ["run", "massi2022-circular", "--quick", "--workers", "2", "--out", str(out), *extra]
    return runner.invoke(app, args), out


def test_a_letter_at_line_100_is_refused_before_any_unit_starts(tmp_path, data_copy):
    lines = (data_copy / COUNTS).read_text().splitlines(keepends=True)
    s0, a, s1, count = lines[99].split(",")
    lines[99] = f"{s0},{a},{s1}x1,{count}"
    (data_copy / COUNTS).write_text("".join(lines))
    result, out = _run(tmp_path)
    assert result.exit_code == 2
    assert result.output == (
        "error: massi2022-circular: input data refused before any unit started: "
        f"{data_copy / COUNTS}:100: state s1 '{s1}x1' is not a number\n"
    )
    assert not out.exists()  # nothing was written, no unit ran


def test_a_truncated_counts_file_is_refused_with_its_name_and_line(tmp_path, data_copy):
    lines = (data_copy / COUNTS).read_text().splitlines(keepends=True)
    (data_copy / COUNTS).write_text("".join(lines[:500]) + lines[500][:4])
    result, out = _run(tmp_path)
    assert result.exit_code == 2
    assert f"{data_copy / COUNTS}:501: 16 state(s) have no outgoing count" in result.output
    assert "looks truncated" in result.output and "Traceback" not in result.output
    assert "units failed" not in result.output and not out.exists()
    check = runner.invoke(app, ["data", "check", str(data_copy)])
    assert check.exit_code == 2 and f"{data_copy / COUNTS}:501: " in check.output


def test_debug_shows_the_traceback(tmp_path, data_copy):
    (data_copy / COUNTS).write_text("0,0,1,x\n")
    result = runner.invoke(app, ["--debug", "run", "massi2022-circular", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "Traceback (most recent call last)" in result.output
    assert f"{data_copy / COUNTS}:1: count 'x' is not a number" in result.output


def test_an_incomplete_data_folder_is_refused_before_the_run(tmp_path, data_copy):
    (data_copy / COUNTS).unlink()
    result, out = _run(tmp_path)
    assert result.exit_code == 2
    assert "input data refused before any unit started" in result.output
    assert f"it lacks {COUNTS}" in result.output and not out.exists()


def test_an_invalid_mdp_from_a_data_file_names_the_file(tmp_path, data_copy):
    """Each line parses, but state 25's exits all lead out of the 36-state maze."""
    moved, seen = [], set()
    for line in (data_copy / COUNTS).read_text().splitlines(keepends=True):
        fields = line.split(",")
        if len(fields) == 4 and fields[0] == "25":
            if fields[1] in seen:
                continue
            seen.add(fields[1])
            fields[2] = "40"
        moved.append(",".join(fields))
    (data_copy / COUNTS).write_text("".join(moved))
    result, out = _run(tmp_path)
    assert result.exit_code == 2
    assert result.output == (
        "error: massi2022-circular: input data refused before any unit started: "
        f"{data_copy / COUNTS}: the MDP built from this file is invalid: "
        "massi2022-circular-deterministic: state 25 has no allowed action\n"
    )
    assert not out.exists()
