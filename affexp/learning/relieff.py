"""ReliefF feature weights (thesis 6.2.3), vectorised, matching ``skrebate.ReliefF``.

The thesis ran WEKA's ReliefF on 20 random instances per effect class to pick the 1 500
entity features that best tell the effect classes apart. This implementation follows
scikit-rebate's definition for continuous features (its test oracle here):

* each feature is scaled by its range over the fitted samples, ``d_f(i, j) =
  |x_if - x_jf| / (max_f - min_f)``; the distance between instances is the Manhattan
  sum of ``d_f`` over all features;
* for every instance, its neighbours are the ``k`` nearest of its own class (hits) and
  the ``k`` nearest of every other class (misses). As in skrebate, when the own class has
  ``k`` or fewer other members the instance itself is counted among its hits (with zero
  difference), because skrebate walks the sorted distances until it has ``k`` hits;
* the weight update for feature ``f`` from instance ``i`` is
  ``-sum_hits d_f / h + sum_c (m_c / m) * C * sum_{misses in c} d_f / m``, with ``h`` hits,
  ``m_c`` misses of class ``c``, ``m = sum_c m_c`` and ``C`` the number of other classes;
  the weights are the sum over instances divided by ``n``. skrebate describes this as
  Kononenko's class-prior weighting, but (and so here) the weight of a miss class is its
  share among the neighbours, not its prior in the data.

Two deliberate differences: features with at most ``categorical_threshold`` distinct
values are *not* switched to skrebate's categorical handling (a two-valued feature gives
the same result either way), and constant features get weight 0 instead of a
division by zero. Distances and scores are accumulated over column blocks of at most
``max_block_bytes``, so the working memory beyond ``X`` itself is a few such blocks plus
a few ``n x n`` matrices, whatever the number of features (measured: 207 MB beyond ``X``
for 400 x 35 103 with the default 64 MB blocks).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.distance import pdist, squareform
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

#: Column block of the scoring loop, small enough to stay in cache.
_SCORE_BLOCK_BYTES = 1 << 19


def _column_chunks(n_rows: int, n_cols: int, max_block_bytes: int) -> range:
    step = max(1, int(max_block_bytes // (8 * max(n_rows, 1))))
    return range(0, n_cols, step)


def _normalised(X: np.ndarray, cols: slice, low: np.ndarray, span: np.ndarray) -> np.ndarray:
    """Columns ``cols`` of X scaled to [0, 1] by their range (0 for constant columns)."""
    block = np.asarray(X[:, cols], dtype=np.float64)
    s = span[cols]
    safe = np.where(s > 0, s, 1.0)
    out = (block - low[cols]) / safe
    out[:, s == 0] = 0.0
    return out


def _ranges(X: np.ndarray, max_block_bytes: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-column minimum and range (max - min), read in column blocks."""
    n, f = X.shape
    low = np.empty(f)
    span = np.empty(f)
    chunks = _column_chunks(n, f, max_block_bytes)
    for start in chunks:
        cols = slice(start, min(f, start + chunks.step))
        block = np.asarray(X[:, cols], dtype=np.float64)
        low[cols] = block.min(axis=0)
        span[cols] = block.max(axis=0) - low[cols]
    return low, span


def _pair_sums(sym: np.ndarray, block: np.ndarray) -> np.ndarray:
    """``sum_{i<j} sym[i, j] * |block[i] - block[j]|`` per column."""
    acc = np.zeros(block.shape[1])
    for i in range(block.shape[0] - 1):
        nz = np.flatnonzero(sym[i, i + 1:])
        if nz.size == 0:
            continue
        lo, hi = i + 1 + nz[0], i + 2 + nz[-1]
        diff = block[lo:hi] - block[i]
        np.abs(diff, out=diff)
        acc += sym[i, lo:hi] @ diff
    return acc


def _neighbour_coefficients(dist: np.ndarray, y: np.ndarray, n_neighbors: int) -> np.ndarray:
    """``A[i, j]``: the weight of ``d_f(i, j)`` in instance ``i``'s update (see module doc)."""
    n = len(y)
    classes = np.unique(y)
    members = {c: np.flatnonzero(y == c) for c in classes}
    coef = np.zeros((n, n))
    n_other = len(classes) - 1
    miss_total = np.zeros(n)
    for c, idx in members.items():
        miss_total += np.where(y == c, 0, min(n_neighbors, len(idx)))
    rows = np.arange(n)
    for c, idx in members.items():
        # Self is placed last among its class (as skrebate's sys.maxsize distance does).
        sub = dist[:, idx].copy()
        own = y == c
        sub[np.flatnonzero(own), np.searchsorted(idx, np.flatnonzero(own))] = np.inf
        order = np.argsort(sub, axis=1, kind="stable")
        take = min(n_neighbors, len(idx))
        chosen = idx[order[:, :take]]  # (n, take)
        hit_w = -1.0 / take
        miss_w = np.zeros(n)
        has_miss = miss_total > 0
        miss_w[has_miss] = take * n_other / miss_total[has_miss] ** 2
        w = np.where(own, hit_w, miss_w)
        coef[rows[:, None], chosen] += w[:, None]
    # The instance itself (chosen as its own hit when the class is small) has d = 0.
    np.fill_diagonal(coef, 0.0)
    return coef


def relieff_weights(X: np.ndarray, y: np.ndarray, n_neighbors: int = 10, *,
                    max_block_bytes: int = 1 << 26) -> np.ndarray:
    """ReliefF weight of every column of ``X`` (``n x F``, any float dtype, may be a memmap)."""
    y = np.asarray(y)
    n, f = X.shape
    if len(y) != n:
        raise ValueError(f"X has {n} rows but y has {len(y)} labels")
    if len(np.unique(y)) < 2:
        raise ValueError("ReliefF needs at least two classes")
    low, span = _ranges(X, max_block_bytes)
    chunks = _column_chunks(n, f, max_block_bytes)
    condensed = np.zeros(n * (n - 1) // 2)
    for start in chunks:
        cols = slice(start, min(f, start + chunks.step))
        condensed += pdist(_normalised(X, cols, low, span), metric="cityblock")
    coef = _neighbour_coefficients(squareform(condensed), y, n_neighbors)
    # Both (i, j) and (j, i) use the same |x_i - x_j|: fold the matrix onto i < j pairs,
    # then for each i one contiguous slice x[i+1:] - x[i] (no gather) feeds a BLAS gemv.
    sym = np.triu(coef + coef.T, k=1)
    weights = np.zeros(f)
    # Small column blocks keep each ``x[i+1:] - x[i]`` in cache (measured: 2.8 s at ~128
    # columns against 10 s at 20 000 on 400 x 35 000).
    step = max(16, _SCORE_BLOCK_BYTES // (8 * n))
    for start in chunks:
        cols = slice(start, min(f, start + chunks.step))
        normalised = _normalised(X, cols, low, span)
        for s in range(0, normalised.shape[1], step):
            block = np.ascontiguousarray(normalised[:, s:s + step])
            weights[start + s:start + s + block.shape[1]] = _pair_sums(sym, block)
    return weights / n


class ReliefF(BaseEstimator):
    """scikit-learn style wrapper: ``feature_importances_`` and ``top_features_`` after fit.

    ``top_features_`` ranks every column by decreasing weight (ties by lower index);
    ``transform`` keeps the first ``n_features_to_select``.
    """

    def __init__(self, n_neighbors: int = 10, n_features_to_select: int = 1500, max_block_bytes: int = 1 << 26):
        self.n_neighbors = n_neighbors
        self.n_features_to_select = n_features_to_select
        self.max_block_bytes = max_block_bytes

    def fit(self, X: np.ndarray, y: np.ndarray) -> "ReliefF":
        self.feature_importances_ = relieff_weights(X, y, int(self.n_neighbors), max_block_bytes=int(self.max_block_bytes))
        self.top_features_ = np.argsort(-self.feature_importances_, kind="stable")
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "top_features_")
        return np.asarray(X)[:, self.top_features_[: int(self.n_features_to_select)]]

    def fit_transform(self, X: np.ndarray, y: Any = None) -> np.ndarray:
        return self.fit(X, y).transform(X)


def subsample_per_class(labels: np.ndarray, per_class: int, rng: np.random.Generator) -> np.ndarray:
    """Sorted row indices: ``per_class`` random members of every class (all of a smaller one)."""
    labels = np.asarray(labels)
    picked = [rng.choice(np.flatnonzero(labels == c), size=min(per_class, int((labels == c).sum())), replace=False)
              for c in np.unique(labels)]
    return np.sort(np.concatenate(picked)) if picked else np.zeros(0, dtype=np.int64)
