"""`neurorl offline train` / `evaluate` as a user reads them: logs that exist, labelled estimates."""

import json

import pytest
import torch
from typer.testing import CliRunner

from neurorl.cli.offline import app


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("offline")
    runner = CliRunner()
    data = root / "p.npz"
    res = runner.invoke(
        app, ["make-pendulum", "--out", str(data), "--episodes", "8", "--horizon", "10"]
    )
    assert res.exit_code == 0, res.output
    return runner, root, data


def train(runner, data, out, eval_every):
    args = ["train", "--algo", "td3bc", "--dataset", str(data), "--steps", "4", "--out", str(out)]
    args += ["--eval-every", str(eval_every), "--hidden", "8", "--no-progress"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    return res.output


def test_train_mentions_only_log_files_that_exist(trained):
    runner, root, data = trained
    out = train(runner, data, root / "no-eval", eval_every=0)
    logs = next(line for line in out.splitlines() if line.startswith("logs:")).split()[1:]
    assert [p.rsplit("/", 1)[1] for p in logs] == ["train.csv"]
    assert not (root / "no-eval" / "eval.csv").exists()
    # Pendulum logs unclipped torques: the trainer scales by the env's +-2 and says so plainly
    assert "warning: " in out and "lie outside the action bounds low=[-2] high=[2] (env)" in out
    out = train(runner, data, root / "eval", eval_every=2)
    logs = next(line for line in out.splitlines() if line.startswith("logs:")).split()[1:]
    assert [p.rsplit("/", 1)[1] for p in logs] == ["train.csv", "eval.csv"]
    assert all((root / "eval" / name).exists() for name in ("train.csv", "eval.csv"))


def test_evaluate_table_json_labels_and_ess_warning(trained):
    runner, root, data = trained
    train(runner, data, root / "run", eval_every=0)
    base = ["evaluate", "--policy", str(root / "run" / "policy.pt"), "--dataset", str(data)]
    base += ["--fqe-steps", "10", "--fqe-refits", "2", "--no-progress"]
    res = runner.invoke(app, [*base, "--json", "--out", str(root / "ope.json")])
    assert res.exit_code == 0, res.output
    payload = res.output[res.output.index("{") :]
    report = json.loads(payload)  # valid JSON: NaN intervals are null
    assert report == json.loads((root / "ope.json").read_text())
    assert report["headline"] == "fqe"
    assert report["fqe"]["policy"] == "deterministic policy pi(s)"
    assert "ess" not in report["fqe"]  # FQE has no importance weights
    assert "2 FQE refits" in report["fqe"]["note"]
    for name in ("is", "pdis", "wis", "wpdis"):
        assert report[name]["policy"].startswith("Gaussian surrogate N(pi(s), 0.1^2)")
    # an untrained policy's surrogate vs the noisy behaviour: the weights collapse
    assert report["wis"]["ess"] < 10 and report["wis"]["reliable"] is False
    assert report["wis"]["ci_low"] is None and report["wis"]["ci_high"] is None
    assert "warning: " in res.output and "effective sample size" in res.output
    # default human-readable table: FQE first, policies listed, no raw JSON
    res = runner.invoke(app, base)
    assert res.exit_code == 0, res.output
    assert "{" not in res.output
    lines = res.output.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("estimator"))
    assert lines[header + 1].startswith("FQE (headline)")
    assert "none (ESS too low)" in res.output
    assert "[1] deterministic policy pi(s)" in res.output
    assert "[2] Gaussian surrogate" in res.output
    res = runner.invoke(app, [*base, "--force-is"])
    assert res.exit_code == 0 and "bootstrap interval forced" in res.output


def test_evaluate_names_a_missing_policy_file(trained):
    runner, root, data = trained
    res = runner.invoke(
        app, ["evaluate", "--policy", str(root / "none.pt"), "--dataset", str(data)]
    )
    assert res.exit_code == 2
    assert "error: " in res.output and "none.pt" in res.output
