"""How effect vectors are scaled so that plain Euclidean clustering is the thesis' measure.

Thesis 6.2.2: the distance between two effects is a weighted sum over the three sensors
(scanner, encoders, crane), each normalised by its number of features, so that ~35 k
scanner features do not drown the 3 others. Any clusterer that works on Euclidean
geometry (our k-means, scikit-learn's) gets that measure if we rescale the columns:

* each relevant effect feature ``j`` is divided by its layout ``max_change_j`` (units -
  metres, radians, newtons, frequencies - stop mattering), then
* each column of group ``g`` is multiplied by ``sqrt(w_g / n_g)``, ``n_g`` = number of the
  action's relevant features of that group,

so that ``||x' - y'||^2 = sum_g w_g / n_g * sum_{j in g} ((x_j - y_j) / max_change_j)^2``.
A group with no relevant feature simply does not appear.

``kind_weights`` (not in the thesis) further multiply the squared differences of one
feature kind (``scan.phi_hist``: 0.25 counts a histogram bin a quarter as much as a
distance), so that the ~32 k normal-histogram bins, 87 % of the relevant scanner effects,
do not decide on their own which effects are alike. Kinds left out weigh 1.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from affexp.data.matrix import read_block

from affexp.features.layout import GROUPS, FeatureLayout


def column_scale(layout: FeatureLayout, features: np.ndarray, group_weights: Mapping[str, float],
                 kind_weights: Mapping[str, float] | None = None) -> np.ndarray:
    """The factor each selected column is multiplied by (length ``len(features)``)."""
    features = np.asarray(features, dtype=np.int64)
    groups = layout.group_index[features]
    scale = 1.0 / layout.max_change[features]
    for kind, w in (kind_weights or {}).items():
        sl = layout.slice(kind)
        inside = (features >= sl.start) & (features < sl.stop)
        scale[inside] *= np.sqrt(float(w))
    for gi, g in enumerate(GROUPS):
        members = groups == gi
        n_g = int(members.sum())
        if n_g:
            scale[members] *= np.sqrt(float(group_weights.get(g, 1.0)) / n_g)
    return scale


def scaled_effects(effects: np.ndarray, rows: np.ndarray, features: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``effects[rows][:, features] * scale`` as float64, reading only the needed cells."""
    out = read_block(effects, np.asarray(rows), np.asarray(features)).astype(np.float64)
    out *= scale
    return out


def relevant_groups(layout: FeatureLayout, features: np.ndarray) -> dict[str, int]:
    """How many of ``features`` belong to each sensor group."""
    groups = layout.group_index[np.asarray(features, dtype=np.int64)]
    return {g: int((groups == gi).sum()) for gi, g in enumerate(GROUPS)}
