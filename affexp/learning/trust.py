"""The types a model file may make ``skops.io`` construct when it is loaded.

skops refuses every type it does not trust by default (it trusts scikit-learn's own
estimators, numpy and builtin containers) unless it is given a list; this module is that
list, built only from installed code, never from the file being loaded:

1. :data:`BUILTIN` - affexp's own estimators and the scikit-learn internals that the
   built-in classifiers hold once fitted (a random forest's trees, k-NN's search trees);
2. every *class* registered as an affexp component (``affexp.clusterers``,
   ``affexp.classifiers``, ...): installing a plugin trusts the estimators it registers;
3. the entry-point group ``affexp.trusted_types``, for any other type a plugin's fitted
   estimator holds. The value names a class, a dotted type name, or a list of either::

       [project.entry-points."affexp.trusted_types"]
       halfsplit_state = "affexp_halfsplit:SplitState"

Plugins (2 and 3) are imported only when a file holds a type outside :data:`BUILTIN`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from functools import lru_cache
from importlib import metadata
from typing import Any

TRUSTED_GROUP = "affexp.trusted_types"

_METRICS = ("Euclidean", "SEuclidean", "Manhattan", "Chebyshev", "Minkowski", "Mahalanobis", "Hamming",
            "Canberra", "BrayCurtis", "Jaccard", "Matching", "Dice", "Kulsinski", "RogersTanimoto",
            "RussellRao", "SokalMichener", "SokalSneath", "Haversine")

#: Types beyond skops' defaults that the built-in components need (PyFuncDistance, which
#: wraps an arbitrary Python function, is deliberately absent).
BUILTIN: frozenset[str] = frozenset({
    "affexp.learning.kmeans.KMeans",
    "affexp.learning.classifiers.ConstantClassifier",
    "affexp.learning.effect_predictors.PrototypeEffects",
    "affexp.learning.effect_predictors.NeighborEffects",
    "scipy.sparse._csr.csr_matrix",                 # neighbors' training effects (a data container)
    "sklearn.tree._tree.Tree",                      # random_forest
    "sklearn.neighbors._kd_tree.KDTree",            # knn
    "sklearn.neighbors._ball_tree.BallTree",
    *(f"sklearn.metrics._dist_metrics.{m}Distance{bits}" for m in _METRICS for bits in (32, 64)),
})


def type_name(t: type) -> str:
    """The name skops gives a type (``module.Class``)."""
    return f"{t.__module__}.{t.__name__}"


def untrusted_in(names: Iterable[str]) -> list[str]:
    """Those of ``names`` (as :func:`skops.io.get_untrusted_types` gives them) nobody trusted."""
    rest = sorted(set(names) - BUILTIN)
    if not rest:
        return []
    plugins = _plugin_types()
    return [n for n in rest if n not in plugins]


def how_to_trust(names: list[str]) -> str:
    """The one-line explanation of an untrusted type, for load and save errors."""
    first = names[0]
    module, _, cls = first.rpartition(".")
    more = f" (and {len(names) - 1} more: {', '.join(names[1:])})" if len(names) > 1 else ""
    return (f"holds type {first!r}{more}, which affexp does not trust to load; if you trust it, register it in its "
            f"distribution's pyproject.toml: [project.entry-points.\"{TRUSTED_GROUP}\"] "
            f"{cls.lower() or 'name'} = \"{module}:{cls}\" (or register the estimator as a component)")


@lru_cache(maxsize=1)
def _plugin_types() -> frozenset[str]:
    from affexp import registry

    out: set[str] = set()
    groups = [g for key, g in registry.GROUPS.items() if key != "simulator"]  # simulators are never saved
    for group in groups:
        for ep in metadata.entry_points(group=group):
            obj = _load(ep)
            if isinstance(obj, type):
                out.add(type_name(obj))
    for ep in metadata.entry_points(group=TRUSTED_GROUP):
        out.update(_names(_load(ep), ep))
    return frozenset(out)


def _load(ep: metadata.EntryPoint) -> Any:
    try:
        return ep.load()
    except Exception as exc:  # noqa: BLE001 - a broken plugin trusts nothing, and says so
        warnings.warn(f"entry point {ep.group} {ep.name!r} ({ep.value}) cannot be imported: {exc}", stacklevel=3)
        return None


def _names(obj: Any, ep: metadata.EntryPoint) -> set[str]:
    if obj is None:
        return set()
    if isinstance(obj, type):
        return {type_name(obj)}
    if isinstance(obj, str):
        return {obj}
    if isinstance(obj, Iterable):
        return {n for x in obj for n in _names(x, ep)}
    warnings.warn(f"{TRUSTED_GROUP} {ep.name!r} ({ep.value}) is neither a class, a type name nor a list of them",
                  stacklevel=3)
    return set()
