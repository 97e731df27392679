"""The one factory of the offline algorithms: a name and config fields in, a fresh agent out.

``"td3bc"`` is TD3+BC (Fujimoto & Gu 2021, :mod:`neurorl.offline.td3_bc`), ``"cql"`` is CQL on
SAC (Kumar et al. 2020, :mod:`neurorl.offline.cql`). The trainer (:mod:`neurorl.offline.training`),
the command line (``neurorl offline train``) and the pool experiment (:mod:`neurorl.pool_rl`)
all build their agents here, so a config field is checked in one place: an unknown field or
algorithm is refused with the list of valid ones.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Literal

from neurorl.offline.cql import CQL, CQLConfig
from neurorl.offline.td3_bc import TD3BC, TD3BCConfig

Algo = Literal["td3bc", "cql"]
OfflineAgent = TD3BC | CQL
OfflineConfig = TD3BCConfig | CQLConfig

ALGORITHMS: dict[str, tuple[type[OfflineAgent], type[OfflineConfig]]] = {
    "td3bc": (TD3BC, TD3BCConfig),
    "cql": (CQL, CQLConfig),
}
"""Algorithm name -> (agent class, config class)."""


def _entry(algo: str) -> tuple[type[OfflineAgent], type[OfflineConfig]]:
    if algo not in ALGORITHMS:
        raise ValueError(f"unknown offline algorithm {algo!r}; valid: {sorted(ALGORITHMS)}")
    return ALGORITHMS[algo]


def algorithm_config(algo: str, **fields: Any) -> OfflineConfig:
    """The config of ``algo`` with its defaults, ``fields`` replaced (unknown ones refused)."""
    kind = _entry(algo)[1]
    valid = {f.name for f in dataclasses.fields(kind)}
    unknown = sorted(set(fields) - valid)
    if unknown:
        raise ValueError(f"{kind.__name__}: unknown field(s) {unknown}; valid: {sorted(valid)}")
    return kind(**fields)


def config_from_dict(algo: str, data: Mapping[str, Any]) -> OfflineConfig:
    """Rebuild a config from ``dataclasses.asdict`` output (JSON lists become tuples)."""
    return algorithm_config(
        algo, **{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    )


def build_algorithm(
    algo: str, obs_dim: int, action_dim: int, config: OfflineConfig | None, seed: int
) -> OfflineAgent:
    """A fresh agent of ``algo`` (``config``: its config, ``None`` for the defaults)."""
    agent_class, config_class = _entry(algo)
    if config is None:
        config = config_class()
    if not isinstance(config, config_class):
        raise TypeError(f"{algo} needs a {config_class.__name__}, got {type(config).__name__}")
    return agent_class.build(obs_dim, action_dim, config, seed)  # type: ignore[arg-type]
