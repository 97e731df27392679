"""A worker imports the module of the experiment it runs, not every experiment."""

import json
import subprocess
import sys

_PROBE = """
import json, sys
from neurorl.runner.executors import UnitSuccess, UnitTask, run_unit_task
from neurorl.runner.units import Unit
config = {"n_units": 1, "draws_per_unit": 3, "seconds_per_unit": 0.0, "fail_units": []}
module = sys.argv[1]
outcome = run_unit_task(UnitTask("selftest", config, Unit.of(index=0), 0, module))
loaded = sorted(m for m in sys.modules if m.startswith("neurorl.experiments."))
print(json.dumps({"ok": isinstance(outcome, UnitSuccess), "loaded": loaded}))
"""


def _probe(module: str) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, module],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_task_module_alone_is_imported():
    probe = _probe("neurorl.experiments.selftest")
    assert probe == {"ok": True, "loaded": ["neurorl.experiments.selftest"]}


def test_without_a_usable_module_every_experiment_is_imported():
    probe = _probe("no_such_module_here")
    assert probe["ok"] and "neurorl.experiments.massi2022_hybrid" in probe["loaded"]
