"""k-means as in the thesis (6.2.2): Lloyd's iterations from randomly chosen samples.

The thesis stresses that the means must start at randomly *selected samples*: random
points in a ~3 500-dimensional space leave almost every sample in one cluster. Clusters
that end up empty are dropped and the rest renumbered ``0..K-1`` (so ``n_clusters_`` may be
below ``n_clusters``; the thesis' actions have fewer than 20 effect classes for that reason).
One run, no restarts, to stay with the thesis; ``sklearn_kmeans`` is the k-means++ /
multi-start alternative.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from affexp.errors import ConfigError

INITS: tuple[str, ...] = ("samples",)


def squared_distances(X: np.ndarray, centers: np.ndarray, x_norms: np.ndarray | None = None) -> np.ndarray:
    """``||x_i - c_k||^2`` for every sample and centre, clipped at 0 against round-off.
    ``x_norms`` (``||x_i||^2``) may be passed in when known; no ``n x d`` temporary is made."""
    if x_norms is None:
        x_norms = np.einsum("ij,ij->i", X, X)
    d = x_norms[:, None] - 2.0 * (X @ centers.T) + np.einsum("ij,ij->i", centers, centers)[None, :]
    np.maximum(d, 0.0, out=d)
    return d


def _mean_variance(X: np.ndarray) -> float:
    """``mean(var(X, axis=0))``, a column block at a time (np.var would copy all of X)."""
    if not X.size:
        return 0.0
    step = max(1, (1 << 20) // max(X.shape[0], 1))
    return float(np.concatenate([np.var(X[:, c:c + step], axis=0) for c in range(0, X.shape[1], step)]).mean())


class KMeans(ClusterMixin, BaseEstimator):
    """Lloyd's k-means with centres initialised at ``n_clusters`` distinct random samples.

    Stops when no label changes or the total squared centre shift is at most
    ``tol`` times the mean feature variance (scikit-learn's convention), or after
    ``max_iter`` iterations. After fitting: ``labels_`` (``0..n_clusters_-1``),
    ``cluster_centers_`` (``n_clusters_ x d``), ``n_clusters_``, ``inertia_``, ``n_iter_``.
    """

    def __init__(self, n_clusters: int = 20, max_iter: int = 300, tol: float = 1e-4,
                 random_state: Any = None, init: str = "samples"):
        self.n_clusters = n_clusters
        self.max_iter = max_iter
        self.tol = tol
        self.random_state = random_state
        self.init = init

    def fit(self, X: np.ndarray, y: Any = None) -> "KMeans":
        X = self._validate(X)
        if self.init not in INITS:
            raise ConfigError(f"kmeans init must be one of {list(INITS)}, got {self.init!r}")
        if not isinstance(self.n_clusters, (int, np.integer)) or self.n_clusters < 1:
            raise ConfigError(f"kmeans n_clusters must be a positive integer, got {self.n_clusters!r}")
        n = X.shape[0]
        if n == 0:
            raise ValueError("kmeans needs at least one sample")
        rng = check_random_state(self.random_state)
        k = min(int(self.n_clusters), n)
        centers = X[np.sort(rng.choice(n, size=k, replace=False))].copy()
        threshold = float(self.tol) * _mean_variance(X) if X.shape[1] else 0.0
        norms = np.einsum("ij,ij->i", X, X)
        labels = np.full(n, -1, dtype=np.int64)
        n_iter = 0
        for n_iter in range(1, int(self.max_iter) + 1):
            new_labels = squared_distances(X, centers, norms).argmin(axis=1)
            changed = not np.array_equal(new_labels, labels)
            labels = new_labels
            if not changed:
                break
            new_centers = _means(X, labels, centers)
            shift = float(((new_centers - centers) ** 2).sum())
            centers = new_centers
            if shift <= threshold:
                break
        # Final assignment step, so that labels_ always belong to cluster_centers_.
        labels = squared_distances(X, centers, norms).argmin(axis=1)
        used, labels = np.unique(labels, return_inverse=True)
        self.cluster_centers_ = centers[used]
        self.labels_ = labels.astype(np.int64)
        self.n_clusters_ = int(len(used))
        self.inertia_ = float(squared_distances(X, self.cluster_centers_, norms)[np.arange(n), self.labels_].sum())
        self.n_iter_ = n_iter
        self.n_features_in_ = X.shape[1]
        return self

    def fit_predict(self, X: np.ndarray, y: Any = None, **kwargs: Any) -> np.ndarray:
        return self.fit(X).labels_

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Index of the nearest kept centre for each row of ``X``."""
        check_is_fitted(self, "cluster_centers_")
        X = self._validate(X)
        if X.shape[1] != self.n_features_in_:
            raise ValueError(f"X has {X.shape[1]} features, the model was fitted on {self.n_features_in_}")
        return squared_distances(X, self.cluster_centers_).argmin(axis=1).astype(np.int64)

    @staticmethod
    def _validate(X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2:
            raise ValueError(f"expected a 2-D array (samples x features), got shape {X.shape}")
        if not np.isfinite(X).all():
            raise ValueError("X contains NaN or infinite values")
        return X


def _means(X: np.ndarray, labels: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Member means per cluster; an empty cluster keeps its previous centre."""
    k = previous.shape[0]
    counts = np.bincount(labels, minlength=k).astype(np.float64)
    onehot = np.zeros((k, X.shape[0]))
    onehot[labels, np.arange(X.shape[0])] = 1.0
    sums = onehot @ X
    out = previous.copy()
    filled = counts > 0
    out[filled] = sums[filled] / counts[filled, None]
    return out

