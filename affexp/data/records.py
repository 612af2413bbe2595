"""What one setting of the interaction phase produces, in the exact form it is stored.

Two definitions live here and nowhere else, because every reader of a dataset relies on
them being the same as at collection time:

* :func:`stored_observation` - the raw sensor data as stored (range image in float32,
  encoders and tension in float64). Features are always computed from this form, so
  re-extracting features from the stored raw data with the same extractor reproduces the
  stored features bit for bit.
* :func:`effect_of` - ``effect = after - before``, computed on float32 feature vectors in
  float32 arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.types import Observation, Scene

FEATURE_DTYPE = np.float32
RANGE_DTYPE = np.float32


def stored_observation(obs: Observation) -> Observation:
    """``obs`` as it is stored: float32 ranges, float64 angles, plain-float readings."""
    return Observation(
        ranges=np.ascontiguousarray(obs.ranges, dtype=RANGE_DTYPE),
        elevation=np.ascontiguousarray(obs.elevation, dtype=np.float64),
        azimuth=np.ascontiguousarray(obs.azimuth, dtype=np.float64),
        max_range=float(obs.max_range),
        translation=float(obs.translation),
        rotation=float(obs.rotation),
        tension=float(obs.tension),
        scanner_origin=tuple(float(v) for v in obs.scanner_origin),
    )


def as_features(x: Any) -> np.ndarray:
    """Feature vectors in their stored dtype (float32)."""
    return np.asarray(x, dtype=FEATURE_DTYPE)


def effect_of(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """``after - before`` of float32 feature vectors, in float32 (thesis figure 6.1)."""
    return np.subtract(as_features(after), as_features(before), dtype=FEATURE_DTYPE)


@dataclass(frozen=True)
class InstanceRecord:
    """One relation instance: the action, what it did to the features, and the truth."""

    action: str
    effect: np.ndarray          # F, float32
    after: Observation          # stored form
    outcome: dict[str, Any]     # GroundTruth.to_dict() after the action


@dataclass(frozen=True)
class SettingRecord:
    """One setting: the scene, the shared "before" perception and one instance per action
    that stayed physically stable. ``dropped`` lists ``{"action", "reason"}`` of the others;
    ``resamples`` counts scenes the simulator rejected before this one was accepted."""

    index: int
    sim_seed: int
    scene: Scene
    resamples: int
    before: Observation         # stored form
    entity: np.ndarray          # F, float32
    instances: tuple[InstanceRecord, ...]
    dropped: tuple[dict[str, str], ...] = ()
