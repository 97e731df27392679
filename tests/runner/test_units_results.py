"""Units, seeds and the results store."""

import json

import numpy as np
import pandas as pd
import pytest

from neurorl.core.io import append_jsonl, read_jsonl, write_parquet
from neurorl.runner.results import ResultsDir
from neurorl.runner.units import Unit, unit_seed_sequence


def test_unit_seed_depends_only_on_run_seed_and_identity():
    a = Unit.of(agent="mf", individual=3).seed_sequence(7).generate_state(4)
    b = Unit.of(agent="mf", individual=3).seed_sequence(7).generate_state(4)
    c = Unit.of(agent="mf", individual=4).seed_sequence(7).generate_state(4)
    d = Unit.of(agent="mb", individual=3).seed_sequence(7).generate_state(4)
    e = Unit.of(agent="mf", individual=3).seed_sequence(8).generate_state(4)
    assert np.array_equal(a, b)
    assert not any(np.array_equal(a, x) for x in (c, d, e))
    # key order does not matter
    assert np.array_equal(
        unit_seed_sequence(1, {"x": 1, "y": "a"}).generate_state(2),
        unit_seed_sequence(1, {"y": "a", "x": 1}).generate_state(2),
    )


def test_unit_validation_and_ids():
    assert Unit.of(agent="mf backward", individual=2).unit_id == "agent=mf_backward,individual=2"
    with pytest.raises(TypeError):
        Unit.of(alpha=0.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="non-negative"):
        Unit.of(individual=-1).seed_sequence(0)
    with pytest.raises(KeyError, match="no key"):
        Unit.of(a=1)["b"]


def test_atomic_parquet_leaves_no_temp_file(tmp_path):
    path = tmp_path / "t.parquet"
    write_parquet(path, pd.DataFrame({"x": [1, 2]}))
    assert pd.read_parquet(path)["x"].tolist() == [1, 2]
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"]


def test_failed_write_keeps_previous_file(tmp_path):
    path = tmp_path / "t.parquet"
    write_parquet(path, pd.DataFrame({"x": [1]}))

    class Boom:
        def to_parquet(self, *args, **kwargs):
            raise OSError("disk full")

    with pytest.raises(OSError):
        write_parquet(path, Boom())  # type: ignore[arg-type]
    assert pd.read_parquet(path)["x"].tolist() == [1]
    assert len(list(tmp_path.iterdir())) == 1


def test_jsonl_ignores_torn_last_line(tmp_path):
    path = tmp_path / "ledger.jsonl"
    append_jsonl(path, {"unit": "a"})
    with path.open("a") as fh:
        fh.write('{"unit": "b"')  # a write cut short by a kill
    assert read_jsonl(path) == [{"unit": "a"}]


def test_results_dir_errors_list_what_exists(tmp_path):
    results = ResultsDir(tmp_path)
    with pytest.raises(FileNotFoundError, match="no config.json"):
        results.config()
    write_parquet(results.table_path("trials"), pd.DataFrame({"a": [1]}))
    with pytest.raises(FileNotFoundError, match=r"tables here: \['trials'\]"):
        results.table("steps")
    results.write_manifest(seed=3)
    manifest = json.loads(results.manifest_path.read_text())
    assert manifest["seed"] == 3 and "numpy" in manifest["versions"]
