"""Building the configured clusterer and classifier for one action.

Components come from the registry by name (``clusterer=agglomerative``). The run's seed
is handed to every parameter called ``random_state`` (or ``<step>__random_state`` in a
pipeline) that the config left at ``None``, so the same data and seed give the same model.
A cluster count above the number of instances (a tiny debug dataset) is lowered to it,
since every clusterer would refuse it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from affexp import registry

COUNT_KEYS: tuple[str, ...] = ("n_clusters", "n_components")


def _seeded(est: Any, seed: int) -> dict[str, Any]:
    params = est.get_params(deep=True)
    return {k: seed for k, v in params.items()
            if (k == "random_state" or k.endswith("__random_state")) and v is None}


def build_clusterer(cfg: Mapping[str, Any] | str, seed: int, n_samples: int, max_clusters: int | None = None) -> Any:
    """The configured clusterer, seeded, with its cluster count lowered to at most
    ``n_samples`` and ``max_clusters``."""
    est = registry.build("clusterer", cfg)
    updates = _seeded(est, seed)
    params = est.get_params(deep=False)
    cap = n_samples if max_clusters is None else max(1, min(n_samples, max_clusters))
    for key in COUNT_KEYS:
        k = params.get(key)
        if isinstance(k, int) and not isinstance(k, bool) and k > cap:
            updates[key] = cap
    if updates:
        est.set_params(**updates)
    return est


def build_classifier(cfg: Mapping[str, Any] | str, seed: int) -> Any:
    est = registry.build("classifier", cfg)
    updates = _seeded(est, seed)
    if updates:
        est.set_params(**updates)
    return est


def build_effect_predictor(cfg: Mapping[str, Any] | str) -> Any:
    """The configured effect predictor, unfitted (``effect_predictor=prototype`` is the thesis')."""
    return registry.build("effect_predictor", cfg)


def describe(group: str, cfg: Mapping[str, Any] | str) -> dict[str, Any]:
    """``{"name": ..., "params": {...}}`` of a config node, for reports."""
    name, params = registry.params_of(cfg)
    return {"name": name, "params": params}
