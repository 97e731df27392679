"""The command line end to end (tier 6: every experiment smoke-runs with --quick)."""

import json
from collections import Counter

import pandas as pd
import pytest
from typer.testing import CliRunner

from neurorl.analysis.report import read_markdown_claims
from neurorl.analysis.report_html import read_html_claims
from neurorl.cli.main import app
from neurorl.experiments import discover

runner = CliRunner()


def test_list_shows_experiments():
    result = runner.invoke(app, ["list"])
    assert result.exit_code == 0
    for name in ("td-chain", "conditioning", "gridworld", "selftest"):
        assert name in result.output


def test_unknown_experiment_lists_valid_ones(tmp_path):
    result = runner.invoke(app, ["run", "nope", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "unknown experiment 'nope'" in result.output and "td-chain" in result.output


def test_unknown_set_key_and_option_are_refused(tmp_path):
    result = runner.invoke(app, ["run", "td-chain", "--set", "alpah=0.5", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "unknown config key(s) ['alpah']" in result.output
    assert "valid keys" in result.output and "alpha" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--agnets", "3", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "unknown option --agnets" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--set", "alpha=abc", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "not a valid float" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--set", "alpha=1.5", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "alpha must lie" in result.output
    result = runner.invoke(app, ["run", "td-chain", "--variant", "nope", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "unknown variant" in result.output


def test_td_chain_run_table_holds_the_lecture_values(tmp_path):
    out = tmp_path / "td"
    result = runner.invoke(app, ["run", "td-chain", "--out", str(out), "--trials", "3"])
    assert result.exit_code == 0, result.output
    table = pd.read_parquet(out / "updates.parquet")
    rows = table[table.trial <= 2].query("delta != 0")
    assert rows["delta"].round(12).tolist() == [1.0, 0.81, 0.1]
    assert rows["value_after"].round(12).tolist() == [0.9, 0.729, 0.99]
    assert json.loads((out / "config.json").read_text())["config"]["n_trials"] == 3
    assert (out / "figures" / "td_chain.png").exists()
    replot = runner.invoke(app, ["plot", str(out)])
    assert replot.exit_code == 0 and "td_chain.png" in replot.output


@pytest.mark.parametrize("name", sorted(n for n in discover() if n != "selftest"))
def test_every_experiment_smoke_runs_quick(tmp_path, name):
    if discover()[name].quick is None:
        pytest.skip(f"{name} has no quick config")
    out = tmp_path / name
    result = runner.invoke(app, ["run", name, "--quick", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "manifest.json").exists() and list((out / "figures").glob("*.png"))


def test_reproduce_lectures_writes_report_with_claims(tmp_path):
    result = runner.invoke(app, ["reproduce", "lectures", "--quick", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    report = (tmp_path / "report.md").read_text()
    assert "td-chain" in report and "conditioning" in report and "gridworld" in report
    assert "does NOT hold" not in report
    assert "![td_chain.png](td-chain/figures/td_chain.png)" in report
    # report.html beside it: every claim of report.md with the same verdict, no more
    claims = read_markdown_claims(report)
    html = (tmp_path / "report.html").read_text()
    assert len(claims) >= 5 and Counter(read_html_claims(html)) == Counter(claims)
    assert 'src="data:image/png;base64,' in html and "td-chain/figures" not in html
    # a second call resumes the finished runs instead of refusing them
    again = runner.invoke(app, ["reproduce", "lectures", "--quick", "--out", str(tmp_path)])
    assert again.exit_code == 0, again.output
    assert runner.invoke(app, ["reproduce", "nothing"]).exit_code == 2
