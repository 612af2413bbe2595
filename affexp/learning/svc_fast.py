"""Batch prediction of the default classifier (standardise -> RBF SVC) through BLAS.

libsvm predicts one entity at a time, evaluating the kernel against every support vector
in a scalar loop: ~1 ms per entity and action at thesis size, which dominates planning
(each expanded state is classified for every action). The same one-vs-one vote computed
with a matrix product is ~10x faster on batches (``tests/benchmarks/bench_svc.py``, thesis
size, 20 classes: 620 vs 58 us per entity on 256-entity batches, 11x on 2048; slower than
libsvm below ~8 entities, where it declines). :func:`fast_predict` returns the very labels
``clf.predict`` returns, or ``None`` for any classifier or batch it does not handle, in
which case the caller uses ``clf.predict``.

It reads libsvm's fitted state through SVC's private ``_dual_coef_``, ``_intercept_`` and
``_gamma``: ``tests/unit/test_learning_components.py`` checks the labels against the
installed scikit-learn, pyproject.toml bounds scikit-learn to the versions checked, and if
the attributes are ever missing this declines instead of failing.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

_ROWS = 2048  # entities per kernel block: 2048 x 1000 support vectors x 8 B = 16 MB
_MIN_BATCH = 8  # below this libsvm's per-entity loop is faster than the vote set-up


def _parts(clf: Any) -> tuple[StandardScaler | None, SVC] | None:
    scaler = None
    if isinstance(clf, Pipeline):
        steps = [s for _, s in clf.steps if s is not None and s != "passthrough"]
        if len(steps) == 2 and type(steps[0]) is StandardScaler:
            scaler, clf = steps
        elif len(steps) == 1:
            clf = steps[0]
        else:
            return None
    if type(clf) is not SVC or clf.kernel != "rbf" or clf.break_ties or not hasattr(clf, "support_vectors_"):
        return None
    return scaler, clf


def fast_predict(clf: Any, X: np.ndarray) -> np.ndarray | None:
    """``clf.predict(X)`` for a fitted ``[StandardScaler ->] SVC(kernel="rbf")``, else None."""
    if len(X) < _MIN_BATCH:
        return None
    parts = _parts(clf)
    if parts is None:
        return None
    scaler, svc = parts
    coef = getattr(svc, "_dual_coef_", None)  # libsvm's own signs (the public attribute flips them when binary)
    intercept = getattr(svc, "_intercept_", None)  # = -rho
    if coef is None or intercept is None or not hasattr(svc, "_gamma"):
        return None
    sv = svc.support_vectors_
    n_sup = svc.n_support_
    starts = np.concatenate([[0], np.cumsum(n_sup)])
    n_classes = len(n_sup)
    gamma = float(svc._gamma)
    sv_norm = (sv * sv).sum(axis=1)
    out = np.empty(len(X), dtype=np.int64)
    for lo in range(0, len(X), _ROWS):
        z = np.asarray(X[lo:lo + _ROWS], dtype=np.float64)
        if scaler is not None:
            z = scaler.transform(z)
        d = (z * z).sum(axis=1)[:, None] - 2.0 * (z @ sv.T) + sv_norm[None, :]
        k = np.exp(-gamma * np.maximum(d, 0.0))
        votes = np.zeros((len(z), n_classes), dtype=np.int64)
        p = 0
        for i in range(n_classes):
            si = slice(starts[i], starts[i + 1])
            for j in range(i + 1, n_classes):
                sj = slice(starts[j], starts[j + 1])
                dec = k[:, si] @ coef[j - 1, si] + k[:, sj] @ coef[i, sj] + intercept[p]
                win_i = dec > 0
                votes[win_i, i] += 1
                votes[~win_i, j] += 1
                p += 1
        out[lo:lo + len(z)] = votes.argmax(axis=1)  # first maximum, as libsvm
    return np.asarray(svc.classes_)[out]
