"""Conformance checks for clusterers and classifiers, and data shaped like the thesis'.

``check_clusterer(est)`` / ``check_classifier(est)`` take an *unfitted* estimator and
assert the scikit-learn contract the learning phase relies on, including that a fitted one
survives affexp's model file (its types trusted: see :mod:`affexp.learning.trust`); ``sklearn.cluster.KMeans()``
and ``sklearn.svm.SVC()`` pass as they are. :func:`synthetic_relations` makes relation
instances with the thesis' feature layout (~35 k features) and a few effect types per
action whose occurrence depends on the entity, for tests and benchmarks; :func:`fit_synthetic`
learns a quick model of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import Any

import numpy as np
from sklearn.base import clone

from affexp.features.layout import Block, FeatureLayout
from affexp.types import ACTIONS


def _blobs(n_per: int = 20, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centers = np.array([[0.0, 0.0, 0.0, 0.0], [10.0, 10.0, 0.0, 0.0], [0.0, 10.0, 10.0, 10.0]])
    y = np.repeat(np.arange(3), n_per)
    return centers[y] + rng.normal(scale=0.5, size=(len(y), 4)), y


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, z) for x, z in zip(a, b))
    if hasattr(a, "get_params") and hasattr(b, "get_params"):
        return type(a) is type(b) and _same_params(a.get_params(deep=False), b.get_params(deep=False))
    try:
        return bool(a == b) or (a != a and b != b)
    except Exception:  # noqa: BLE001 - incomparable values are not equal
        return False


def _same_params(p: dict[str, Any], q: dict[str, Any]) -> bool:
    return p.keys() == q.keys() and all(_same(p[k], q[k]) for k in p)


def _check_contract(est: Any, kind: str) -> dict[str, Any]:
    name = type(est).__name__
    for attr in ("fit", "get_params", "set_params"):
        assert hasattr(est, attr), f"{kind} {name} has no {attr}(); follow the scikit-learn estimator API"
    params = est.get_params(deep=False)
    for k, v in params.items():
        assert _same(getattr(est, k, object()), v), (
            f"{kind} {name}: __init__ must store parameter {k!r} unchanged as self.{k}")
    try:
        twin = clone(est)
    except Exception as exc:  # noqa: BLE001
        raise AssertionError(f"{kind} {name} cannot be cloned by sklearn.base.clone: {exc}") from None
    assert _same_params(twin.get_params(deep=False), params), f"{kind} {name}: clone() changes its parameters"
    rebuilt = type(est)(**params)
    assert _same_params(rebuilt.get_params(deep=False), params), (
        f"{kind} {name}: type(est)(**est.get_params()) does not reproduce the parameters")
    return params


def _seeded_pair(est: Any) -> tuple[Any, Any]:
    a, b = clone(est), clone(est)
    if "random_state" in est.get_params(deep=False):
        a.set_params(random_state=0)
        b.set_params(random_state=0)
    return a, b


def _check_unfitted_predict(est: Any, X: np.ndarray, kind: str) -> None:
    if not hasattr(est, "predict"):
        return
    try:
        clone(est).predict(X)
    except (ValueError, AttributeError):  # NotFittedError is both
        return
    raise AssertionError(f"{kind} {type(est).__name__}: predict() before fit() must raise (NotFittedError)")


def _check_saves(fitted: Any, X: np.ndarray, kind: str) -> None:
    """A fitted estimator survives affexp's model file (skops, trusted types only) unchanged."""
    from affexp.learning import persistence

    name = type(fitted).__name__
    try:
        enc = persistence.encode({"estimator": fitted})
    except TypeError as exc:
        raise AssertionError(f"{kind} {name} cannot be saved in a model file: {exc}") from None
    with TemporaryDirectory() as tmp:
        path = persistence.write(Path(tmp) / "check.affexp", enc, kind="check")
        loaded = persistence.read(path, kind="check")[1]["estimator"]
    assert type(loaded) is type(fitted) and _same_params(loaded.get_params(deep=False), fitted.get_params(deep=False)), (
        f"{kind} {name}: saving and loading changes its type or parameters")
    if hasattr(fitted, "predict"):
        assert np.array_equal(np.asarray(loaded.predict(X)), np.asarray(fitted.predict(X))), (
            f"{kind} {name}: predicts differently after saving and loading")


def check_clusterer(est: Any) -> None:
    """Assert that an unfitted clusterer follows the contract the learning phase uses."""
    X, _ = _blobs()
    name = type(est).__name__
    params = _check_contract(est, "clusterer")
    assert hasattr(est, "fit_predict"), f"clusterer {name} has no fit_predict(X)"
    _check_unfitted_predict(est, X, "clusterer")
    fitted = clone(est)
    assert fitted.fit(X) is fitted, f"clusterer {name}: fit() must return self"
    assert _same_params(fitted.get_params(deep=False), params), f"clusterer {name}: fit() must not change its parameters"
    a, b = _seeded_pair(est)
    la, lb = np.asarray(a.fit_predict(X)), np.asarray(b.fit_predict(X))
    assert la.shape == (len(X),), f"clusterer {name}: fit_predict returned shape {la.shape}, expected ({len(X)},)"
    assert np.issubdtype(la.dtype, np.integer), f"clusterer {name}: labels must be integers, got {la.dtype}"
    assert la.min() >= 0, f"clusterer {name}: labels must be >= 0 (noise labels such as -1 are not effect classes)"
    assert np.array_equal(la, lb), f"clusterer {name}: two fits with the same random_state give different labels"
    for key in ("n_clusters", "n_components"):
        k = params.get(key)
        if isinstance(k, int):
            assert len(np.unique(la)) <= k, f"clusterer {name}: more distinct labels than {key}={k}"
    if hasattr(a, "predict"):
        p = np.asarray(a.predict(X))
        assert p.shape == (len(X),) and np.issubdtype(p.dtype, np.integer), (
            f"clusterer {name}: predict must return ({len(X)},) integer labels")
    _check_saves(a, X, "clusterer")


def check_classifier(est: Any) -> None:
    """Assert that an unfitted classifier follows the contract the learning phase uses."""
    X, y = _blobs()
    name = type(est).__name__
    params = _check_contract(est, "classifier")
    assert hasattr(est, "predict"), f"classifier {name} has no predict(X)"
    _check_unfitted_predict(est, X, "classifier")
    fitted = clone(est)
    assert fitted.fit(X, y) is fitted, f"classifier {name}: fit() must return self"
    assert _same_params(fitted.get_params(deep=False), params), f"classifier {name}: fit() must not change its parameters"
    pred = np.asarray(fitted.predict(X))
    assert pred.shape == (len(X),), f"classifier {name}: predict returned shape {pred.shape}, expected ({len(X)},)"
    assert np.issubdtype(pred.dtype, np.integer), f"classifier {name}: integer labels in, got {pred.dtype} out"
    assert set(np.unique(pred)) <= set(np.unique(y)), f"classifier {name}: predicted a label it was never shown"
    assert np.mean(pred == y) >= 0.9, f"classifier {name}: below 90 % training accuracy on three far-apart blobs"
    a, b = _seeded_pair(est)
    assert np.array_equal(a.fit(X, y).predict(X), b.fit(X, y).predict(X)), (
        f"classifier {name}: two fits with the same random_state predict differently")
    _check_saves(a, X, "classifier")


# ---------------------------------------------------------------- synthetic data
def thesis_layout(grid: int = 30, bins: int = 18, max_range: float = 8.0) -> FeatureLayout:
    """The thesis' feature layout: 3 distance grids and 2 normal histograms per cell, 3 scalars
    (``grid=30, bins=18`` gives 35 103 features)."""
    g = (grid, grid)
    return FeatureLayout([
        Block("scan.min", "scanner", g, max_range), Block("scan.max", "scanner", g, max_range),
        Block("scan.mean", "scanner", g, max_range), Block("scan.phi_hist", "scanner", g + (bins,), 1.0),
        Block("scan.theta_hist", "scanner", g + (bins,), 1.0), Block("encoder.translation", "encoders", (), 1.6),
        Block("encoder.rotation", "encoders", (), float(np.pi / 4)), Block("crane.tension", "crane", (), 20.0),
    ])


def synthetic_relations(layout: FeatureLayout, n_per_action: int, seed: int = 0, *,
                        directory: str | Path | None = None) -> dict[str, Any]:
    """Relation instances whose effects depend on where an object is, for every action.

    One object sits at a random grid cell of the lower half; each action's effect type
    is a function of that cell and of the shape (box or sphere), e.g. ``move-forward`` is
    blocked by a close box, ``lift`` lifts only a box under the magnet. Returns
    ``{"entities", "effects" (N x F float32; memmaps in ``directory`` if given),
    "actions" (N,), "cells" (N x 2), "box" (N,), "kind" (N,) the true effect type}``.
    """
    rng = np.random.default_rng(seed)
    n, f = n_per_action * len(ACTIONS), layout.n_features
    grid = layout.block("scan.mean").shape
    if min(grid) < 8:
        raise ValueError(f"synthetic_relations needs a scan grid of at least 8 x 8, got {grid}")
    mean_max = layout.block("scan.mean").max_change
    if directory is None:
        entities, effects = np.zeros((n, f), np.float32), np.zeros((n, f), np.float32)
    else:
        Path(directory).mkdir(parents=True, exist_ok=True)
        entities = np.lib.format.open_memmap(Path(directory) / "entities.npy", "w+", np.float32, (n, f))
        effects = np.lib.format.open_memmap(Path(directory) / "effects.npy", "w+", np.float32, (n, f))
    actions = np.repeat(np.array(ACTIONS), n_per_action)
    cells = np.stack([rng.integers(grid[0] // 2, grid[0] - 1, n), rng.integers(2, grid[1] - 3, n)], axis=1)
    box = rng.random(n) < 0.5
    kind = np.zeros(n, dtype=np.int64)
    mean = layout.slice("scan.mean")
    for i in range(n):
        r, c = cells[i]
        e = rng.normal(0.0, 0.003, f).astype(np.float32) * layout.max_change.astype(np.float32)
        x = rng.random(f).astype(np.float32) * 0.1 * layout.max_change.astype(np.float32)
        m = x[mean].reshape(grid)
        m[:] += mean_max * 0.8
        m[r - 1:r + 2, c - 1:c + 2] = 1.0 + (0.5 if box[i] else 0.0) + 0.1 * rng.random()
        d = e[mean].reshape(grid)
        a = actions[i]
        if a == "move-forward":
            blocked = box[i] and r >= grid[0] - 6
            kind[i] = 1 if blocked else 0
            e[layout.index("encoder.translation")] = 0.05 if blocked else 0.6 + 0.05 * rng.random()
            e[layout.index("encoder.rotation")] = rng.choice([-0.3, 0.3]) if blocked else 0.0
            if not blocked:
                d[r - 1:r + 2, c - 1:c + 2] += 0.5
                d[min(r + 1, grid[0] - 2):min(r + 4, grid[0]), c - 1:c + 2] -= 0.4
        elif a in ("turn-left", "turn-right"):
            sign = 1 if a == "turn-left" else -1
            kind[i] = int(c < grid[1] // 2)
            e[layout.index("encoder.rotation")] = sign * 0.5
            d[r - 1:r + 2, c - 1:c + 2] += 0.6
            shifted = int(np.clip(c + sign * 4, 1, grid[1] - 2))
            d[r - 1:r + 2, shifted - 1:shifted + 2] -= 0.6
        elif a == "lift":
            kind[i] = int(box[i] and r >= grid[0] - 5 and abs(c - grid[1] // 2) <= 6)
            if kind[i]:
                e[layout.index("crane.tension")] = 8.0 + rng.random()
                d[1:4, grid[1] // 2 - 2:grid[1] // 2 + 2] -= 5.0
                d[r - 1:r + 2, c - 1:c + 2] += 3.0
        else:
            kind[i] = int(rng.random() < 0.5)
            if kind[i]:
                e[layout.index("crane.tension")] = -8.0
                d[1:4, grid[1] // 2 - 2:grid[1] // 2 + 2] += 5.0
                d[grid[0] - 4:grid[0] - 1, grid[1] // 2 - 2:grid[1] // 2 + 2] -= 2.0
                x[layout.index("crane.tension")] = 8.0
        entities[i] = x
        effects[i] = e
    return {"entities": entities, "effects": effects, "actions": actions, "cells": cells, "box": box, "kind": kind}


def fit_synthetic(layout: FeatureLayout, relations: Mapping[str, Any], settings: Mapping[str, Any] | None = None,
                  *, effect_predictor: Mapping[str, Any] | str = "prototype") -> Any:
    """A quick model of :func:`synthetic_relations`: k-means with 4 classes, ReliefF's top
    30 features from 5 samples a class, SVMs, seed 0; ``settings`` add learn settings."""
    from affexp.learning.fit import fit_affordance_model

    learn = {"relieff": {"n_features": 30, "samples_per_class": 5}, **dict(settings or {})}
    return fit_affordance_model(relations["entities"], relations["effects"], relations["actions"], layout,
                                clusterer={"name": "kmeans", "n_clusters": 4}, classifier={"name": "svm"},
                                settings=learn, seed=0, effect_predictor=effect_predictor)
