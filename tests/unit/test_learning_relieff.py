"""ReliefF (thesis 6.2.3): equal to skrebate.ReliefF on the same data, in bounded chunks."""

import numpy as np
import pytest

from affexp.learning.relieff import ReliefF, relieff_weights, subsample_per_class

skrebate = pytest.importorskip("skrebate")


def _data(n, f, n_classes, seed):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, f))
    y = rng.integers(0, n_classes, size=n)
    return X, y


@pytest.mark.parametrize("n, f, n_classes, k", [
    (50, 30, 2, 10),   # binary
    (60, 25, 3, 5),    # multiclass, every class larger than k
    (80, 20, 12, 4),   # many classes, some with <= k members (skrebate counts self as a hit)
    (45, 15, 4, 10),   # classes smaller than k
])
def test_weights_equal_skrebate(n, f, n_classes, k):
    X, y = _data(n, f, n_classes, seed=n + f)
    label_type = "binary" if n_classes == 2 else "multiclass"
    ref = skrebate.ReliefF(n_neighbors=k, n_features_to_select=3, label_type=label_type).fit(X.copy(), y)
    ours = relieff_weights(X, y, n_neighbors=k)
    np.testing.assert_allclose(ours, ref.feature_importances_, atol=1e-6, rtol=0)


def test_relevant_feature_outranks_noise():
    rng = np.random.default_rng(3)
    y = np.repeat([0, 1, 2], 20)
    X = rng.normal(size=(60, 10))
    X[:, 4] += 3.0 * y  # only feature 4 tells the classes apart
    est = ReliefF(n_neighbors=5, n_features_to_select=1).fit(X, y)
    assert est.top_features_[0] == 4
    assert est.transform(X).shape == (60, 1)


def test_chunking_and_float32_memmaps_do_not_change_weights(tmp_path):
    X, y = _data(40, 37, 3, seed=5)
    whole = relieff_weights(X, y, 4)
    mm = np.lib.format.open_memmap(tmp_path / "x.npy", "w+", np.float32, X.shape)
    mm[:] = X
    tiny_blocks = relieff_weights(mm, y, 4, max_block_bytes=8 * 40 * 3)  # 3 columns per block
    np.testing.assert_allclose(tiny_blocks, relieff_weights(X.astype(np.float32), y, 4), atol=1e-12)
    np.testing.assert_allclose(tiny_blocks, whole, atol=1e-6)


def test_constant_features_get_zero_weight():
    X, y = _data(30, 5, 2, seed=1)
    X[:, 2] = 7.0
    w = relieff_weights(X, y, 3)
    assert w[2] == 0.0 and np.isfinite(w).all()


def test_one_class_is_an_error():
    with pytest.raises(ValueError, match="two classes"):
        relieff_weights(np.zeros((5, 3)), np.zeros(5), 3)


def test_subsample_takes_n_per_class_and_all_of_small_classes():
    labels = np.array([0] * 50 + [1] * 3 + [2] * 25)
    sub = subsample_per_class(labels, 20, np.random.default_rng(0))
    assert np.bincount(labels[sub]).tolist() == [20, 3, 20]
    assert np.all(np.diff(sub) > 0)
    again = subsample_per_class(labels, 20, np.random.default_rng(0))
    np.testing.assert_array_equal(sub, again)
