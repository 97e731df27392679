"""The planted bugs of ``tools/mutation_check.py`` still find the lines they change.

The tool rewrites one line of the source per mutation; when a refactoring moves or rewrites that
line, the mutation would be refused at run time. This test keeps the list current.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_mutation_anchor_is_in_the_source() -> None:
    spec = importlib.util.spec_from_file_location(
        "mutation_check", ROOT / "tools" / "mutation_check.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    assert len(module.MUTATIONS) >= 9
    for mutation in module.MUTATIONS:
        source = (ROOT / mutation.path).read_text()
        assert source.count(mutation.old) == 1, (
            f"{mutation.name}: {mutation.old!r} in {mutation.path}"
        )
        for test in mutation.tests:
            assert (ROOT / test).exists(), f"{mutation.name}: no {test}"
