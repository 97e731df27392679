"""The command line starts fast: ``--help`` and ``list`` load no heavy dependency."""

import json
import subprocess
import sys

import pytest

from neurorl.cli.catalogue import catalogue
from neurorl.experiments import discover

HEAVY = (
    "torch",
    "numba",
    "dask",
    "distributed",
    "pandas",
    "gymnasium",
    "matplotlib",
    "neurorl.experiments",
    "neurorl.runner",
)

_PROBE = """
import json, sys
from typer.testing import CliRunner
from neurorl.cli.main import app
result = CliRunner().invoke(app, sys.argv[1:])
heavy = [m for m in {heavy!r} if m in sys.modules]
print(json.dumps({{"code": result.exit_code, "output": result.output, "heavy": heavy}}))
"""


def _probe(*args: str) -> dict:
    code = _PROBE.format(heavy=HEAVY)
    proc = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, check=True, timeout=120
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("args", [["--help"], ["list"], ["run", "--help"]])
def test_help_and_list_load_no_heavy_module(args):
    probe = _probe(*args)
    assert probe["code"] == 0, probe["output"]
    assert probe["heavy"] == []


def test_list_output_names_every_experiment_without_importing_them():
    probe = _probe("list")
    for name in discover():
        assert name in probe["output"]


def test_import_time_of_the_cli_module_is_bounded():
    """-X importtime's cumulative microseconds of neurorl.cli.main; the bound is generous (a
    busy 2-core machine): before the lazy imports it was over 2 s on an idle one."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", "import neurorl.cli.main"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    line = next(
        row for row in proc.stderr.splitlines() if row.rstrip().endswith("| neurorl.cli.main")
    )
    cumulative_us = int(line.split("|")[1])
    assert cumulative_us < 1_500_000, line


def test_catalogue_agrees_with_the_registry():
    """The statically read names, descriptions, presets and modules equal the imported ones."""
    entries = catalogue()
    assert entries is not None
    registered = discover()
    assert sorted(entries) == sorted(registered)
    for name, experiment in registered.items():
        entry = entries[name]
        assert entry.description == experiment.description
        assert entry.presets == tuple(sorted(experiment.presets))
        assert entry.module == experiment.run_unit.__module__


def test_without_a_static_catalogue_the_experiments_are_imported(monkeypatch):
    """A registration the catalogue cannot read makes list and run fall back to the registry."""
    from typer.testing import CliRunner

    import neurorl.cli.main as cli

    monkeypatch.setattr(cli, "catalogue", lambda: None)
    runner = CliRunner()
    listed = runner.invoke(cli.app, ["list"])
    assert listed.exit_code == 0 and "massi2022-tmaze" in listed.output
    wrong = runner.invoke(cli.app, ["run", "td-chian", "--help"])
    assert wrong.exit_code == 2 and "(did you mean 'td-chain'?)" in wrong.output
    helped = runner.invoke(cli.app, ["run", "td-chain", "--help"])
    assert helped.exit_code == 0 and "  n_trials: int = 20" in helped.output


def test_a_computed_registration_disables_the_catalogue():
    from neurorl.cli.catalogue import _entries_of

    literal = 'EXPERIMENT = register(Experiment(name="a", description="d", presets={"paper": C()}))'
    assert [(e.name, e.presets) for e in _entries_of(literal, "m")] == [("a", ("paper",))]
    computed = 'EXPERIMENT = register(Experiment(name=NAME, description="d"))'
    assert _entries_of(computed, "m") is None
