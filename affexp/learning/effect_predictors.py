"""Effect predictors: what an action will change, given the entity and its predicted effect class.

The thesis predicts the effect of an action on an entity as the *prototype* of the effect
class the classifier names (the class mean, or the member closest to it; 6.2.2, 7.2). Its
own section 7.7 names the flaw: "averaging over clusters to obtain the prototype reduces
the intensity of the prototype" and mixes up effects the goals tell apart. Measured on
held-out instances of the thesis-size DART data, a mean prototype predicts 34-79 % of the
real change of the goal cells even when the class is right.

A predictor is a scikit-learn style estimator (parameters stored by ``__init__``, learned
state ending in ``_``, ``fit`` returning ``self``) selected by name (``effect_predictor=...``):

* ``prototype`` - the thesis: the class prototype, whatever the entity.
* ``neighbors`` - the effects of the ``n_neighbors`` training instances of the predicted
  class whose entities are nearest to the given one (standardised relevant entity
  features), averaged: a real effect of a situation like this one, at full intensity.

``fit(X, effects, labels, prototypes)``: ``X`` the training entities on the action's
relevant entity features, ``effects`` their effects on its relevant effect features,
``labels`` their effect ids, ``prototypes`` the ``K x d`` class prototypes. ``predict(X,
ids)`` returns ``B x d`` effects. ``bounds_`` is ``(low, high)``, the elementwise extremes
of every effect ``predict`` can return (informed planners prune with them).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

from affexp.errors import ConfigError

#: Entities compared at once in the neighbour search (B x n distances per block).
_BLOCK = 1024


class PrototypeEffects(BaseEstimator):
    """``effect_predictor=prototype``: the predicted class' prototype (thesis 7.2)."""

    def fit(self, X: np.ndarray, effects: np.ndarray, labels: np.ndarray,
            prototypes: np.ndarray) -> "PrototypeEffects":
        self.prototypes_ = np.asarray(prototypes, dtype=np.float64)
        self.bounds_ = (self.prototypes_.min(axis=0), self.prototypes_.max(axis=0)) if len(self.prototypes_) \
            else (np.zeros(self.prototypes_.shape[1]), np.zeros(self.prototypes_.shape[1]))
        return self

    def predict(self, X: np.ndarray, ids: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "prototypes_")
        return self.prototypes_[np.asarray(ids, dtype=np.int64)]


class NeighborEffects(BaseEstimator):
    """``effect_predictor=neighbors``: the mean effect of the nearest training instances.

    ``n_neighbors``: how many instances' effects are averaged (1: the single most similar
    situation, at full intensity). ``within_class``: search only the instances of the
    predicted effect class (the classifier decides *what kind* of effect, the neighbours
    *how much* and *where*); False searches all of the action's instances.
    ``weights``: ``uniform`` or ``distance`` (inverse-distance weighted mean).
    Distances are Euclidean over the relevant entity features standardised by their
    training mean and standard deviation (features constant in training are ignored).
    """

    def __init__(self, n_neighbors: int = 1, within_class: bool = True, weights: str = "uniform"):
        self.n_neighbors = n_neighbors
        self.within_class = within_class
        self.weights = weights

    def _check(self) -> None:
        if isinstance(self.n_neighbors, bool) or not isinstance(self.n_neighbors, int) or self.n_neighbors < 1:
            raise ConfigError(f"effect_predictor neighbors: n_neighbors must be an integer >= 1, got {self.n_neighbors!r}")
        if self.weights not in ("uniform", "distance"):
            raise ConfigError(f"effect_predictor neighbors: weights must be uniform or distance, got {self.weights!r}")
        if not isinstance(self.within_class, bool):
            raise ConfigError(f"effect_predictor neighbors: within_class must be true or false, got {self.within_class!r}")

    def fit(self, X: np.ndarray, effects: np.ndarray, labels: np.ndarray,
            prototypes: np.ndarray | None = None) -> "NeighborEffects":
        self._check()
        X = np.asarray(X, dtype=np.float64)
        effects = np.asarray(effects, dtype=np.float32)
        self.mean_ = X.mean(axis=0) if len(X) else np.zeros(X.shape[1])
        std = X.std(axis=0) if len(X) else np.ones(X.shape[1])
        self.scale_ = np.where(std > 1e-12, 1.0 / np.where(std > 1e-12, std, 1.0), 0.0)
        self.train_ = ((X - self.mean_) * self.scale_).astype(np.float32)
        self.train_sq_ = (self.train_.astype(np.float64) ** 2).sum(axis=1)
        # 85-94 % of the relevant effect values are exactly zero at thesis size (cells where
        # nothing moved): kept sparse, the neighbours' effects take a third of the memory.
        self.effects_ = sparse.csr_matrix(effects)
        self.labels_ = np.asarray(labels, dtype=np.int64)
        d = effects.shape[1]
        self.bounds_ = (effects.min(axis=0).astype(np.float64), effects.max(axis=0).astype(np.float64)) \
            if len(effects) else (np.zeros(d), np.zeros(d))
        return self

    def neighbors(self, X: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(indices, distances)`` (``B x k``) of each entity's nearest training instances;
        index -1 (distance inf) pads when the class has fewer than ``k`` members."""
        check_is_fitted(self, "train_")
        X = np.asarray(X, dtype=np.float64)
        ids = np.asarray(ids, dtype=np.int64)
        k = min(int(self.n_neighbors), max(len(self.labels_), 1))
        out_i = np.full((len(X), k), -1, dtype=np.int64)
        out_d = np.full((len(X), k), np.inf)
        for lo in range(0, len(X), _BLOCK):
            z = (X[lo:lo + _BLOCK] - self.mean_) * self.scale_
            d2 = (z * z).sum(axis=1)[:, None] - 2.0 * (z @ self.train_.T.astype(np.float64)) + self.train_sq_[None, :]
            np.maximum(d2, 0.0, out=d2)
            if self.within_class:
                d2[self.labels_[None, :] != ids[lo:lo + _BLOCK, None]] = np.inf
            part = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < d2.shape[1] else \
                np.broadcast_to(np.arange(d2.shape[1]), (len(z), d2.shape[1])).copy()
            pd = np.take_along_axis(d2, part, axis=1)
            order = np.lexsort((part, pd), axis=1)  # nearest first, ties by training row
            part, pd = np.take_along_axis(part, order, axis=1), np.take_along_axis(pd, order, axis=1)
            part[~np.isfinite(pd)] = -1
            out_i[lo:lo + len(z)], out_d[lo:lo + len(z)] = part, np.sqrt(pd)
        return out_i, out_d

    def predict(self, X: np.ndarray, ids: np.ndarray) -> np.ndarray:
        idx, dist = self.neighbors(X, ids)
        valid = idx >= 0
        if self.weights == "distance":
            w = np.where(valid, 1.0 / np.maximum(dist, 1e-9), 0.0)
        else:
            w = valid.astype(np.float64)
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
        rows = np.where(valid, idx, 0)
        out = np.zeros((len(rows), self.effects_.shape[1]))
        for j in range(rows.shape[1]):       # k sparse row gathers, each B x d
            part = self.effects_[rows[:, j]]
            out += w[:, j:j + 1] * (part.toarray() if sparse.issparse(part) else part)
        return out
