"""SIGINT and SIGTERM stop a run cleanly: what finished is saved, the message says how to resume."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from neurorl.experiments import get_experiment
from neurorl.runner.executors import run_unit_task
from neurorl.runner.results import ResultsDir
from neurorl.runner.run import RunInterrupted, run_experiment

SELFTEST = get_experiment("selftest")


class _SignalAfter:
    """Runs units in this process; before unit ``after`` it marks the next two as finished "in
    workers" (returned by :meth:`interrupt`, never yielded) and raises ``signum`` at itself."""

    description = "test executor"

    def __init__(self, after: int, signum: int) -> None:
        self.after = after
        self.signum = signum
        self.held: list = []
        self.interrupted = False

    def run(self, tasks):
        tasks = list(tasks)
        for index, task in enumerate(tasks):
            if index == self.after:
                self.held = [run_unit_task(t) for t in tasks[index : index + 2]]
                signal.raise_signal(self.signum)
            yield run_unit_task(task)

    def interrupt(self):
        self.interrupted = True
        return self.held

    def close(self):
        pass


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_saves_what_finished_and_the_run_resumes_to_identical_tables(tmp_path, signum):
    config = SELFTEST.config_type(n_units=8)
    before = signal.getsignal(signum)
    out = tmp_path / "stopped"
    executor = _SignalAfter(3, signum)
    with pytest.raises(RunInterrupted) as info:
        run_experiment(SELFTEST, config, out, seed=4, executor=executor, progress=False)
    stop = info.value
    # 3 units yielded and saved, and the 2 held ones collected through interrupt()
    assert executor.interrupted and len(ResultsDir(out).finished_units()) == 5
    assert str(stop) == "interrupted after 5 of 8 units"
    assert stop.resume_command == f"neurorl run selftest --resume {out}"
    assert stop.signum == signum and signal.getsignal(signum) is before
    assert not (out / "walks.parquet").exists()
    log = (out / "run.log").read_text()
    assert f"interrupted after 5 of 8 units by {signal.Signals(signum).name}" in log
    run_experiment(SELFTEST, config, out, seed=4, resume=True, progress=False)
    assert "5 already finished, running 3" in (out / "run.log").read_text()
    fresh = run_experiment(SELFTEST, config, tmp_path / "fresh", seed=4, progress=False)
    pd.testing.assert_frame_equal(fresh.table("walks"), ResultsDir(out).table("walks"))


def _cli(*args):
    return [sys.executable, "-m", "neurorl.cli.main", *args]


def _env():
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.slow
@pytest.mark.parametrize(
    ("workers", "signum", "group"),
    [("1", signal.SIGTERM, False), ("2", signal.SIGINT, True)],
    ids=["serial-SIGTERM-to-driver", "2-workers-Ctrl-C-to-the-group"],
)
def test_the_command_line_reports_the_interrupt_and_how_to_resume(tmp_path, workers, signum, group):
    args = ["run", "selftest", "--seed", "3", "--set", "n_units=10", "--no-figures"]
    slow = ["--set", "seconds_per_unit=0.5", "--workers", workers]
    stopped = tmp_path / "stopped"
    proc = subprocess.Popen(
        _cli(*args, *slow, "--out", str(stopped)),
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    ledger = stopped / "ledger.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline:
        if ledger.exists() and len(ledger.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    if group:  # what a terminal's Ctrl-C does: the driver and its workers get it
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum
    finished = len(ResultsDir(stopped).finished_units())
    assert 2 <= finished < 10
    expected = f"interrupted after {finished} of 10 units; resume with: neurorl run selftest --resume {stopped}"
    assert expected in err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    # the workers are gone with the driver (a terminated worker may linger a moment as a zombie)
    for _ in range(100):
        ps = subprocess.run(["ps", "-eo", "pgid="], capture_output=True, text=True).stdout.split()
        if str(proc.pid) not in ps:
            break
        time.sleep(0.1)
    assert str(proc.pid) not in ps
    resumed = subprocess.run(
        _cli("run", "selftest", "--resume", str(stopped), "--no-figures"),
        env=_env(),
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert re.search(
        rf"{finished} already finished, running {10 - finished}", (stopped / "run.log").read_text()
    )
    full = tmp_path / "full"
    subprocess.run(
        _cli(*args, "--out", str(full)), check=True, env=_env(), capture_output=True, timeout=180
    )
    pd.testing.assert_frame_equal(
        ResultsDir(full).table("walks"), ResultsDir(stopped).table("walks")
    )
