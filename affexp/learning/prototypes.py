"""Effect prototypes of effect classes (thesis 6.2.2): the class mean, or its medoid.

The thesis compares two prototypes: the mean of the class' effects (smooth but weaker
than any real effect, which made plans undershoot in 7.4.2) and "the effect which is
closest to the mean of the cluster" - a real member, called the medoid here. Closeness is
measured in the clustering metric (the group-weighted scaling of :mod:`.weighting`), and
both prototypes are returned in unscaled effect units. Both are computed in blocks of
columns or rows, so the working memory beyond the inputs stays a few tens of MB however
many instances an action has.
"""

from __future__ import annotations

import numpy as np

#: Elements of float64 temporaries per block (8 MB).
_BLOCK = 1 << 20


def class_means(values: np.ndarray, labels: np.ndarray, n_classes: int) -> np.ndarray:
    """``n_classes x d`` float64 mean of ``values`` over each label's members (zeros if empty)."""
    onehot = np.zeros((n_classes, len(labels)))
    onehot[labels, np.arange(len(labels))] = 1.0
    counts = np.maximum(onehot.sum(axis=1, keepdims=True), 1.0)
    out = np.empty((n_classes, values.shape[1]))
    step = max(1, _BLOCK // max(len(labels), 1))
    for c in range(0, values.shape[1], step):  # float32 values are widened one block at a time
        out[:, c:c + step] = (onehot @ np.asarray(values[:, c:c + step], dtype=np.float64)) / counts
    return out


def medoid_indices(scaled: np.ndarray, labels: np.ndarray, n_classes: int) -> np.ndarray:
    """For each class, the row index (into ``scaled``) of the member closest to its mean.

    Ties go to the lowest row index, so the choice is deterministic.
    """
    means = class_means(scaled, labels, n_classes)
    d = np.empty(len(labels))
    step = max(1, _BLOCK // max(scaled.shape[1], 1))
    for r in range(0, len(labels), step):
        diff = scaled[r:r + step] - means[labels[r:r + step]]
        d[r:r + step] = np.einsum("ij,ij->i", diff, diff)
    out = np.empty(n_classes, dtype=np.int64)
    for k in range(n_classes):
        members = np.flatnonzero(labels == k)
        out[k] = members[np.argmin(d[members])]
    return out


def prototypes(values: np.ndarray, scaled: np.ndarray, labels: np.ndarray,
               n_classes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(mean prototypes, medoid prototypes, medoid row indices)`` of each class.

    ``values`` are the unscaled relevant effect features, ``scaled`` the same rows in the
    clustering metric; prototypes are ``n_classes x d`` in ``values``' units.
    """
    means = class_means(values, labels, n_classes)
    medoids = medoid_indices(scaled, labels, n_classes)
    return means, values[medoids].astype(np.float64), medoids
