"""The ``collect`` config node, checked once, and the keys that identify a dataset.

Only what changes the data goes into the keys: the seed, the number of settings, the
sampler, the simulator and the feature extractor. How it is computed (workers, backend,
chunk size, recording) does not, so a dataset collected on 2 workers is found again by a
run asking for 8.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from affexp.collection.backends import BACKENDS
from affexp.collection.sampler import build_sampler
from affexp.data.hashing import FORMAT
from affexp.errors import ConfigError
from affexp.files import config_hash, without_empty


def _containers(value: Any) -> Any:
    from omegaconf import DictConfig, ListConfig, OmegaConf

    if isinstance(value, (DictConfig, ListConfig)):
        return OmegaConf.to_container(value, resolve=True)
    if isinstance(value, Mapping):
        return {str(k): _containers(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_containers(v) for v in value]
    return value


def plain(node: Mapping[str, Any] | Any) -> dict[str, Any]:
    """A Hydra/OmegaConf node (or mapping) as plain Python containers."""
    value = _containers(node)
    if not isinstance(value, dict):
        raise ConfigError(f"expected a config mapping, got {value!r}")
    return value


#: Worker processes per CPU core a local (joblib) collection may start: a few more than the
#: cores is harmless, a thousand processes would take the machine down.
MAX_WORKERS_PER_CPU = 4
#: Settings per block at most: a worker holds its whole block in memory (25 settings of the
#: thesis' size are ~40 MB), so a block of millions would exhaust it.
MAX_CHUNK_SIZE = 1000


def _count(d: Mapping[str, Any], name: str, low: int, high: int | None = None, hint: str = "") -> int:
    """``d[name]`` as an integer in ``[low, high]``; booleans, floats and text are refused."""
    value = d[name]
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"collect.{name} must be an integer >= {low}, got {value!r}")
    if value < low:
        raise ConfigError(f"collect.{name} must be >= {low}, got {value}")
    if high is not None and value > high:
        raise ConfigError(f"collect.{name}={value} is above {high}{hint}")
    return value


@dataclass(frozen=True)
class CollectConfig:
    settings: int
    chunk_size: int
    workers: int
    backend: str
    record_interactions: int
    sampler: dict[str, Any]
    ray_address: str | None = None
    max_settings: int = 100_000
    #: The sampler's sequence behaviours, tried in every setting after the actions.
    sequences: tuple[str, ...] = ()

    @classmethod
    def from_config(cls, node: Mapping[str, Any]) -> "CollectConfig":
        """Checked before anything is allocated: ``collect.settings=1000000000000`` or ``=true``
        is a one-line error, not a chunk plan that fills the memory."""
        d = plain(node)
        optional = {"ray_address", "max_settings"}
        known = {"settings", "chunk_size", "workers", "backend", "record_interactions", "sampler"} | optional
        extra = set(d) - known
        if extra:
            raise ConfigError(f"unknown key(s) {sorted(extra)} in collect; known: {sorted(known)}")
        missing = known - optional - set(d)
        if missing:
            raise ConfigError(f"collect is missing {sorted(missing)}; see conf/collect/default.yaml")
        cap = _count({"max_settings": d.get("max_settings", cls.max_settings)}, "max_settings", 1)
        backend = d["backend"]
        if backend not in BACKENDS:
            raise ConfigError(f"unknown collect.backend {backend!r}; choose one of {', '.join(BACKENDS)}")
        cpus = os.cpu_count() or 1
        max_workers = MAX_WORKERS_PER_CPU * cpus if backend == "joblib" else None
        if not isinstance(d["sampler"], Mapping):
            raise ConfigError(f"collect.sampler must be a sampler config (collect/sampler=...), got {d['sampler']!r}")
        cfg = cls(settings=_count(d, "settings", 1, cap, f", collect.max_settings (the budget: every later stage holds "
                                  f"each setting's scene and outcomes in memory); raise that to collect more"),
                  chunk_size=_count(d, "chunk_size", 1, MAX_CHUNK_SIZE, " (a worker holds its whole block in memory)"),
                  workers=_count(d, "workers", 1, max_workers,
                                 f" ({MAX_WORKERS_PER_CPU} x the {cpus} CPU cores of this machine) for backend=joblib"),
                  backend=str(backend), record_interactions=_count(d, "record_interactions", 0),
                  sampler=dict(d["sampler"]), ray_address=d.get("ray_address"), max_settings=cap)
        sequences = tuple(getattr(build_sampler(cfg.sampler), "sequences", ()))  # fail here, not in a worker
        # The budget counts instances at the five actions' rate: each sequence behaviour adds
        # one instance (and one stored scan pair) per setting, like an action.
        per_setting = 5 + len(sequences)
        if cfg.settings * per_setting > cap * 5:
            raise ConfigError(f"collect.settings={cfg.settings} with {per_setting} actions and sequences per setting "
                              f"is {cfg.settings * per_setting} instances, above the budget of {cap * 5} "
                              f"(collect.max_settings={cap} x 5 actions); collect fewer settings or sequences, "
                              f"or raise collect.max_settings")
        return replace(cfg, sequences=sequences)


def check_seed(seed: int) -> int:
    if int(seed) != seed or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def collect_settings_hash_parts(settings: Mapping[str, Any], simulator_cfg: Mapping[str, Any],
                                features_cfg: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """What identifies a collected dataset: pass it to ``stage_dir(cache_dir, "collect", ...)``."""
    cfg = CollectConfig.from_config(settings)
    # No sequences, or no turn clearance, is the sampler as it was before the key existed:
    # the same data, the same key.
    sampler = without_empty(cfg.sampler, ("sequences", "turn_clearance"))
    return {"format": FORMAT, "seed": check_seed(seed), "settings": cfg.settings, "sampler": sampler,
            "simulator": plain(simulator_cfg), "features": plain(features_cfg)}


def raw_key(parts: Mapping[str, Any]) -> str:
    """Identity of the raw chunks: everything but the feature extractor (nor the count:
    setting ``i`` is the same whether 10 or 1 000 settings are asked for)."""
    return config_hash({k: v for k, v in parts.items() if k not in ("features", "settings")})


def feat_key(features_cfg: Mapping[str, Any]) -> str:
    return config_hash({"features": plain(features_cfg)})
