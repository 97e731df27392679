"""The experiments' names, descriptions and presets, read from their source without importing it.

``neurorl list`` and the checks of a name typed on the command line need only this metadata.
Importing the experiments to get it would load numpy, pandas, numba kernels and gymnasium
(seconds on a busy machine), so this module reads each ``Experiment(name=..., ...)`` call of
the modules under ``neurorl.experiments`` with :mod:`ast`. When a registration cannot be read
this way (a computed name or description), :func:`catalogue` returns ``None`` and the caller
imports the experiments instead; a test checks that the two agree for every experiment.
"""

from __future__ import annotations

import ast
import importlib.util
import pkgutil
from dataclasses import dataclass
from pathlib import Path

EXPERIMENTS_PACKAGE = "neurorl.experiments"
"""The package whose modules register experiments (``neurorl.runner.registry.EXPERIMENT_PACKAGES``)."""


@dataclass(frozen=True)
class Entry:
    """What ``neurorl list`` shows of one experiment, and the module that registers it."""

    name: str
    description: str
    presets: tuple[str, ...]
    module: str


def _literal_str(node: ast.expr | None) -> str | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    return None


def _preset_names(node: ast.expr | None) -> tuple[str, ...] | None:
    if node is None:
        return ()
    if not isinstance(node, ast.Dict):
        return None
    names = [_literal_str(k) for k in node.keys]
    if any(n is None for n in names):
        return None
    return tuple(sorted(n for n in names if n is not None))


def _entries_of(source: str, module: str) -> list[Entry] | None:
    """The ``Experiment(...)`` calls of one module; ``None`` if one of them is not literal."""
    entries: list[Entry] = []
    if "Experiment(" not in source:
        return entries
    # Registrations are module-level statements; not walking function bodies halves the time.
    statements = [
        stmt
        for stmt in ast.parse(source).body
        if isinstance(stmt, (ast.Assign, ast.AnnAssign, ast.Expr))
    ]
    nodes = [node for stmt in statements for node in ast.walk(stmt)]
    for node in nodes:
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
            continue
        if node.func.id != "Experiment":
            continue
        kwargs = {k.arg: k.value for k in node.keywords if k.arg is not None}
        name = _literal_str(kwargs.get("name"))
        description = _literal_str(kwargs.get("description"))
        presets = _preset_names(kwargs.get("presets"))
        if name is None or description is None or presets is None:
            return None
        entries.append(Entry(name, description, presets, module))
    return entries


def _module_files(package: str) -> list[tuple[str, Path]] | None:
    spec = importlib.util.find_spec(package)  # imports the parent (neurorl), not the package
    if spec is None or not spec.submodule_search_locations:
        return None
    found: list[tuple[str, Path]] = []
    for location in spec.submodule_search_locations:
        for info in pkgutil.iter_modules([location], prefix=f"{package}."):
            base = Path(location) / info.name.rsplit(".", 1)[1]
            if info.ispkg:
                sub = _module_files(info.name)
                if sub is None:
                    return None
                found.extend(sub)
            elif base.with_suffix(".py").is_file():
                found.append((info.name, base.with_suffix(".py")))
            else:  # a compiled-only module: its source cannot be read
                return None
    return found


def catalogue() -> dict[str, Entry] | None:
    """Every registered experiment by name, read statically; ``None`` when that is not possible."""
    files = _module_files(EXPERIMENTS_PACKAGE)
    if files is None:
        return None
    entries: dict[str, Entry] = {}
    for module, path in files:
        found = _entries_of(path.read_text(encoding="utf-8"), module)
        if found is None:
            return None
        for entry in found:
            entries[entry.name] = entry
    return entries
