"""Every clusterer and classifier named in conf/ works through the registry and the contract."""

from pathlib import Path

import numpy as np
import pytest
import sklearn.svm
import yaml

from affexp import registry
from affexp.errors import ConfigError
from affexp.learning.classifiers import ConstantClassifier, svm
from affexp.learning.components import build_classifier, build_clusterer
from affexp.learning.evaluation import held_out_scores, stratified_holdout
from affexp.learning.fit import fit_affordance_model
from affexp.testing.learning import check_classifier, check_clusterer, synthetic_relations, thesis_layout

CONF = Path(__file__).resolve().parents[2] / "conf"
CLUSTERERS = ["kmeans", "sklearn_kmeans", "agglomerative", "gaussian_mixture"]
CLASSIFIERS = ["svm", "random_forest", "knn", "logistic_regression"]


def _cfg(group, name):
    cfg = yaml.safe_load((CONF / group / f"{name}.yaml").read_text())
    assert cfg["name"] == name
    return cfg


@pytest.mark.parametrize("name", CLUSTERERS)
def test_clusterer_config_builds_a_conforming_estimator(name):
    assert name in registry.available("clusterer")
    est = build_clusterer(_cfg("clusterer", name), seed=5, n_samples=1000)
    if "random_state" in est.get_params():
        assert est.get_params()["random_state"] == 5
    small = dict(_cfg("clusterer", name), **({"n_clusters": 3} if "n_clusters" in _cfg("clusterer", name) else {"n_components": 3}))
    check_clusterer(registry.build("clusterer", small))


@pytest.mark.parametrize("name", CLASSIFIERS)
def test_classifier_config_builds_a_conforming_estimator(name):
    assert name in registry.available("classifier")
    cfg = _cfg("classifier", name)
    if name == "random_forest":
        cfg["n_estimators"] = 20
    est = build_classifier(cfg, seed=9)
    seeded = {k: v for k, v in est.get_params().items() if k.endswith("random_state")}
    assert all(v == 9 for v in seeded.values())
    check_classifier(registry.build("classifier", cfg))


def test_plain_sklearn_estimators_pass_the_checks():
    check_classifier(sklearn.svm.SVC())
    check_classifier(svm(C=10.0))


def test_constant_classifier_predicts_its_one_class():
    clf = ConstantClassifier().fit(np.zeros((4, 0)), np.array([3, 3, 3, 3]))
    assert clf.predict(np.zeros((2, 0))).tolist() == [3, 3]
    with pytest.raises(ValueError, match="exactly one class"):
        ConstantClassifier().fit(np.zeros((2, 1)), np.array([0, 1]))


def test_cluster_count_above_instances_is_lowered():
    est = build_clusterer({"name": "agglomerative", "n_clusters": 20}, seed=0, n_samples=7)
    assert est.get_params()["n_clusters"] == 7


def test_unknown_parameter_is_a_config_error():
    with pytest.raises(ConfigError, match="n_clusterz"):
        build_clusterer({"name": "kmeans", "n_clusterz": 3}, seed=0, n_samples=10)


@pytest.mark.parametrize("clusterer", CLUSTERERS)
@pytest.mark.parametrize("classifier", ["svm", "knn"])
def test_whole_learning_phase_runs_with_each_component(clusterer, classifier):
    layout = thesis_layout(grid=8, bins=2)
    d = synthetic_relations(layout, 24, seed=2)
    ccfg = dict(_cfg("clusterer", clusterer), **({"n_clusters": 4} if clusterer != "gaussian_mixture" else {"n_components": 4}))
    model = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout, clusterer=ccfg,
                                 classifier=_cfg("classifier", classifier), settings={"relieff": {"n_features": 20}}, seed=0)
    for a in model.actions:
        m = model[a]
        assert 1 <= m.n_classes <= 4
        assert sorted(np.unique(m.labels).tolist()) == list(range(m.n_classes))
        ids, _ = model.predict_action(a, d["entities"][:6])
        assert ids.shape == (6,) and set(ids) <= set(range(m.n_classes))


def test_stratified_holdout_keeps_every_class_in_training():
    y = np.array([0] * 8 + [1] * 4 + [2])
    train, test = stratified_holdout(y, 0.25, np.random.default_rng(0))
    assert np.bincount(y[test], minlength=3).tolist() == [2, 1, 0]
    assert sorted(set(y[train])) == [0, 1, 2]
    assert sorted(np.concatenate([train, test]).tolist()) == list(range(len(y)))


def test_held_out_scores_on_separable_classes():
    rng = np.random.default_rng(0)
    y = np.repeat([0, 1, 2], 20)
    X = rng.normal(size=(60, 3)) + 10.0 * np.eye(3)[y]
    out = held_out_scores(lambda: svm(), X, y, 3, holdout=0.25, cv_folds=0, seed=0)
    assert out["accuracy"] == 1.0 and out["n_test"] == 15
    assert np.array(out["confusion"]).tolist() == np.diag([5, 5, 5]).tolist()
    cv = held_out_scores(lambda: svm(), X, y, 3, holdout=0.0, cv_folds=4, seed=0)
    assert cv["n_test"] == 60 and cv["accuracy"] == 1.0 and cv["method"] == "4-fold"


@pytest.mark.parametrize("n_classes", [2, 3, 7])
@pytest.mark.parametrize("scaled", [True, False])
def test_fast_svc_prediction_equals_libsvm(n_classes, scaled):
    from affexp.learning.svc_fast import fast_predict

    rng = np.random.default_rng(n_classes)
    y = rng.integers(0, n_classes, 300) * 3 + 1  # labels need not be 0..K-1
    X = rng.random((300, 40))
    X[:, 0] += y / 3
    clf = svm(C=3.0).fit(X, y) if scaled else sklearn.svm.SVC(gamma=0.5).fit(X, y)
    T = rng.random((500, 40))
    T[:, 0] *= n_classes
    np.testing.assert_array_equal(fast_predict(clf, T), clf.predict(T))


def test_fast_svc_declines_other_classifiers():
    from sklearn.neighbors import KNeighborsClassifier

    from affexp.learning.svc_fast import fast_predict

    X, y = np.random.default_rng(0).random((20, 3)), np.arange(20) % 2
    assert fast_predict(KNeighborsClassifier(1).fit(X, y), X) is None
    assert fast_predict(sklearn.svm.SVC(kernel="linear").fit(X, y), X) is None
    assert fast_predict(sklearn.svm.SVC().fit(X, y), X[:3]) is None  # libsvm is faster on tiny batches
