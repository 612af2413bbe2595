"""The ``collect`` config node, checked once, and the keys that identify a dataset.

Only what changes the data goes into the keys: the seed, the number of settings, the
sampler, the simulator and the feature extractor. How it is computed (workers, backend,
chunk size, recording) does not, so a dataset collected on 2 workers is found again by a
run asking for 8.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from affexp.collection.backends import BACKENDS
from affexp.collection.sampler import build_sampler
from affexp.data.hashing import FORMAT
from affexp.errors import ConfigError
from affexp.files import config_hash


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


@dataclass(frozen=True)
class CollectConfig:
    settings: int
    chunk_size: int
    workers: int
    backend: str
    record_interactions: int
    sampler: dict[str, Any]
    ray_address: str | None = None

    @classmethod
    def from_config(cls, node: Mapping[str, Any]) -> "CollectConfig":
        d = plain(node)
        known = {"settings", "chunk_size", "workers", "backend", "record_interactions", "sampler", "ray_address"}
        extra = set(d) - known
        if extra:
            raise ConfigError(f"unknown key(s) {sorted(extra)} in collect; known: {sorted(known)}")
        missing = known - {"ray_address"} - set(d)
        if missing:
            raise ConfigError(f"collect is missing {sorted(missing)}; see conf/collect/default.yaml")
        cfg = cls(settings=int(d["settings"]), chunk_size=int(d["chunk_size"]), workers=int(d["workers"]),
                  backend=str(d["backend"]), record_interactions=int(d["record_interactions"]),
                  sampler=dict(d["sampler"]), ray_address=d.get("ray_address"))
        for name in ("settings", "chunk_size", "workers"):
            if getattr(cfg, name) < 1:
                raise ConfigError(f"collect.{name} must be >= 1, got {getattr(cfg, name)}")
        if cfg.record_interactions < 0:
            raise ConfigError(f"collect.record_interactions must be >= 0, got {cfg.record_interactions}")
        if cfg.backend not in BACKENDS:
            raise ConfigError(f"unknown collect.backend {cfg.backend!r}; choose one of {', '.join(BACKENDS)}")
        build_sampler(cfg.sampler)  # fail here, not in a worker
        return cfg


def check_seed(seed: int) -> int:
    if int(seed) != seed or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def collect_settings_hash_parts(settings: Mapping[str, Any], simulator_cfg: Mapping[str, Any],
                                features_cfg: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """What identifies a collected dataset: pass it to ``stage_dir(cache_dir, "collect", ...)``."""
    cfg = CollectConfig.from_config(settings)
    return {"format": FORMAT, "seed": check_seed(seed), "settings": cfg.settings, "sampler": cfg.sampler,
            "simulator": plain(simulator_cfg), "features": plain(features_cfg)}


def raw_key(parts: Mapping[str, Any]) -> str:
    """Identity of the raw chunks: everything but the feature extractor (nor the count:
    setting ``i`` is the same whether 10 or 1 000 settings are asked for)."""
    return config_hash({k: v for k, v in parts.items() if k not in ("features", "settings")})


def feat_key(features_cfg: Mapping[str, Any]) -> str:
    return config_hash({"features": plain(features_cfg)})
