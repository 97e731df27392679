"""Running experiments: scheduling independence, resume after a kill, failure reports."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from neurorl.experiments import get_experiment
from neurorl.runner.executors import DaskExecutor, ProcessExecutor, SerialExecutor
from neurorl.runner.results import ResultsDir
from neurorl.runner.run import RunError, run_experiment

SELFTEST = get_experiment("selftest")


def _cfg(**kw):
    return SELFTEST.config_type(**kw)


def _run(tmp_path, name, executor=None, **kw):
    return run_experiment(
        SELFTEST, _cfg(**kw), tmp_path / name, seed=5, executor=executor, progress=False
    )


def test_serial_processes_and_dask_cluster_are_bit_identical(tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = _run(tmp_path, "serial", n_units=6).table("walks")
    procs = _run(tmp_path, "procs", ProcessExecutor(2), n_units=6).table("walks")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = _run(tmp_path, "dask", DaskExecutor(cluster.scheduler_address), n_units=6).table(
            "walks"
        )
    pd.testing.assert_frame_equal(serial, procs)
    pd.testing.assert_frame_equal(serial, dask)
    assert serial["index"].tolist() == sorted(serial["index"].tolist())  # unit order


def test_writes_config_manifest_ledger_figures(tmp_path):
    results = _run(tmp_path, "r", n_units=3)
    assert results.config()["experiment"] == "selftest"
    assert results.config()["seed"] == 5
    manifest = results.manifest()
    assert {"versions", "started", "finished", "seed", "git_revision"} <= set(manifest)
    assert len(results.finished_units()) == 3
    assert (results.figures_dir / "selftest.png").exists()
    assert "finished" in results.log_path.read_text()


def test_failing_unit_is_reported_and_others_complete(tmp_path):
    with pytest.raises(RunError, match="1 of 4 units failed"):
        _run(tmp_path, "f", n_units=4, fail_units=(2,))
    results = ResultsDir(tmp_path / "f")
    assert results.finished_units() == {"index=0", "index=1", "index=3"}
    failure = results.failures_path.read_text()
    assert "unit 2 fails on purpose" in failure and '"run_seed": 5' in failure
    assert '"fail_units": [' in failure  # the config travels with the failure


def test_refuses_to_overwrite_and_resume_needs_same_config(tmp_path):
    _run(tmp_path, "r", n_units=2)
    with pytest.raises(RunError, match="already holds a run"):
        _run(tmp_path, "r", n_units=2)
    with pytest.raises(RunError, match="another config"):
        run_experiment(
            SELFTEST, _cfg(n_units=3), tmp_path / "r", seed=5, resume=True, progress=False
        )


def _cli(*args):
    return [sys.executable, "-m", "neurorl.cli.main", *args]


def _env():
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.parametrize("workers", ["1", "2"])
def test_killed_run_resumes_to_identical_tables(tmp_path, workers):
    args = [
        "run",
        "selftest",
        "--seed",
        "3",
        "--set",
        "n_units=12",
        "--set",
        "seconds_per_unit=0.25",
        "--workers",
        workers,
        "--no-figures",
    ]
    full = tmp_path / "full"
    subprocess.run(
        _cli(*args, "--out", str(full)), check=True, env=_env(), capture_output=True, timeout=120
    )
    killed = tmp_path / "killed"
    proc = subprocess.Popen(
        _cli(*args, "--out", str(killed)),
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    ledger = killed / "ledger.jsonl"
    deadline = time.time() + 60
    while time.time() < deadline:
        if ledger.exists() and len(ledger.read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers die at once
    proc.wait(timeout=30)
    done_before = len(ResultsDir(killed).finished_units())
    assert 3 <= done_before < 12
    assert not (killed / "walks.parquet").exists()
    subprocess.run(
        _cli("run", "selftest", "--resume", str(killed), "--no-figures"),
        check=True,
        env=_env(),
        capture_output=True,
        timeout=120,
    )
    pd.testing.assert_frame_equal(
        ResultsDir(full).table("walks"), ResultsDir(killed).table("walks")
    )
    log = (killed / "run.log").read_text()
    assert f"{done_before} already finished" in log


def test_serial_executor_yields_in_order():
    from neurorl.runner.executors import UnitSuccess, UnitTask
    from neurorl.runner.units import Unit

    tasks = [
        UnitTask(
            "selftest",
            {"n_units": 2, "draws_per_unit": 3, "seconds_per_unit": 0.0, "fail_units": []},
            Unit.of(index=i),
            0,
        )
        for i in range(2)
    ]
    out = list(SerialExecutor().run(tasks))
    assert all(isinstance(o, UnitSuccess) for o in out)
    assert [o.unit["index"] for o in out] == [0, 1]
