"""Held-out accuracy of one action's classifier: a stratified split or stratified k-fold.

Effect classes are very unequal (``lift``: one big "nothing happened" class and a few
tiny ones), so the split is stratified by class; a class with a single member always stays
in the training part. The model that is kept is refitted on all instances, as in the
thesis; these figures only estimate how well it generalises. The relevant entity features
were chosen by ReliefF on a subsample of all instances, held-out ones included, so the
estimate is slightly optimistic (the classifier itself never sees a held-out instance).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from sklearn.model_selection import StratifiedKFold
from sklearn.pipeline import Pipeline
from sklearn.utils.validation import has_fit_parameter

from affexp.learning.classifiers import ConstantClassifier


def balanced_weights(y: np.ndarray) -> np.ndarray:
    """Per-instance weights ``n / (K * n_class)``: every class weighs as much in total
    (scikit-learn's ``class_weight="balanced"``, as sample weights)."""
    _, inverse, counts = np.unique(y, return_inverse=True, return_counts=True)
    return (len(y) / (len(counts) * counts))[inverse]


def _fewer_neighbors(est: Any, n_samples: int) -> None:
    """Lower a k-NN's ``n_neighbors`` (or a pipeline step's) to ``n_samples``: a small dataset
    (``debug=tiny``, or an action's held-out split) has fewer instances than k, which
    scikit-learn refuses at predict time."""
    params = est.get_params(deep=True) if hasattr(est, "get_params") else {}
    low = {k: n_samples for k, v in params.items()
           if (k == "n_neighbors" or k.endswith("__n_neighbors")) and isinstance(v, int) and v > n_samples}
    if low:
        est.set_params(**low)


def _weighted_fit(est: Any, X: np.ndarray, y: np.ndarray, class_weight: str | None) -> Any:
    """``est.fit(X, y)`` with balanced sample weights when asked and the estimator (or a
    pipeline's final step) takes them; estimators that cannot weigh (k-NN) fit unweighted."""
    _fewer_neighbors(est, len(X))
    if class_weight is None:
        return est.fit(X, y)
    final_name, final = (est.steps[-1] if isinstance(est, Pipeline) else (None, est))
    if not has_fit_parameter(final, "sample_weight"):
        return est.fit(X, y)
    key = "sample_weight" if final_name is None else f"{final_name}__sample_weight"
    return est.fit(X, y, **{key: balanced_weights(y)})


def fit_or_constant(make: Callable[[], Any], X: np.ndarray, y: np.ndarray, class_weight: str | None = None) -> Any:
    """``make().fit(X, y)``, or a :class:`ConstantClassifier` when ``y`` has one class.
    ``class_weight="balanced"`` weighs every effect class equally (``learn.class_weight``)."""
    if len(np.unique(y)) < 2:
        return ConstantClassifier().fit(X, y)
    return _weighted_fit(make(), X, y, class_weight)


def stratified_holdout(y: np.ndarray, fraction: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``(train, test)`` row indices with ``round(fraction * n_c)`` test rows per class,
    keeping at least one training row of every class."""
    train, test = [], []
    for c in np.unique(y):
        members = rng.permutation(np.flatnonzero(y == c))
        n_test = min(int(round(fraction * len(members))), len(members) - 1)
        test.append(members[:n_test])
        train.append(members[n_test:])
    return np.sort(np.concatenate(train)), np.sort(np.concatenate(test))


def held_out_scores(make: Callable[[], Any], X: np.ndarray, y: np.ndarray, n_classes: int, *,
                    holdout: float, cv_folds: int, seed: int, class_weight: str | None = None) -> dict[str, Any]:
    """Accuracy and confusion matrix (rows: true id, columns: predicted id) on held-out rows.

    With ``cv_folds >= 2`` the predictions of every fold are pooled; else a
    ``holdout`` fraction is held out; with neither, nothing is reported (accuracy NaN).
    """
    truth: list[np.ndarray] = []
    pred: list[np.ndarray] = []
    if cv_folds >= 2 and np.bincount(y).max() >= cv_folds:
        folds = StratifiedKFold(n_splits=cv_folds, shuffle=True, random_state=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "least populated class has only 1 member"
            splits = list(folds.split(np.zeros(len(y)), y))
        method = f"{cv_folds}-fold"
    elif holdout > 0:
        train, test = stratified_holdout(y, holdout, np.random.default_rng(seed))
        splits = [(train, test)] if len(test) else []
        method = f"holdout {holdout:g}"
    else:
        splits, method = [], "none"
    for train, test in splits:
        model = fit_or_constant(make, X[train], y[train], class_weight)
        truth.append(y[test])
        pred.append(np.asarray(model.predict(X[test])).astype(np.int64))
    if not truth:
        return {"method": method, "accuracy": float("nan"), "n_test": 0,
                "confusion": np.zeros((n_classes, n_classes), dtype=np.int64).tolist()}
    t, p = np.concatenate(truth), np.concatenate(pred)
    cm = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(cm, (t, p), 1)
    return {"method": method, "accuracy": float(np.mean(t == p)), "n_test": int(len(t)), "confusion": cm.tolist()}
