"""The left-right mirror of a feature vector: what the robot would perceive in the mirrored world.

The robot, its scanner (azimuth +90 ... -90 deg, evenly spaced) and its crane are symmetric
about its heading, and so is the physics. The world mirrored in the robot's heading (every
``y`` and yaw negated) therefore looks like the original with the scan's columns in reverse
order, each surface normal's longitude negated, and the encoders' rotation negated; distances,
latitudes, translation and the rope's tension are unchanged. A relation instance "turn left
here did this" is then also an instance "turn right *there* did the mirror of this"
(``learn.mirror``, :mod:`affexp.learning.mirror`).

:func:`mirror_map` gives, for a layout, the permutation and signs with which
``mirrored = x[..., perm] * sign``. The map is an involution (applied twice it is the
identity), and linear, so the mirror of an effect (after - before) is the effect of the
mirrored instance.
"""

from __future__ import annotations

import numpy as np

from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout

#: Grid kinds whose value is the same in the mirrored world (only the columns swap).
SAME_VALUE_GRIDS: tuple[str, ...] = ("scan.min", "scan.max", "scan.mean", "scan.phi_hist")
#: Histogram of the normals' longitude: bin ``k`` (centred on ``-180 + k * 360 / bins``) swaps
#: with bin ``-k mod bins``, since a mirrored normal's longitude is negated.
LONGITUDE_HISTOGRAMS: tuple[str, ...] = ("scan.theta_hist",)
#: Scalars unchanged by the mirror, and those negated.
SAME_SCALARS: tuple[str, ...] = ("encoder.translation", "crane.tension")
NEGATED_SCALARS: tuple[str, ...] = ("encoder.rotation",)


def _block_map(block: Block) -> tuple[np.ndarray, np.ndarray]:
    """Within one block: the source offset of every mirrored feature, and its sign."""
    n = block.size
    idx = np.arange(n).reshape(block.shape) if block.shape else np.zeros(1, dtype=np.int64)
    sign = np.ones(n)
    if block.kind in SAME_VALUE_GRIDS + LONGITUDE_HISTOGRAMS and len(block.shape) >= 2:
        idx = idx[:, ::-1]                                   # column j <- column cols-1-j
        if block.kind in LONGITUDE_HISTOGRAMS:
            if len(block.shape) != 3:
                raise ConfigError(f"learn.mirror: {block.kind} should be a rows x cols x bins histogram, "
                                  f"its shape is {block.shape}")
            bins = block.shape[2]
            idx = idx[:, :, (-np.arange(bins)) % bins]       # bin k <- bin -k mod bins
    elif block.kind in NEGATED_SCALARS and not block.shape:
        sign[:] = -1.0
    elif not (block.kind in SAME_SCALARS and not block.shape):
        raise ConfigError(f"learn.mirror: the feature kind {block.kind!r} has no known left-right mirror "
                          f"(known: {', '.join(SAME_VALUE_GRIDS + LONGITUDE_HISTOGRAMS + SAME_SCALARS + NEGATED_SCALARS)}); "
                          f"set learn.mirror=false for this feature extractor")
    return idx.reshape(-1).astype(np.int64), sign


def mirror_map(layout: FeatureLayout) -> tuple[np.ndarray, np.ndarray]:
    """``(perm, sign)`` over the layout's features: the mirror of ``x`` is ``x[..., perm] * sign``."""
    perm, sign, start = [], [], 0
    for block in layout.blocks:
        p, s = _block_map(block)
        perm.append(p + start)
        sign.append(s)
        start += block.size
    return np.concatenate(perm).astype(np.int64), np.concatenate(sign)


def mirror(x: np.ndarray, layout: FeatureLayout) -> np.ndarray:
    """The mirror of feature vectors ``x`` (``... x F``)."""
    perm, sign = mirror_map(layout)
    return np.asarray(x)[..., perm] * sign.astype(np.asarray(x).dtype, copy=False)
