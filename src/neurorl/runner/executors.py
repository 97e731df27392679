"""Executors that run work units: in-process, in local processes, or on a Dask cluster.

Every executor runs the same module-level task, :func:`run_unit_task`, which rebuilds the
experiment from its registered name and the unit's seed from the run seed and the unit's
identity. Results therefore never depend on where or in which order units run. The task catches
exceptions and returns them as :class:`UnitFailure`, so that one failing unit never stops the
others.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib
import multiprocessing
import signal
import time
import traceback
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import pandas as pd

from neurorl.runner.units import Unit


@dataclass(frozen=True)
class UnitTask:
    """Everything a worker needs to run one unit."""

    experiment: str
    config: Mapping[str, Any]
    unit: Unit
    run_seed: int
    module: str = ""
    """The module that registers the experiment: a worker imports it alone rather than every
    experiment (seconds per worker start). Empty, or not registering it: all are imported."""


@dataclass(frozen=True)
class UnitSuccess:
    """A finished unit's tables and run time."""

    unit: Unit
    tables: Mapping[str, pd.DataFrame]
    seconds: float


@dataclass(frozen=True)
class UnitFailure:
    """A unit that raised, with what is needed to rerun it by hand."""

    unit: Unit
    error: str
    traceback: str
    seconds: float


UnitOutcome = UnitSuccess | UnitFailure


def run_unit_task(task: UnitTask) -> UnitOutcome:
    """Run one unit (in whatever process this is) and capture its outcome."""
    # Imported here so that worker processes (spawned, or Dask workers) register experiments.
    from neurorl.runner.registry import config_from_dict

    start = time.perf_counter()
    try:
        experiment = _experiment_of(task)
        config = config_from_dict(experiment.config_type, task.config)
        seed_seq = task.unit.seed_sequence(task.run_seed)
        tables = dict(experiment.run_unit(config, task.unit, seed_seq))
        return UnitSuccess(task.unit, tables, time.perf_counter() - start)
    except Exception as exc:
        return UnitFailure(
            task.unit,
            f"{type(exc).__name__}: {exc}",
            traceback.format_exc(),
            time.perf_counter() - start,
        )


def _experiment_of(task: UnitTask) -> Any:
    from neurorl.runner.registry import EXPERIMENTS, get_experiment

    if task.module and task.experiment not in EXPERIMENTS:
        try:
            importlib.import_module(task.module)
        except ImportError:
            pass  # e.g. a test module not importable here: look the name up among all
    found = EXPERIMENTS.get(task.experiment)
    return found if found is not None else get_experiment(task.experiment)


class Executor(Protocol):
    """Runs tasks and yields their outcomes as they finish.

    An executor may also define ``interrupt() -> list[UnitOutcome]``: stop its workers at once
    and return the outcomes that finished but were not yet yielded, so that a run stopped by
    SIGINT or SIGTERM saves them (``run_experiment`` calls it when present).
    """

    description: str

    def run(self, tasks: Iterable[UnitTask]) -> Iterator[UnitOutcome]:
        """Run ``tasks``; yield outcomes in completion order."""
        ...

    def close(self) -> None:
        """Release workers."""
        ...


class SerialExecutor:
    """Runs units one after another in this process."""

    description = "serial (1 worker, in-process)"

    def run(self, tasks: Iterable[UnitTask]) -> Iterator[UnitOutcome]:
        """Run each task in turn."""
        for task in tasks:
            yield run_unit_task(task)

    def close(self) -> None:
        """Nothing to release."""


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C reaches the whole process group; the parent alone handles it.

    Without this every worker prints a KeyboardInterrupt traceback and the pool breaks before
    the parent could save the units that finished. The parent stops the workers itself.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _finished_outcomes(futures: Iterable[Any], yielded: set[Any]) -> list[UnitOutcome]:
    """Results of the futures done but not yet yielded (their units finished)."""
    outcomes: list[UnitOutcome] = []
    for fut in futures:
        if fut in yielded or not fut.done() or fut.cancelled():
            continue
        try:
            outcomes.append(fut.result())
        except Exception:  # a worker lost in the stop: its unit reruns on resume
            continue
    return outcomes


class ProcessExecutor:
    """Runs units in ``workers`` local processes (spawned, so no state leaks from the parent)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"--workers must be >= 1, got {workers}")
        self.workers = workers
        self.description = f"{workers} local processes"
        self._pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_ignore_sigint,
        )
        self._futures: list[cf.Future[UnitOutcome]] = []
        self._yielded: set[cf.Future[UnitOutcome]] = set()

    def run(self, tasks: Iterable[UnitTask]) -> Iterator[UnitOutcome]:
        """Submit every task, yield outcomes as they complete."""
        futures = [self._pool.submit(run_unit_task, t) for t in tasks]
        self._futures.extend(futures)
        for fut in cf.as_completed(futures):
            self._yielded.add(fut)
            yield fut.result()

    def interrupt(self) -> list[UnitOutcome]:
        """Cancel what has not started, stop the workers, return the unyielded finished units."""
        for fut in self._futures:
            fut.cancel()
        finished = _finished_outcomes(self._futures, self._yielded)
        # Units still running are abandoned (they rerun on resume): terminate their processes
        # rather than wait for them. The pool keeps its processes in a private mapping.
        for process in list(getattr(self._pool, "_processes", {}).values()):
            process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        return finished

    def close(self) -> None:
        """Shut the pool down."""
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """Runs units on a running Dask distributed scheduler (``dask scheduler``, dask-jobqueue)."""

    def __init__(self, address: str | Any) -> None:
        from distributed import Client

        self._client = Client(address)  # type: ignore[no-untyped-call]
        self.description = f"Dask cluster at {address}"
        self._futures: list[Any] = []
        self._yielded: set[Any] = set()

    def run(self, tasks: Iterable[UnitTask]) -> Iterator[UnitOutcome]:
        """Submit every task to the cluster, yield outcomes as they complete."""
        from distributed import as_completed

        task_list = list(tasks)
        # pure=False: two tasks are never merged by Dask even if their arguments hash alike.
        futures = [self._client.submit(run_unit_task, t, pure=False) for t in task_list]
        self._futures.extend(futures)
        for fut in as_completed(futures):  # type: ignore[no-untyped-call]
            self._yielded.add(fut)
            outcome: UnitOutcome = fut.result()
            yield outcome

    def interrupt(self) -> list[UnitOutcome]:
        """Collect the finished, unyielded units; cancel the others on the cluster."""
        finished = _finished_outcomes(self._futures, self._yielded)
        self._client.cancel(self._futures)  # type: ignore[no-untyped-call]
        return finished

    def close(self) -> None:
        """Disconnect from the cluster (the cluster keeps running)."""
        self._client.close()  # type: ignore[no-untyped-call]


def make_executor(workers: int = 1, scheduler: str | None = None) -> Executor:
    """Choose an executor from the command-line options ``--workers`` and ``--scheduler``."""
    if scheduler:
        return DaskExecutor(scheduler)
    if workers == 1:
        return SerialExecutor()
    return ProcessExecutor(workers)
