"""Write small hand-made results directories and read back the verdicts of their claims.

The tests in this folder never run an experiment: they write a ``config.json`` and a few
``TABLE.parquet`` files the way :func:`neurorl.runner.run.run_experiment` does, then call the
experiment's registered ``claims`` function on them, as ``neurorl reproduce`` does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from neurorl.experiments import get_experiment
from neurorl.runner.results import ResultsDir

try:  # the atomic writers live in neurorl.core.io; older trees keep them in runner.results
    from neurorl.core.io import write_json, write_parquet
except ImportError:  # pragma: no cover
    from neurorl.runner.results import write_json, write_parquet  # type: ignore[no-redef]


def config_record(name: str, seed: int = 0, **overrides: Any) -> dict[str, Any]:
    """``config.json`` of a run of ``name`` with its default config, ``overrides`` applied."""
    config = dataclasses.asdict(get_experiment(name).default_config())
    unknown = sorted(set(overrides) - set(config))
    if unknown:
        raise KeyError(f"{name}: unknown config keys {unknown}")
    config.update(overrides)
    return {"experiment": name, "seed": seed, "variant": None, "config": config}


def write_results(
    path: Path, name: str, tables: Mapping[str, pd.DataFrame], **overrides: Any
) -> ResultsDir:
    """A results directory at ``path`` holding ``tables`` and the config of ``name``."""
    results = ResultsDir(path)
    results.path.mkdir(parents=True, exist_ok=True)
    write_json(results.config_path, config_record(name, **overrides))
    for table_name, table in tables.items():
        write_parquet(results.table_path(table_name), table)
    return results


def claims_of(
    path: Path, name: str, tables: Mapping[str, pd.DataFrame], **overrides: Any
) -> list[Any]:
    """Write the tables and return the registered ``claims`` of experiment ``name`` on them."""
    experiment = get_experiment(name)
    assert experiment.claims is not None, f"{name} has no claims function"
    return experiment.claims(write_results(path, name, tables, **overrides))


def claim_with(claims: list[Any], *words: str) -> Any:
    """The one claim whose statement contains every one of ``words``."""
    found = [c for c in claims if all(w in c.claim for w in words)]
    assert len(found) == 1, f"{len(found)} claims contain {words}: {[c.claim for c in claims]}"
    return found[0]
