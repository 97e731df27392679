"""Every script in examples/ runs (smoke test with small arguments) and says what it measured."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

SMOKE_ARGS = {
    "cql_pendulum_curves.py": [
        "--steps", "20", "--every", "10", "--episodes", "1", "--set", "hidden=(8,8)",
    ],
}  # fmt: skip
"""Each example with arguments small enough for the default tier; a new example must be added."""


def test_every_example_has_smoke_arguments():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(SMOKE_ARGS)


@pytest.mark.parametrize("script", sorted(SMOKE_ARGS))
def test_example_runs(script, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *SMOKE_ARGS[script]],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip(), f"{script} printed nothing"
