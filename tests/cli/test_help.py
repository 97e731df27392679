"""Help per experiment, "did you mean", options named for what they count, plain help text."""

import dataclasses
import json

import pytest
from typer.testing import CliRunner

from neurorl.cli.help import describe_type, field_docs, plain
from neurorl.cli.main import app
from neurorl.experiments import discover
from neurorl.runner.registry import config_fields

runner = CliRunner()


def _commands(group, prefix=()):
    """Every command path of the click tree under ``group``."""
    for name, command in group.commands.items():
        yield (*prefix, name)
        if hasattr(command, "commands"):
            yield from _commands(command, (*prefix, name))


@pytest.mark.parametrize("name", ["massi2022-tmaze", "td-chain", "gridworld"])
def test_experiment_help_lists_every_set_key_with_type_default_and_meaning(name):
    experiment = discover()[name]
    result = runner.invoke(app, ["run", name, "--help"])
    assert result.exit_code == 0, result.output
    config = experiment.default_config()
    docs = field_docs(experiment.config_type)
    for key, annotation in config_fields(experiment.config_type).items():
        line = next(row for row in result.output.splitlines() if row.startswith(f"  {key}: "))
        assert describe_type(annotation) in line
        value = getattr(config, key)
        if isinstance(value, int | float) and not isinstance(value, bool):
            assert line.endswith(f"= {value}")
        assert docs[key].split()[0] in result.output
    for option in experiment.cli_aliases:
        assert f"--{option} VALUE" in result.output
    assert "--seed INT" in result.output and "--resume DIR" in result.output
    details = runner.invoke(app, ["list", "--details", name])
    assert details.exit_code == 0 and details.output == result.output


def test_every_config_field_of_every_experiment_is_documented():
    missing = [
        f"{name}.{f.name}"
        for name, exp in discover().items()
        for f in dataclasses.fields(exp.config_type)
        if f.name not in field_docs(exp.config_type)
    ]
    assert missing == []


def test_tmaze_help_shows_the_types_of_the_command_line():
    output = runner.invoke(app, ["run", "massi2022-tmaze", "--help"]).output
    assert "  replay_at_trial_end: true/false = true" in output
    assert "  schedule: one of trials|steps = trials" in output
    assert "  replay_states: comma-separated list of int = (empty)" in output
    assert (
        "--individuals VALUE" in output
        and "--agents VALUE: deprecated, use --individuals" in output
    )


def test_no_rest_markup_or_bool_metavar_in_any_help():
    import typer.main

    root = typer.main.get_command(app)
    for path in [(), *_commands(root)]:
        result = runner.invoke(app, [*path, "--help"])
        assert result.exit_code == 0, (path, result.output)
        assert "``" not in result.output, (path, result.output)
        assert ":func:`" not in result.output and ":class:`" not in result.output
        assert "<bool>" not in result.output, (path, result.output)


def test_plain_removes_roles_and_literals():
    text = "Use ``--individuals N`` with :func:`~neurorl.runner.run.run_experiment` and `x`."
    assert plain(text) == "Use --individuals N with run_experiment and x."
    assert plain(":class:`neurorl.core.Agent`") == "neurorl.core.Agent"


def test_misspelt_experiment_key_option_and_reproduction_get_a_suggestion(tmp_path):
    out = str(tmp_path / "x")
    result = runner.invoke(app, ["run", "massi2022-tmze", "--out", out])
    assert result.exit_code == 2
    assert "unknown experiment 'massi2022-tmze' (did you mean 'massi2022-tmaze'?)" in result.output
    result = runner.invoke(app, ["run", "massi2022-tmze", "--help"])
    assert result.exit_code == 2 and "did you mean 'massi2022-tmaze'?" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--set", "alpah=0.5", "--out", out])
    assert result.exit_code == 2 and "(did you mean 'alpha'?)" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--trails", "3", "--out", out])
    assert result.exit_code == 2
    assert "unknown option --trails (did you mean 'trials'?)" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--sed", "3", "--out", out])
    assert result.exit_code == 2 and "(did you mean 'seed'?)" in result.output
    result = runner.invoke(app, ["reproduce", "lecture"])
    assert result.exit_code == 2 and "(did you mean 'lectures'?)" in result.output
    assert not (tmp_path / "x").exists()


def test_individuals_option_and_the_deprecated_agents_alias(tmp_path):
    out = tmp_path / "tmaze"
    args = ["run", "massi2022-tmaze", "--quick", "--no-figures", "--set", "trials_per_phase=2"]
    result = runner.invoke(app, [*args, "--individuals", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "config.json").read_text())["config"]["n_individuals"] == 3
    old = tmp_path / "old"
    result = runner.invoke(app, [*args, "--agents", "2", "--out", str(old)])
    assert result.exit_code == 0, result.output
    assert "warning: --agents is deprecated for massi2022-tmaze; use --individuals" in result.output
    assert json.loads((old / "config.json").read_text())["config"]["n_individuals"] == 2
    result = runner.invoke(app, [*args, "--individuals", "abc", "--out", str(tmp_path / "bad")])
    assert result.exit_code == 2
    assert (
        "massi2022-tmaze: --individuals abc: n_individuals: 'abc' is not a valid int"
        in result.output
    )
