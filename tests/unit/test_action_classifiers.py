"""learn.action_classifiers: one action gets a classifier of its own, by name, the rest the config group's."""

import re

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline

from affexp.errors import ConfigError
from affexp.learning.settings import LearnSettings
from affexp.testing.learning import fit_synthetic, synthetic_relations, thesis_layout


@pytest.fixture(scope="module")
def data():
    layout = thesis_layout(grid=8, bins=3)
    return layout, synthetic_relations(layout, 24, seed=3)


def _fit(data, **extra):
    return fit_synthetic(*data, extra)


def test_the_named_action_gets_its_own_classifier_and_the_report_says_so(data):
    model = _fit(data, action_classifiers={"lift": {"name": "knn", "n_neighbors": 3, "weights": "distance"}})
    lift = model["lift"].classifier
    assert isinstance(lift, KNeighborsClassifier) and lift.n_neighbors == 3 and lift.weights == "distance"
    assert isinstance(model["drop"].classifier, Pipeline)               # svm: scaler -> SVC
    assert model.report["actions"]["lift"]["classifier"] == "knn"
    assert model.report["actions"]["drop"]["classifier"] == "svm"
    assert "lift: knn" in model.summary().splitlines()[0]
    layout, d = data
    ids, _ = model.predict_action("lift", d["entities"][:5])
    np.testing.assert_array_equal(ids, lift.predict(d["entities"][:5][:, model["lift"].relevant_entity]))


def test_a_name_alone_builds_the_registered_classifier(data):
    model = _fit(data, action_classifiers={"drop": "knn"})
    assert isinstance(model["drop"].classifier, KNeighborsClassifier)


def test_without_overrides_every_action_uses_the_group_classifier(data):
    model = _fit(data)
    assert all(r["classifier"] == "svm" for r in model.report["actions"].values())
    assert "lift:" not in model.summary().splitlines()[0]


@pytest.mark.parametrize("bad, message", [
    ({"fly": "knn"}, "action_classifiers, action_effect_predictors, always_relevant) name action(s) ['fly'] that the dataset does not have"),
    ({"lift": "kneighbours"}, "unknown classifier 'kneighbours'; available: .*knn"),
])
def test_unknown_actions_and_classifier_names_fail_before_fitting(data, bad, message):
    with pytest.raises(ConfigError, match=message if "available" in message else re.escape(message)):
        _fit(data, action_classifiers=bad)


@pytest.mark.parametrize("bad", [["lift", "knn"], {"lift": 3}, {"lift": {"n_neighbors": 3}}])
def test_a_malformed_mapping_is_a_config_error(bad):
    with pytest.raises(ConfigError, match="learn.action_classifiers must map action names"):
        LearnSettings.from_mapping({"action_classifiers": bad})


def test_a_knn_on_fewer_instances_than_its_k_still_fits_and_predicts() -> None:
    from affexp.learning.components import build_classifier
    from affexp.learning.evaluation import fit_or_constant
    X, y = np.arange(8.0).reshape(4, 2), np.array([0, 0, 1, 1])
    clf = fit_or_constant(lambda: build_classifier({"name": "knn", "n_neighbors": 5}, 0), X, y, "balanced")
    assert clf.n_neighbors == 4
    np.testing.assert_array_equal(clf.predict(X[:1]), [0])
