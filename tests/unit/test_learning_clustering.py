"""Effect classes (thesis 6.2.2): our k-means, group weighting, prototypes."""

import numpy as np
import pytest
import sklearn.cluster
from sklearn.exceptions import NotFittedError

from affexp.features.layout import Block, FeatureLayout
from affexp.learning.fit import fit_affordance_model
from affexp.learning.kmeans import KMeans
from affexp.learning.prototypes import class_means, medoid_indices, prototypes
from affexp.testing.learning import check_clusterer


def test_our_kmeans_and_sklearns_pass_the_conformance_check():
    check_clusterer(KMeans(n_clusters=3, random_state=0))
    check_clusterer(KMeans())
    check_clusterer(sklearn.cluster.KMeans())


def test_kmeans_finds_separated_groups_and_its_centres_are_their_means():
    rng = np.random.default_rng(1)
    X = np.concatenate([rng.normal(0, 0.1, (30, 3)), rng.normal(5, 0.1, (30, 3))])
    km = KMeans(n_clusters=2, random_state=3).fit(X)
    assert sorted(np.bincount(km.labels_).tolist()) == [30, 30]
    assert km.labels_[0] != km.labels_[-1]
    for k in range(2):
        np.testing.assert_allclose(km.cluster_centers_[k], X[km.labels_ == k].mean(axis=0))
    np.testing.assert_array_equal(km.predict(X), km.labels_)
    assert km.inertia_ == pytest.approx(((X - km.cluster_centers_[km.labels_]) ** 2).sum())


def test_kmeans_drops_empty_clusters_and_renumbers():
    # Two distinct points, five initial means drawn from the samples: several start on the
    # same point, ties go to the first, so the others end empty and are dropped.
    X = np.array([[0.0], [0.0], [0.0], [0.0], [0.0], [0.0], [10.0]])
    km = KMeans(n_clusters=5, random_state=0).fit(X)
    assert km.n_clusters_ == 2
    assert sorted(np.unique(km.labels_).tolist()) == [0, 1]
    assert km.cluster_centers_.shape == (2, 1)


def test_kmeans_initial_means_are_samples_and_seed_determines_result():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(50, 4))
    start = KMeans(n_clusters=4, max_iter=0, random_state=7).fit(X)
    # No Lloyd step: the centres are the initial means, which are samples.
    assert start.n_iter_ == 0
    for c in start.cluster_centers_:
        assert any(np.array_equal(c, x) for x in X)
    a = KMeans(n_clusters=6, random_state=11).fit_predict(X)
    b = KMeans(n_clusters=6, random_state=11).fit_predict(X)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(NotFittedError):
        KMeans().predict(X)


def test_kmeans_with_more_clusters_than_samples_keeps_each_sample_apart():
    X = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    km = KMeans(n_clusters=20, random_state=0).fit(X)
    assert km.n_clusters_ == 3 and len(set(km.labels_)) == 3


def test_medoid_is_a_member_closest_to_the_mean():
    rng = np.random.default_rng(2)
    values = rng.normal(size=(40, 5))
    labels = np.repeat([0, 1, 2, 3], 10)
    med = medoid_indices(values, labels, 4)
    means = class_means(values, labels, 4)
    for k in range(4):
        assert labels[med[k]] == k
        d = ((values[labels == k] - means[k]) ** 2).sum(axis=1)
        assert ((values[med[k]] - means[k]) ** 2).sum() == pytest.approx(d.min())
    mean_p, medoid_p, idx = prototypes(values * 3.0, values, labels, 4)
    np.testing.assert_allclose(mean_p, means * 3.0)
    np.testing.assert_array_equal(medoid_p, values[idx] * 3.0)


def _crossed_effects():
    """Four tight groups: scanner pattern A/B (100 features) x encoder 0/1 (max change)."""
    layout = FeatureLayout([Block("scan.mean", "scanner", (10, 10), 1.0),
                            Block("encoder.translation", "encoders", (), 1.0)])
    rng = np.random.default_rng(0)
    n = 40
    scan = np.repeat([0, 1], n // 2)
    enc = np.tile([0, 1], n // 2)
    effects = rng.normal(0, 1e-3, (n, 101)).astype(np.float32)
    effects[:, :100] += 0.3 * scan[:, None]     # per scanner feature 0.3; 100 of them
    effects[:, 100] += 1.0 * enc                # one encoder feature of 1.0
    entities = rng.normal(size=(n, 101)).astype(np.float32)
    return layout, entities, effects, np.array(["move-forward"] * n), scan, enc


@pytest.mark.parametrize("weights, follows", [
    ({"scanner": 1.0, "encoders": 1.0}, "encoder"),   # normalised: 0.09 (scanner) < 1.0 (encoder)
    ({"scanner": 1.0, "encoders": 0.01}, "scanner"),  # the encoder weighted down below 0.09
    ({"scanner": 100.0, "encoders": 1.0}, "scanner"),  # = no normalisation: 100 x 0.09 = 9 > 1
])
def test_group_weighting_decides_which_sensor_separates_effects(weights, follows):
    layout, entities, effects, actions, scan, enc = _crossed_effects()
    model = fit_affordance_model(entities, effects, actions, layout, seed=0,
                                 clusterer={"name": "agglomerative", "n_clusters": 2, "linkage": "ward"},
                                 classifier={"name": "knn", "n_neighbors": 1},
                                 settings={"group_weights": weights, "relieff": {"n_features": 5}})
    labels = model["move-forward"].labels
    truth = enc if follows == "encoder" else scan
    assert len(np.unique(labels)) == 2
    assert np.array_equal(labels, truth) or np.array_equal(labels, 1 - truth)
    # Prototypes are in effect units on the relevant features (all 101 changed).
    m = model["move-forward"]
    assert m.relevant_effect.tolist() == list(range(101))
    k = labels[0]
    np.testing.assert_allclose(m.prototypes_mean[k], effects[labels == k].mean(axis=0), atol=1e-6)
