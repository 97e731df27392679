"""Work units and their seeds.

An experiment is a set of independent units, each identified by a small mapping such as
``{"agent": "mf-backward", "individual": 7}``. A unit's random stream is derived from the run
seed and the unit's identity alone, with :class:`numpy.random.SeedSequence`, so the numbers never
depend on the order, the worker or the machine that runs the unit.
"""

from __future__ import annotations

import re
import zlib
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

UnitValue = str | int


@dataclass(frozen=True)
class Unit:
    """One independent piece of an experiment, e.g. one agent type for one individual."""

    key: tuple[tuple[str, UnitValue], ...]

    @classmethod
    def of(cls, **key: UnitValue) -> Unit:
        """``Unit.of(agent="mf", individual=3)``."""
        for name, value in key.items():
            if not isinstance(value, (str, int)) or isinstance(value, bool):
                raise TypeError(f"unit key {name!r} must be str or int, got {type(value).__name__}")
        return cls(tuple(key.items()))

    def __getitem__(self, name: str) -> UnitValue:
        for k, v in self.key:
            if k == name:
                return v
        raise KeyError(f"unit {self.unit_id} has no key {name!r}")

    def as_dict(self) -> dict[str, UnitValue]:
        """The identity as a dict."""
        return dict(self.key)

    @property
    def unit_id(self) -> str:
        """A file-name-safe id, e.g. ``agent=mf-backward,individual=7``."""
        text = ",".join(f"{k}={v}" for k, v in self.key)
        return re.sub(r"[^A-Za-z0-9=,._+-]", "_", text)

    def seed_sequence(self, run_seed: int) -> np.random.SeedSequence:
        """The unit's SeedSequence: entropy ``run_seed``, spawn key from the identity."""
        return unit_seed_sequence(run_seed, self.as_dict())


def unit_seed_sequence(run_seed: int, identity: Mapping[str, UnitValue]) -> np.random.SeedSequence:
    """Derive a SeedSequence from the run seed and a unit identity.

    Strings are hashed with CRC-32 (stable across processes, unlike ``hash``); integers are used
    as they are. Two units differing in any key get independent streams.
    """
    if run_seed < 0:
        raise ValueError(f"the run seed must be >= 0, got {run_seed}")
    spawn_key: list[int] = []
    for name, value in sorted(identity.items()):
        spawn_key.append(zlib.crc32(name.encode()))
        if isinstance(value, int):
            if value < 0:
                raise ValueError(f"unit key {name!r} must be a non-negative int, got {value}")
            spawn_key.append(value)
        else:
            spawn_key.append(zlib.crc32(str(value).encode()))
    return np.random.SeedSequence(entropy=run_seed, spawn_key=tuple(spawn_key))
