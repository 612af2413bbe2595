"""Which effect features an action changes (thesis 6.2.1, the "2 %/2 %" rule).

A feature *changed* in one instance when ``|effect| > change_threshold * max_change``
(its layout's maximum possible change), and it is *relevant* to an action when it changed
in at least ``instance_fraction`` of that action's instances. Counting is done in row
chunks so thousands of 35 k-feature effects are never in memory at once.

``learn.relevance_max_change`` (not in the thesis) replaces the maximum change of whole
feature kinds in this rule only (:func:`max_changes`). The thesis' maximum change of a
distance is the scanner's range (8 m), so a change counts only above 16 cm: a box arriving
under the magnet changes the nearest rows by 10-15 cm (the floor there is 27-44 cm away)
and those cells never become relevant to move-forward, which can then never be predicted
to bring anything under the magnet.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from affexp.data.matrix import read_block
from affexp.errors import ConfigError
from affexp.features.layout import FeatureLayout

#: Rows read per chunk; 512 x 35 k float32 is ~70 MB.
_ROWS_PER_CHUNK = 512


def max_changes(layout: FeatureLayout, overrides: Mapping[str, float] | None = None) -> np.ndarray:
    """The layout's maximum change per feature, with the kinds in ``overrides`` (``{"scan.min":
    2.0, ...}``, checked positive by :class:`~affexp.learning.settings.LearnSettings`) set to
    the given value; an unknown kind is a one-line error naming the kinds."""
    out = np.array(layout.max_change, dtype=np.float64)
    for kind, value in (overrides or {}).items():
        try:
            out[layout.slice(kind)] = float(value)
        except ConfigError as err:
            raise ConfigError(f"learn.relevance_max_change: {err}") from None
    return out


def change_counts(effects: np.ndarray, rows: np.ndarray, max_change: np.ndarray,
                  change_threshold: float) -> np.ndarray:
    """Per feature, in how many of ``effects[rows]`` it changed by more than the threshold."""
    limit = (change_threshold * np.asarray(max_change, dtype=np.float64)).astype(effects.dtype, copy=False)
    counts = np.zeros(effects.shape[1], dtype=np.int64)
    rows = np.asarray(rows)
    for start in range(0, len(rows), _ROWS_PER_CHUNK):
        chunk = read_block(effects, rows[start:start + _ROWS_PER_CHUNK])
        counts += (np.abs(chunk) > limit).sum(axis=0)
    return counts


def min_changed_instances(n_instances: int, instance_fraction: float) -> int:
    """The smallest count that is ">= instance_fraction of n" (at least one instance)."""
    return max(1, math.ceil(instance_fraction * n_instances - 1e-9))


def relevant_features(counts: np.ndarray, n_instances: int, instance_fraction: float) -> np.ndarray:
    """Sorted indices of the features that changed in enough instances."""
    return np.flatnonzero(counts >= min_changed_instances(n_instances, instance_fraction))
