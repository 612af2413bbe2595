"""How effect equivalence classes are formed from one action's effects (thesis 6.2.2).

The thesis clusters all of an action's effects with k-means (k = 20). Two of its own
observations (6.2.2, 7.7) show what that costs: most ``lift``/``drop`` interactions change
nothing, and "it is expected that these samples be clustered together ... while the samples
in which a certain effect occurs be distributed over few other clusters" - but in a space
of thousands of noisy features k-means does the opposite, splitting the no-effect blob into
many noise classes (measured at thesis size: 14 of 19 ``lift`` classes hold 1-8 instances)
and lumping the rare real effects (every ``drop`` in one class: floor, sphere and stack
alike). Two optional steps around the configured clusterer address this:

* ``null_effect`` (a fraction): an instance whose encoder and crane features did not change
  (2 % rule) and whose scanner changed in at most this fraction of the relevant features is
  put in class 0, "nothing happened", before clustering; the clusterer sees only the rest.
* ``min_class_size``: a class with fewer members is merged into the class with the nearest
  centre (in the clustering metric), smallest first, so that no class is a handful of
  outliers whose prototype and classifier region mean nothing.

Both off (``null_effect: null``, ``min_class_size: 0``) is the thesis' procedure. A third
setting, ``instances_per_class``, caps the clusterer's count at (instances clustered) / it
(:func:`affexp.learning.fit.fit_action`), so that rare effects get few, learnable classes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from affexp.features.layout import FeatureLayout


def null_mask(values: np.ndarray, features: np.ndarray, layout: FeatureLayout, change_threshold: float,
              null_effect: float) -> np.ndarray:
    """``(n,)`` True for the instances in which (practically) nothing changed."""
    features = np.asarray(features, dtype=np.int64)
    changed = np.abs(values) > change_threshold * layout.max_change[features]
    scanner = layout.group_mask("scanner")[features]
    other = changed[:, ~scanner].any(axis=1)
    n_scan = max(int(scanner.sum()), 1)
    scan_fraction = changed[:, scanner].sum(axis=1) / n_scan
    return ~other & (scan_fraction <= null_effect)


def merge_small(scaled: np.ndarray, labels: np.ndarray, min_size: int, keep: int | None = None) -> np.ndarray:
    """Merge classes smaller than ``min_size`` into the nearest-centred class, smallest first;
    class ``keep`` (the null class) is never merged away. Returns labels renumbered 0..K-1
    in the order of the surviving old ids (so a null class 0 stays 0)."""
    labels = labels.copy()
    while True:
        ids, counts = np.unique(labels, return_counts=True)
        small = [(c, i) for i, c in zip(ids, counts) if c < min_size and i != keep]
        if not small or len(ids) <= 1:
            break
        _, victim = min(small)
        others = ids[ids != victim]
        centres = np.stack([scaled[labels == i].mean(axis=0) for i in others])
        mine = scaled[labels == victim].mean(axis=0)
        labels[labels == victim] = others[int(np.argmin(((centres - mine) ** 2).sum(axis=1)))]
    _, out = np.unique(labels, return_inverse=True)
    return out.astype(np.int64).ravel()


def effect_classes(values: np.ndarray, scaled: np.ndarray, features: np.ndarray, layout: FeatureLayout, *,
                   cluster: Callable[[np.ndarray], np.ndarray], change_threshold: float,
                   null_effect: float | None, min_class_size: int) -> np.ndarray:
    """Effect ids ``0..K-1`` of one action's instances.

    ``values`` are the relevant effects in feature units, ``scaled`` the same in the
    clustering metric, ``cluster(X) -> labels`` the configured clusterer. With a null class
    it is id 0.
    """
    n = len(values)
    if features.size == 0 or n == 0:
        return np.zeros(n, dtype=np.int64)
    null = null_mask(values, features, layout, change_threshold, null_effect) if null_effect is not None \
        else np.zeros(n, dtype=bool)
    labels = np.zeros(n, dtype=np.int64)
    rest = np.flatnonzero(~null)
    if rest.size == 1:          # nothing to cluster (and many clusterers refuse a single sample)
        labels[rest] = 1 if null.any() else 0
    elif rest.size:
        raw = np.asarray(cluster(scaled[rest])).ravel()
        _, dense = np.unique(raw, return_inverse=True)
        labels[rest] = dense.ravel() + (1 if null.any() else 0)
    if min_class_size > 1:
        labels = merge_small(scaled, labels, min_class_size, keep=0 if null.any() else None)
    return labels
