"""Running an experiment: units through an executor into a resumable results directory."""

from __future__ import annotations

import contextlib
import json
import logging
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import pandas as pd
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from neurorl.core.io import append_jsonl, now_iso, write_json, write_parquet
from neurorl.runner.executors import (
    Executor,
    SerialExecutor,
    UnitFailure,
    UnitOutcome,
    UnitTask,
)
from neurorl.runner.registry import (
    Experiment,
    config_from_dict,
    config_to_dict,
    get_experiment,
)
from neurorl.runner.results import ResultsDir
from neurorl.runner.units import Unit

log = logging.getLogger("neurorl.run")


class RunError(RuntimeError):
    """A run could not start, or some of its units failed (the others were completed)."""


class RunInterrupted(RuntimeError):
    """SIGINT or SIGTERM stopped a run; the units finished before it are saved.

    ``str()`` is ``interrupted after K of N units``; :attr:`resume_command` tells how to go on.
    """

    def __init__(self, experiment: str, finished: int, total: int, path: Path, signum: int) -> None:
        super().__init__(f"interrupted after {finished} of {total} units")
        self.experiment = experiment
        self.finished = finished
        self.total = total
        self.path = path
        self.signum = signum
        self.signal = signal.Signals(signum).name

    @property
    def resume_command(self) -> str:
        """The command line that resumes the run."""
        return f"neurorl run {self.experiment} --resume {self.path}"


class _Stop(BaseException):
    """Raised in the main thread by the signal handler of a running experiment.

    A BaseException, like KeyboardInterrupt: the executors catch every Exception of a unit and
    report it as that unit's failure, which a stop request must not become.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _stop_on_signals() -> Iterator[None]:
    """While the units run, turn SIGINT and SIGTERM into :class:`_Stop` in this thread.

    After the first signal both are ignored until the run has saved what finished (a second
    Ctrl-C would otherwise abort the saving half-way); the previous handlers come back after.
    Signal handlers can only be set from the main thread; elsewhere nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    stops = (signal.SIGINT, signal.SIGTERM)

    def handler(signum: int, frame: object) -> None:
        for s in stops:
            signal.signal(s, signal.SIG_IGN)
        raise _Stop(signum)

    previous = {s: signal.signal(s, handler) for s in stops}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def resume_config(out: Path) -> tuple[Experiment, Any, int]:
    """Read back ``(experiment, config, seed)`` of an interrupted run to resume it."""
    results = ResultsDir(out)
    saved = results.config()
    experiment = get_experiment(saved["experiment"])
    return experiment, config_from_dict(experiment.config_type, saved["config"]), int(saved["seed"])


def run_experiment(
    experiment: Experiment,
    config: Any,
    out: Path,
    seed: int = 0,
    executor: Executor | None = None,
    resume: bool = False,
    progress: bool = True,
    variant: str | None = None,
    make_figures: bool = True,
) -> ResultsDir:
    """Run every unit of ``config`` not yet finished in ``out``, then build tables and figures.

    Args:
        experiment: the registered experiment.
        config: its frozen config.
        out: the results directory.
        seed: the run seed; each unit's stream derives from it and the unit's identity.
        executor: where units run (default: serially, in this process). The caller keeps
            ownership of an executor it passes in (and closes it); one made here is closed here.
        resume: continue a run in ``out`` (its config and seed must match).
        progress: show a progress bar.
        variant: the preset name, recorded in ``config.json``.
        make_figures: draw the experiment's figures at the end.

    Raises:
        RunError: an input data file is malformed (checked before anything is written or any
            unit starts), ``out`` holds another run, or some units failed (see
            ``failures.jsonl``).
        RunInterrupted: SIGINT or SIGTERM stopped the run; the finished units are saved.
    """
    _check_inputs(experiment)
    results = ResultsDir(out)
    config_record = {
        "experiment": experiment.name,
        "seed": seed,
        "variant": variant,
        "config": config_to_dict(config),
    }
    _prepare(results, config_record, resume)
    handler = _attach_log(results)
    owns_executor = executor is None
    executor = executor or SerialExecutor()
    try:
        units = list(experiment.units(config))
        _check_unique(units)
        done = results.finished_units()
        pending = [u for u in units if u.unit_id not in done]
        log.info(
            "%s: %d units, %d already finished, running %d on %s",
            experiment.name,
            len(units),
            len(units) - len(pending),
            len(pending),
            executor.description,
        )
        results.write_manifest(
            seed=seed,
            experiment=experiment.name,
            started=now_iso(),
            executor=executor.description,
            n_units=len(units),
        )
        module = getattr(experiment.run_unit, "__module__", "") or ""
        tasks = [
            UnitTask(experiment.name, config_to_dict(config), u, seed, module) for u in pending
        ]
        try:
            with _stop_on_signals():
                failures = _drive(
                    results,
                    executor,
                    tasks,
                    len(units),
                    len(units) - len(pending),
                    config_record,
                    progress,
                )
        except _Stop as stop:
            finished = len(results.finished_units() & {u.unit_id for u in units})
            interrupted = RunInterrupted(
                experiment.name, finished, len(units), results.path, stop.signum
            )
            log.warning(
                "%s by %s; resume with: %s",
                interrupted,
                interrupted.signal,
                interrupted.resume_command,
            )
            raise interrupted from None
        if failures:
            raise RunError(
                f"{len(failures)} of {len(units)} units failed (see {results.failures_path}); "
                f"the other units are saved; rerun with --resume {out} after fixing the cause. "
                f"First failure: {failures[0].unit.unit_id}: {failures[0].error}"
            )
        tables = _finalise_tables(results, units)
        figures = experiment.plot(results) if make_figures else []
        results.write_manifest(
            finished=now_iso(),
            tables=tables,
            figures=[str(p.relative_to(results.path)) for p in figures],
        )
        log.info("finished: tables %s, %d figures", tables, len(figures))
        return results
    finally:
        if owns_executor:
            executor.close()
        logging.getLogger("neurorl").removeHandler(handler)
        handler.close()


def _check_inputs(experiment: Experiment) -> None:
    """Check the data files the experiment reads, before its units are spread out.

    Each unit reads the files itself; a malformed one would otherwise fail every unit, after
    the work had started, with the error repeated N times.
    """
    from neurorl.data import DataDirError
    from neurorl.robot.data_check import check_experiment_data

    try:
        check_experiment_data(experiment.name)
    except (DataDirError, ValueError, FileNotFoundError) as exc:
        raise RunError(
            f"{experiment.name}: input data refused before any unit started: {exc}"
        ) from exc


def _prepare(results: ResultsDir, config_record: dict[str, Any], resume: bool) -> None:
    if results.config_path.exists():
        saved = results.config()
        if not resume:
            if results.finished_units():
                raise RunError(
                    f"{results.path} already holds a run; use --resume {results.path} "
                    "to continue it, or choose another --out"
                )
        elif saved != json.loads(json.dumps(config_record)):  # tuples are saved as lists
            raise RunError(f"{results.path} holds a run with another config or seed; cannot resume")
    elif resume:
        raise RunError(f"nothing to resume in {results.path} (no config.json)")
    results.path.mkdir(parents=True, exist_ok=True)
    write_json(results.config_path, config_record)
    if results.failures_path.exists():
        results.failures_path.unlink()


def _attach_log(results: ResultsDir) -> logging.Handler:
    handler = logging.FileHandler(results.log_path, encoding="utf-8")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger("neurorl")
    root.setLevel(logging.INFO)
    root.addHandler(handler)
    return handler


def _check_unique(units: Sequence[Unit]) -> None:
    seen: set[str] = set()
    for u in units:
        if u.unit_id in seen:
            raise RunError(f"two units share the id {u.unit_id}")
        seen.add(u.unit_id)


def _drive(
    results: ResultsDir,
    executor: Executor,
    tasks: list[UnitTask],
    total: int,
    already: int,
    config_record: dict[str, Any],
    show: bool,
) -> list[UnitFailure]:
    """Run the tasks, saving each outcome as it arrives; on a stop, save the finished ones too."""
    failures: list[UnitFailure] = []
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("units"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, disable=not show, transient=False) as bar:
        task_id = bar.add_task(str(config_record["experiment"]), total=total, completed=already)

        def save(outcome: UnitOutcome) -> None:
            if isinstance(outcome, UnitFailure):
                failures.append(outcome)
                seed = config_record["seed"]
                log.error(
                    "unit %s failed (run seed %s): %s", outcome.unit.unit_id, seed, outcome.error
                )
                append_jsonl(
                    results.failures_path,
                    {
                        "unit": outcome.unit.unit_id,
                        "key": outcome.unit.as_dict(),
                        "run_seed": seed,
                        "config": config_record["config"],
                        "error": outcome.error,
                        "traceback": outcome.traceback,
                    },
                )
            else:
                rows = {}
                for name, table in outcome.tables.items():
                    write_parquet(results.part_path(name, outcome.unit.unit_id), table)
                    rows[name] = len(table)
                # The ledger line comes last: a unit counts as done only once its parts exist.
                append_jsonl(
                    results.ledger_path,
                    {
                        "unit": outcome.unit.unit_id,
                        "key": outcome.unit.as_dict(),
                        "seconds": round(outcome.seconds, 4),
                        "rows": rows,
                        "time": time.time(),
                    },
                )
            bar.advance(task_id)

        try:
            for outcome in executor.run(tasks):
                save(outcome)
        except _Stop:
            # Units that finished in a worker while this process waited or saved another one.
            interrupt = getattr(executor, "interrupt", None)
            for outcome in interrupt() if interrupt is not None else []:
                save(outcome)
            raise
    return failures


def _finalise_tables(results: ResultsDir, units: Sequence[Unit]) -> list[str]:
    """Concatenate each table's parts in unit order (not completion order) and write it."""
    parts_root = results.path / "parts"
    names = sorted(p.name for p in parts_root.iterdir()) if parts_root.exists() else []
    for name in names:
        frames = [
            pd.read_parquet(results.part_path(name, u.unit_id))
            for u in units
            if results.part_path(name, u.unit_id).exists()
        ]
        frames = [f for f in frames if len(f)]
        table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
        write_parquet(results.table_path(name), table)
    return names
