"""Built-in classifiers: an entity's relevant features -> effect id (thesis 6.2.4).

The thesis trains one SVM per action. Entity features mix metres (distances up to the
scanner's range) with frequencies in [0, 1], so an RBF kernel on raw values would be ruled
by the distance features; the built-ins therefore standardise their inputs first. They are
plain scikit-learn pipelines, so ``clone``, ``get_params`` and pickling work as for any
scikit-learn estimator, and every other scikit-learn classifier plugs in by name unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.validation import check_is_fitted


def svm(**params: Any) -> Pipeline:
    """``StandardScaler`` then ``sklearn.svm.SVC(**params)`` (registered as ``svm``)."""
    return Pipeline([("scale", StandardScaler()), ("svc", SVC(**params))])


def logistic_regression(**params: Any) -> Pipeline:
    """``StandardScaler`` then ``LogisticRegression(**params)`` (registered as ``logistic_regression``)."""
    return Pipeline([("scale", StandardScaler()), ("logreg", LogisticRegression(**params))])


class ConstantClassifier(ClassifierMixin, BaseEstimator):
    """Predicts the one class seen in training.

    Used for an action whose instances all fell into a single effect class (for example
    ``lift`` on a small dataset where nothing was ever lifted): no scikit-learn classifier
    accepts one class, and none is needed.
    """

    def __init__(self, label: int | None = None):
        self.label = label

    def fit(self, X: np.ndarray, y: np.ndarray) -> "ConstantClassifier":
        y = np.asarray(y)
        classes = np.unique(y)
        if self.label is None and len(classes) != 1:
            raise ValueError(f"ConstantClassifier needs exactly one class, got {len(classes)}")
        self.classes_ = np.array([self.label]) if self.label is not None else classes
        self.n_features_in_ = np.asarray(X).shape[1] if np.asarray(X).ndim == 2 else 0
        return self

    def predict(self, X: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "classes_")
        return np.full(len(X), self.classes_[0], dtype=self.classes_.dtype)
