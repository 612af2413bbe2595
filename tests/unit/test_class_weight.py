"""learn.class_weight: every effect class weighs the same in the classifier's fit."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from affexp.errors import ConfigError
from affexp.learning.evaluation import balanced_weights, fit_or_constant
from affexp.learning.settings import LearnSettings


def rare_class() -> tuple[np.ndarray, np.ndarray]:
    """95 "nothing happened" instances around 0 and 5 lifts around 1.2, overlapping."""
    rng = np.random.default_rng(0)
    X = np.concatenate([rng.normal(0.0, 0.6, (95, 1)), rng.normal(1.2, 0.3, (5, 1))])
    return X, np.array([0] * 95 + [1] * 5)


def test_balanced_weights_give_every_class_the_same_total() -> None:
    w = balanced_weights(np.array([0, 0, 0, 1]))
    np.testing.assert_allclose(w, [4 / 6, 4 / 6, 4 / 6, 2.0])
    assert w[:3].sum() == pytest.approx(w[3:].sum())


def test_a_weighted_svm_finds_the_rare_class_a_plain_one_misses() -> None:
    X, y = rare_class()
    make = lambda: make_pipeline(StandardScaler(), SVC(C=1.0))  # noqa: E731
    probe = np.array([[1.2], [1.4]])
    assert (fit_or_constant(make, X, y).predict(probe) == 0).all()          # the plain fit: "nothing"
    assert (fit_or_constant(make, X, y, "balanced").predict(probe) == 1).all()


def test_classifiers_without_sample_weights_fit_unweighted_and_bad_values_are_refused() -> None:
    X, y = rare_class()
    knn = fit_or_constant(lambda: KNeighborsClassifier(3), X, y, "balanced")
    assert knn.predict([[0.0]]).tolist() == [0]
    with pytest.raises(ConfigError, match="learn.class_weight must be null or balanced"):
        LearnSettings.from_mapping({"class_weight": "auto"})
    assert LearnSettings.from_mapping({"class_weight": "balanced"}).class_weight == "balanced"
