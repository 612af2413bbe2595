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

import weakref
from dataclasses import dataclass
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


@dataclass(frozen=True)
class _Prepared:
    """What every call needs from one fitted SVC, computed once (see :func:`_prepare`)."""

    sv: np.ndarray            # (n_sv, d) support vectors
    sv_norm: np.ndarray       # (n_sv,) their squared norms
    gamma: float
    blocks: tuple[tuple[slice, np.ndarray], ...]   # per class: its SV rows, coef[:, rows].T
    first: np.ndarray         # (n_pairs,) class i of each one-vs-one pair (i < j), libsvm's order
    second: np.ndarray        # (n_pairs,) class j
    intercept: np.ndarray     # (n_pairs,) -rho
    vote_i: np.ndarray        # (n_pairs, n_classes) one-hot of i, for counting votes by a product
    vote_j: np.ndarray


# Prepared data per fitted SVC; dropped with the classifier (and rebuilt if it is refitted).
_CACHE: "weakref.WeakKeyDictionary[SVC, _Prepared]" = weakref.WeakKeyDictionary()


def _prepare(svc: SVC) -> _Prepared | None:
    if not all(hasattr(svc, a) for a in ("_dual_coef_", "_intercept_", "_gamma")):
        return None   # a scikit-learn without the private fields: let clf.predict do it
    cached = _CACHE.get(svc)
    if cached is not None and cached.sv is svc.support_vectors_:
        return cached
    sv = svc.support_vectors_
    coef = svc._dual_coef_  # libsvm's own signs (the public attribute flips them when binary)
    n_sup = svc.n_support_
    starts = np.concatenate([[0], np.cumsum(n_sup)])
    n_classes = len(n_sup)
    blocks = tuple((slice(int(starts[c]), int(starts[c + 1])), np.ascontiguousarray(coef[:, starts[c]:starts[c + 1]].T))
                   for c in range(n_classes))
    pairs = [(i, j) for i in range(n_classes) for j in range(i + 1, n_classes)]
    first = np.array([i for i, _ in pairs], dtype=np.int64)
    second = np.array([j for _, j in pairs], dtype=np.int64)
    eye = np.eye(n_classes)
    out = _Prepared(sv=sv, sv_norm=(sv * sv).sum(axis=1), gamma=float(svc._gamma), blocks=blocks, first=first,
                    second=second, intercept=np.asarray(svc._intercept_, dtype=np.float64),
                    vote_i=eye[first], vote_j=eye[second])
    _CACHE[svc] = out
    return out


def _standardise(scaler: StandardScaler, z: np.ndarray) -> np.ndarray:
    """``scaler.transform(z)`` - the same subtraction and division on a copy - without
    scikit-learn's per-call input validation (a fifth of a search's time at thesis size)."""
    z = np.array(z, dtype=np.float64)
    if scaler.with_mean:
        z -= scaler.mean_
    if scaler.with_std:
        z /= scaler.scale_
    return z


def fast_predict(clf: Any, X: np.ndarray) -> np.ndarray | None:
    """``clf.predict(X)`` for a fitted ``[StandardScaler ->] SVC(kernel="rbf")``, else None.

    Pair (i, j)'s decision value is ``sum_{sv in i} k coef[j-1, sv] + sum_{sv in j} k
    coef[i, sv] + intercept``; the sums over one class's support vectors are one matrix
    product per class for all pairs at once, and the votes are counted by a product too.
    """
    if len(X) < _MIN_BATCH:
        return None
    parts = _parts(clf)
    if parts is None:
        return None
    scaler, svc = parts
    prep = _prepare(svc)
    if prep is None:
        return None
    n_classes = len(prep.blocks)
    out = np.empty(len(X), dtype=np.int64)
    for lo in range(0, len(X), _ROWS):
        z = np.asarray(X[lo:lo + _ROWS], dtype=np.float64)
        if scaler is not None:
            z = _standardise(scaler, z)
        d = (z * z).sum(axis=1)[:, None] - 2.0 * (z @ prep.sv.T) + prep.sv_norm[None, :]
        k = np.exp(-prep.gamma * np.maximum(d, 0.0))
        # part[c][:, r]: class c's support vectors against coefficient row r
        part = np.stack([k[:, rows] @ c_t for rows, c_t in prep.blocks], axis=1)   # (B, n_classes, n_classes-1)
        dec = part[:, prep.first, prep.second - 1] + part[:, prep.second, prep.first] + prep.intercept
        win = dec > 0
        votes = win @ prep.vote_i + (~win) @ prep.vote_j
        out[lo:lo + len(z)] = votes.argmax(axis=1) if n_classes > 1 else 0  # first maximum, as libsvm
    return np.asarray(svc.classes_)[out]
