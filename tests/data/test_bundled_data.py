"""The experiment data travel with the package; $NEURORL_DATA replaces them, checked."""

import subprocess
from pathlib import Path

import pytest
from typer.testing import CliRunner

from neurorl import data
from neurorl.cli.main import app
from neurorl.robot import RobotDataError
from neurorl.robot.data_check import LOADERS, check_data_folder

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]


def test_every_bundled_file_is_present_with_its_recorded_digest():
    root = data.bundled_root()
    assert root == REPO / "src" / "neurorl" / "data" or "site-packages" in str(root)
    for entry in data.BUNDLED:
        assert data.sha256_of(root / entry.path) == entry.sha256, entry.path
        assert entry.how in ("copied", "derived")


def test_the_bundle_holds_nothing_unlisted_and_every_folder_has_its_provenance():
    root = data.bundled_root()
    listed = {e.path for e in data.BUNDLED} | set(data.NOTES) | {"__init__.py"}
    found = {
        p.relative_to(root).as_posix()
        for p in root.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }
    assert found == listed
    for folder in {e.path.split("/")[0] for e in data.BUNDLED}:
        source = (root / folder / "SOURCE.md").read_text()
        assert "commit" in source.lower() and "Paper to cite" in source, folder
        assert "licence:" in source.lower(), folder  # the licence status is stated


def test_every_used_file_has_a_loader_and_the_bundle_passes_them():
    used = {e.path for e in data.BUNDLED if e.used_by and not e.path.endswith("mymap.pgm")}
    assert used <= set(LOADERS)
    assert check_data_folder(data.bundled_root()) == [e.path for e in data.BUNDLED]


def test_data_root_is_the_bundle_unless_overridden(monkeypatch, tmp_path):
    monkeypatch.delenv(data.ENV_VAR, raising=False)
    assert data.data_root() == data.bundled_root()
    data.export_data(tmp_path / "copy")
    monkeypatch.setenv(data.ENV_VAR, str(tmp_path / "copy"))
    assert data.data_root() == tmp_path / "copy"
    assert (
        data.data_path("Massi2022", "transitions.txt")
        == tmp_path / "copy/Massi2022/transitions.txt"
    )


def test_an_incomplete_or_absent_override_is_refused_naming_what_is_missing(monkeypatch, tmp_path):
    monkeypatch.setenv(data.ENV_VAR, str(tmp_path / "nowhere"))
    with pytest.raises(data.DataDirError, match="is not a directory"):
        data.data_root()
    data.export_data(tmp_path / "copy")
    (tmp_path / "copy/Massi2022/map1.pgm").unlink()
    (tmp_path / "copy/combining_MB_MF_replay/Goals.txt").unlink()
    monkeypatch.setenv(data.ENV_VAR, str(tmp_path / "copy"))
    with pytest.raises(data.DataDirError) as info:
        data.data_path("Massi2022", "transitions.txt")
    assert "Massi2022/map1.pgm" in str(info.value)
    assert "combining_MB_MF_replay/Goals.txt" in str(info.value)
    assert "transitions.txt" not in str(info.value).split("lacks")[1]


def test_a_malformed_file_is_refused_with_its_file_and_line(tmp_path):
    data.export_data(tmp_path)
    counts = tmp_path / "Massi2022/transitions.txt"
    lines = counts.read_text().splitlines()
    lines[99] = lines[99].replace(",", ",4x", 1)  # line 100: a letter in the action number
    counts.write_text("\n".join(lines) + "\n")
    with pytest.raises(RobotDataError, match=r"transitions\.txt:100"):
        check_data_folder(tmp_path)
    result = runner.invoke(app, ["data", "check", str(tmp_path)])
    assert result.exit_code == 2
    assert "transitions.txt:100" in result.output


def test_export_refuses_a_non_empty_folder_and_writes_a_complete_copy(tmp_path):
    written = data.export_data(tmp_path / "copy")
    assert len(written) == len(data.BUNDLED) + len(data.NOTES)
    assert data.missing_files(tmp_path / "copy") == []
    with pytest.raises(FileExistsError, match="not empty"):
        data.export_data(tmp_path / "copy")
    assert not list((tmp_path / "copy").rglob("*.partial"))
    result = runner.invoke(app, ["data", "export", str(tmp_path / "copy")])
    assert result.exit_code == 2 and "not empty" in result.output
    result = runner.invoke(app, ["data", "export", str(tmp_path / "copy"), "--overwrite"])
    assert result.exit_code == 0 and "wrote 19 files" in result.output


def test_data_list_names_every_file_and_its_origin():
    result = runner.invoke(app, ["data", "list"], env={"COLUMNS": "320"})
    assert result.exit_code == 0, result.output
    for entry in data.BUNDLED:
        assert entry.path in result.output, entry.path
    assert "969ed07c" in result.output and "60dd820e" in result.output
    assert "23706ba0" in result.output


def test_no_test_source_or_target_reads_the_folder_beside_the_checkout():
    """CI has a sibling folder of specs and data; users do not. Nothing may read it."""
    sibling = "../" + "shared"
    tracked = subprocess.run(
        ["git", "ls-files", "src", "tests", "benchmarks", "examples", "Makefile", ".ci"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    offenders = [
        f
        for f in tracked
        if f.endswith((".py", "Makefile", "run", ".sh", ".toml", ".cfg"))
        and (sibling in (REPO / f).read_text() or "shared/" + "data" in (REPO / f).read_text())
    ]
    assert offenders == []
